# Per-finger contact, published once per tactile sample and stamped with its time.
std_msgs/Header header
# True when an input stream is older than the evaluator's time-out: the contact
# values are then the last known ones and must not be trusted as "no contact".
bool stale
FingerContact[] fingers
