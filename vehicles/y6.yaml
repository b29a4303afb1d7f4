# A Y6 (docs/vehicle.md): three arms at 0 deg rear and +-60 deg front as ArduPilot's Y6 frame,
# hubs 0.246 m from the centre (the x500's hub distance), a rotor above (z = +0.05 m, motors 1-3) and below
# (z = -0.05 m, motors 4-6) each hub turning against each other; the x500's motors; 2.3 kg.
name: y6
mass: 2.3                 # kg
inertia: [0.0265, 0.0262, 0.047]   # kg m², principal
k_f: 9.374567e-08        # N/rpm² (every rotor: PX4 x500's motorConstant 8.54858e-06 N/(rad/s)²)
k_m: 1.499931e-09        # N m/rpm² (momentConstant 0.016 m)
u_max: 9.118907e+07    # rpm² (maxRotVelocity 1000 rad/s)
motor_time_constant: 0.01875   # s (the mean of the x500's timeConstantUp 0.0125 and Down 0.025)
rotors:                        # motor 1 first
  - {position: [0.123037, -0.213106, 0.050], direction: P}
  - {position: [0.123037, 0.213106, 0.050], direction: N}
  - {position: [-0.246073, 0.000000, 0.050], direction: P}
  - {position: [0.123037, -0.213106, -0.050], direction: N}
  - {position: [0.123037, 0.213106, -0.050], direction: P}
  - {position: [-0.246073, 0.000000, -0.050], direction: N}
