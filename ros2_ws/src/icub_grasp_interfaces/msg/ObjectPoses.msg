# Ground-truth poses in the world frame, for evaluation only: every scene object,
# and first the palm itself under the id PALM_ID (the true wrist pose, arm error
# and sag included).
string PALM_ID="hand_base"
std_msgs/Header header
string[] object_ids
geometry_msgs/Pose[] poses
