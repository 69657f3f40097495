# Ground-truth poses in the world frame, for evaluation only: every scene object,
# and first the palm itself under the id "hand_base" (the true wrist pose, arm error
# and sag included).
std_msgs/Header header
string[] object_ids
geometry_msgs/Pose[] poses
