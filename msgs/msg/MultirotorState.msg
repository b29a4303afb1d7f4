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
