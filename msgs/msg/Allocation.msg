# The remaining-motor speed vector for a flight state and a fault set (Theorems 4, 5, 6).
uint8 NONE=0
uint8 TYPE_I=1
uint8 TYPE_II=2
uint8 INFEASIBLE=3

std_msgs/Header header
# quad, hexa or octo (the thesis's frames), or a described vehicle's name (docs/vehicle.md)
string frame
uint8[] failed_motors
uint8 fault_type
# The flight state this allocation solves.
FlightState flight_state
# Feed-forward motor speeds (rpm) and their squares u (rpm^2), length 2p, failed = 0.
float64[] rpm
float64[] u
# Resulting yaw acceleration (rad/s^2); equals the command in type I, follows from (4.40) in type II.
float64 psi_ddot
float64 condition_number
# Why, when infeasible; how, when the realizable fallback was used.
string message
# Steady yaw rate (rad/s) at which rotor drag balances the remaining motors' yaw torque
# (type II with drag on); 0 when yaw is held or drag is off. psi_ddot stays the value at psi_dot = 0.
float64 psi_dot_equilibrium
# Which operating point rpm/u are: the thesis's (Q rule, (5.1)) or the largest-margin
# null-space fallback that keeps every motor within [u_min, u_max].
uint8 OPERATING_POINT_THESIS=0
uint8 OPERATING_POINT_MARGIN=1
uint8 operating_point
# The last refused input (e.g. "flight_state {theta: 1.4}") and why, and when (simulated time);
# empty/zero when none since the last accepted input.
string rejected_input
string rejected_reason
builtin_interfaces/Time rejected_stamp
# The largest-tilt-margin operating point among those the remaining motors allow (docs/physics.md).
uint8 OPERATING_POINT_TILT_MARGIN=2
# Smallest tilt acceleration (rad/s^2) reachable within [u_min, u_max] from the published
# operating point in each of the four directions +theta, -theta, +phi, -phi (0 = one is out of reach).
float64 tilt_margin
# A described vehicle (not one of the thesis's frames, whose Q rule (5.1)-(5.2) is theirs only) with more
# remaining motors than rows: the realizable input with the largest margin from u_min and u_max (docs/vehicle.md).
uint8 OPERATING_POINT_GENERAL=3
# The partial faults this allocation assumed known (docs/partial_faults.md): the degraded motors'
# columns of S_rot, S_tra scaled by their effectiveness, the stuck motors held at their speed
# (as FaultSet carries them; empty = none).
uint8[] degraded_motors
float64[] effectiveness
uint8[] stuck_motors
float64[] stuck_rpm
