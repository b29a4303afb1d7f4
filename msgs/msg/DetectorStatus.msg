# What detector_node sees (docs/detection.md): the residual of the measured motion against what
# the commanded motor speeds should produce by the model (Theorems 1, 2), the motors whose loss
# could explain it, and the fault set it has detected (published on detected_fault_set).
std_msgs/Header header
# Weighted residual, each component divided by its noise (dimensionless): angular accelerations
# about body E1, E2, E3 and the specific force along E3; its norm and the norm that raises a suspicion.
float64[] residual
float64 residual_norm
float64 threshold
# The best candidates, best first: candidate_sizes[i] motor numbers each (1 = one motor, 2 = a pair
# failing at once), flattened into candidate_motors; the share of the residual each leaves unexplained.
uint8[] candidate_motors
uint8[] candidate_sizes
float64[] candidate_unexplained
# 1 - the best candidate's unexplained share (0 when none); two pairs fit alike (not declared).
float64 confidence
bool ambiguous
# The detected set, and the last change declared: the motor, whether it failed or came back, when.
uint8[] detected_motors
uint8 last_event_motor
bool last_event_failed
builtin_interfaces/Time last_event_stamp
# Malformed messages dropped so far on this node's subscriptions.
uint32 dropped_messages
string message
# Partial faults (docs/detection.md, "Partial faults"): each motor's estimated effectiveness (1 healthy,
# 0 stopped) and its confidence in [0, 1], one per motor; observable is false for a motor whose
# input is too low (below 10 % of u_max) for its loss to show: its estimate is then the last one.
float64[] effectiveness
float64[] effectiveness_confidence
bool[] effectiveness_observable
# The kind of the last declared change (last_event_motor, last_event_stamp), and its value:
# the estimated effectiveness when DEGRADED, the speed (rpm) when STUCK, else 0.
uint8 EVENT_NONE=0
uint8 EVENT_FAILED=1
uint8 EVENT_RESTORED=2
uint8 EVENT_DEGRADED=3
uint8 EVENT_STUCK=4
uint8 last_event_kind
float64 last_event_value
