# The commanded flight state (Table 4.1 of the thesis).
# Attitude to hold (rad).
float64 theta
float64 phi
# Angular accelerations (rad/s^2). psi_ddot is ignored in a type II fault.
float64 psi_ddot
float64 theta_ddot
float64 phi_ddot
# Vertical acceleration (m/s^2); 0 = constant altitude.
float64 c
