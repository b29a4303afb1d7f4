# The state-feedback stabilizer around the current operating point (Theorems 7, 8).
std_msgs/Header header
bool active
bool controllable
uint8 controllability_rank
# The gain K, row-major, gain_rows x gain_cols.
float64[] gain
uint32 gain_rows
uint32 gain_cols
float64[] closed_loop_poles_real
float64[] closed_loop_poles_imag
bool saturated
string message
# Tilt-acceleration directions out of reach within [u_min, u_max] at the operating point (bit set).
uint8 TILT_THETA_POSITIVE=1
uint8 TILT_THETA_NEGATIVE=2
uint8 TILT_PHI_POSITIVE=4
uint8 TILT_PHI_NEGATIVE=8
uint8 tilt_out_of_reach
# Every tilt direction can be taken back within the limits at the operating point.
bool robustly_stabilizable
# Out-of-reach tilt directions are taken back only through the yaw spin (spinning type II).
bool tilt_through_spin
# Malformed messages dropped so far on this node's subscriptions.
uint32 dropped_messages
# The last refused input, why and when (simulated time; empty/zero when none).
string rejected_input
string rejected_reason
builtin_interfaces/Time rejected_stamp
# The operating point the gain is designed at (Allocation.OPERATING_POINT_*) and its tilt margin (rad/s^2).
uint8 operating_point
float64 tilt_margin
# No operating point holds every tilt direction: the vehicle lands where it is.
bool cannot_hold
# Descending to land (land service, or cannot_hold); landed: on the ground with u = u_min.
bool landing
bool landed
# Position hold: on or off, the position held (world frame, m) and the distance to it (m).
bool position_hold
geometry_msgs/Point hold_position
float64 distance_to_go
# The position loop's setpoint now (world frame): where it steers (m) and at what velocity
# (m/s); a new goal starts from both, so a goal changed in flight never stops the vehicle.
geometry_msgs/Point setpoint_position
geometry_msgs/Vector3 setpoint_velocity
# Yaw: the goal's yaw (rad, from its orientation) is flown when the operating point holds
# yaw (yaw_from_goal); else the orientation is ignored. yaw_setpoint: the yaw held now (rad).
bool yaw_from_goal
float64 yaw_setpoint
# Upset recovery: the nonlinear attitude law is flying, and why it engaged (empty when not).
bool recovering
string recovery_reason
