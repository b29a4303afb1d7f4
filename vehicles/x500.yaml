# PX4 x500 imported from the test model plant_node/tests/data/models/x500/model.sdf (the layout and
# motor figures of PX4's Gazebo x500: base 2.0 kg, four 0.016 kg rotor links at (+-0.174, +-0.174) m,
# motorConstant 8.54858e-06, momentConstant 0.016, maxRotVelocity 1000 rad/s) by plant_node vehicle import
name: x500
mass: 2.064                  # kg
inertia: [0.023829125080620156, 0.023932050480620165, 0.043981324000000016]   # kg m², principal
rotors:                     # motor 1 first
  - position: [0.174, -0.174, 0.058139534884]   # m, body frame (E1 forward, E3 up)
    direction: P
    k_f: 9.37456697678494e-8      # N/rpm²
    k_m: 1.4999307162855904e-9      # N m/rpm²
    u_max: 9.1189065278104e7    # rpm²
  - position: [-0.174, 0.174, 0.058139534884]   # m, body frame (E1 forward, E3 up)
    direction: P
    k_f: 9.37456697678494e-8      # N/rpm²
    k_m: 1.4999307162855904e-9      # N m/rpm²
    u_max: 9.1189065278104e7    # rpm²
  - position: [0.174, 0.174, 0.058139534884]   # m, body frame (E1 forward, E3 up)
    direction: N
    k_f: 9.37456697678494e-8      # N/rpm²
    k_m: 1.4999307162855904e-9      # N m/rpm²
    u_max: 9.1189065278104e7    # rpm²
  - position: [-0.174, -0.174, 0.058139534884]   # m, body frame (E1 forward, E3 up)
    direction: N
    k_f: 9.37456697678494e-8      # N/rpm²
    k_m: 1.4999307162855904e-9      # N m/rpm²
    u_max: 9.1189065278104e7    # rpm²
motor_time_constant: 0.018750000000000003   # s
drag: {k_d: 8.06428e-5, k_z: 1.5721957647058822e-4, c_d: [0.010476124567474045, 0.010476124567474045, 0.02095224913494809]}
