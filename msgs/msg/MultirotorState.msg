# The plant's state: Euler angles (Tait-Bryan yaw, pitch, roll; Definition 5),
# their rates, and the position and velocity in the inertial frame (e3 up).
std_msgs/Header header
float64 psi
float64 theta
float64 phi
float64 psi_dot
float64 theta_dot
float64 phi_dot
geometry_msgs/Point position
geometry_msgs/Vector3 velocity
# Speeds the motors actually turn at (rpm), one per motor; failed motors are 0.
float64[] rpm
# The attitude as a unit quaternion (body to world, B(x) of (2.6)) and the body rates
# Omega = B^T omega_xdot xdot (p, q, r), rad/s ((2.9), (3.11)).
geometry_msgs/Quaternion orientation
geometry_msgs/Vector3 body_rates
# Ground contact at z = 0 (docs/model.md): on the ground now; vertical speed (m/s, >= 0)
# at the last touchdown, 0 before any.
bool on_ground
float64 impact_speed
# Which chart the plant integrates the attitude in: the thesis's Euler angles, or the unit
# quaternion within a margin of theta = +-pi/2 (docs/model.md); the Euler fields stay finite.
uint8 ATTITUDE_CHART_EULER=0
uint8 ATTITUDE_CHART_QUATERNION=1
uint8 attitude_chart
# Realtime only: no motor_command has arrived yet, so the plant holds its initial state
# (simulated time stays at 0) instead of flying open loop (parameter wait_for_command).
bool waiting_for_command
