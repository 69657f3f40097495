# Fingertip tactile readings, one row of taxels per finger.
# Values are 8-bit pressure: 0 = no load, 255 = saturated. (The iCub driver's raw
# convention is the inverse, 255 = no load; a real-robot bridge publishes 255 - raw.)
std_msgs/Header header
string[] finger_names
uint8 taxels_per_finger
# Row-major: values[i * taxels_per_finger + j] is taxel j of finger_names[i].
uint8[] values
