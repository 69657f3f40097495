# Ground-truth object poses in the world frame, for evaluation only.
std_msgs/Header header
string[] object_ids
geometry_msgs/Pose[] poses
