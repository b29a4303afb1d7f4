# Commanded motor speeds (rpm), length 2p, one per motor (1-based order).
std_msgs/Header header
float64[] rpm
