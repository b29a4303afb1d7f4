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
