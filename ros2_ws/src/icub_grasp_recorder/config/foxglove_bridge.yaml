foxglove_bridge:
  ros__parameters:
    host: 127.0.0.1             # bind address; 0.0.0.0 opens the server to the network
    port: 8765                  # TCP port; 0 = any free port
    scene_rate_hz: 20.0         # Hz (wall) of the scene channels
    latched_period_s: 1.0       # s between repeats of a latched topic's last message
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
