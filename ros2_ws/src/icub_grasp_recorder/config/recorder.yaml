recorder:
  ros__parameters:
    output: ''                  # bag folder to create; '' = bag_<date>-<time> here
    max_bag_size: 268435456     # bytes (256 MiB) per file before a split; 0 = one file
    compression: true           # zstd chunks
    discovery_period_s: 0.2     # s (wall) between look-ups of publishers
    topics:
      - /joint_states
      - /hand/motor_states
      - /hand/tactile
      - /hand/contacts
      - /hand/position_commands
      - /hand/base_pose_command
      - /sim/object_poses
      - /grasp_controller/status
      - /planner/markers
      - /plan_grasp/_action/feedback
      - /plan_grasp/_action/status
      - /execute_grasp/_action/feedback
      - /execute_grasp/_action/status
