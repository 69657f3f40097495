# Contact state of one finger (paper eqs. 18-21).
uint8 NONE=0
uint8 TACTILE=1
uint8 HALL=2
uint8 BOTH=3

string finger
bool in_contact
# Which detector reports the contact (one of the constants above).
uint8 source
# g_sa, eq. (18): the largest taxel value of the fingertip (8-bit units).
float64 tactile_force
# g_fa, eq. (19): g_sa through the 4 Hz high-pass filter (8-bit units).
float64 force_disturbance
# g_sp, eq. (20): deviation of the coupled distal joints from free motion (rad).
float64 hall_deviation
