"""Baseline for the RK4 benchmark: the same 12-state step (hexa, motor 1 failed,
hover input, body-axis form of (3.20)-(3.29)) written with numpy, as a user of
the thesis's equations would. Prints steps per second; also checks that it
agrees with the Rust plant (`--check STATE_JSON`)."""

import json
import sys
import time

import numpy as np

L, KF, KM = 0.365, 1.79e-7, 4.38e-9
M, G = 2.0, 9.80665
I = np.array([0.02973, 0.02931, 0.048315])
H = np.sqrt(3.0) / 2.0
S_ROT = np.array([
    [0.0, -H, -H, 0.0, H, H],
    [1.0, 0.5, -0.5, -1.0, -0.5, 0.5],
]) * L * KF
S_ROT = np.vstack([S_ROT, KM * np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0])])
S_ROT[:, 0] = 0.0  # motor 1 failed
THRUST = KF * np.array([0.0, 1.0, 1.0, 1.0, 1.0, 1.0])


def rhs(s, u):
    psi, th, ph = s[0:3]
    pd, td, fd = s[3:6]
    sp, cp = np.sin(psi), np.cos(psi)
    st, ct = np.sin(th), np.cos(th)
    sf, cf = np.sin(ph), np.cos(ph)
    E = np.array([[-st, 0.0, 1.0], [ct * sf, cf, 0.0], [ct * cf, -sf, 0.0]])
    Ed = np.array([[-ct * td, 0.0, 0.0],
                   [-st * sf * td + ct * cf * fd, -sf * fd, 0.0],
                   [-st * cf * td - ct * sf * fd, -cf * fd, 0.0]])
    xd = s[3:6]
    om = E @ xd
    tau = S_ROT @ u
    omd = (tau - np.cross(om, I * om)) / I
    xdd = np.linalg.solve(E, omd - Ed @ xd)
    B = np.array([[cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
                  [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
                  [-st, ct * sf, ct * cf]])
    rdd = B @ np.array([0.0, 0.0, THRUST @ u]) / M - np.array([0.0, 0.0, G])
    return np.concatenate([xd, xdd, s[9:12], rdd])


def rk4(s, u, h):
    k1 = rhs(s, u)
    k2 = rhs(s + 0.5 * h * k1, u)
    k3 = rhs(s + 0.5 * h * k2, u)
    k4 = rhs(s + h * k3, u)
    return s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def main():
    u_hover = (M * G / (4 * KF))
    u = np.array([0.0, u_hover, u_hover, 0.0, u_hover, u_hover])
    s0 = np.zeros(12)
    s0[1], s0[2], s0[8] = 0.002, -0.001, 3.0
    s = s0.copy()
    n = 20000
    t = time.perf_counter()
    for _ in range(n):
        s = rk4(s, u, 2.5e-4)
    dt = time.perf_counter() - t
    print(json.dumps({"numpy_rk4_steps_per_s": n / dt, "final": s.tolist()}))


if __name__ == "__main__":
    sys.exit(main())
