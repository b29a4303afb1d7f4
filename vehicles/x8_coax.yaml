# A coaxial X8 on the x500's frame (docs/vehicle.md): the four arms of PX4's Gazebo x500 at (+-0.174, +-0.174) m,
# a rotor above (z = +0.05 m, motors 1-4) and below (z = -0.05 m, motors 5-8) each hub, the lower turning against the upper;
# the x500's motors; 2.6 kg (the x500's 2.064 kg with four more motors, arms and a larger battery), inertia scaled to it.
name: x8_coax
mass: 2.6                 # kg
inertia: [0.031, 0.0311, 0.056]   # kg m², principal
k_f: 9.374567e-08        # N/rpm² (every rotor: PX4 x500's motorConstant 8.54858e-06 N/(rad/s)²)
k_m: 1.499931e-09        # N m/rpm² (momentConstant 0.016 m)
u_max: 9.118907e+07    # rpm² (maxRotVelocity 1000 rad/s)
motor_time_constant: 0.01875   # s (the mean of the x500's timeConstantUp 0.0125 and Down 0.025)
rotors:                        # motor 1 first
  - {position: [0.174000, -0.174000, 0.050], direction: P}
  - {position: [-0.174000, 0.174000, 0.050], direction: P}
  - {position: [0.174000, 0.174000, 0.050], direction: N}
  - {position: [-0.174000, -0.174000, 0.050], direction: N}
  - {position: [0.174000, -0.174000, -0.050], direction: N}
  - {position: [-0.174000, 0.174000, -0.050], direction: N}
  - {position: [0.174000, 0.174000, -0.050], direction: P}
  - {position: [-0.174000, -0.174000, -0.050], direction: P}
