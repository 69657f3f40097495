# grasp_controller_node (paper sec. V-C). Forces are the evaluator's 8-bit g_sa units.
grasp_controller:
  ros__parameters:
    publish_rate_hz: 50.0          # Hz of the node clock (sim time): /hand/position_commands
    default_hardness: 2.0          # rad/s: k_h of eq. (22) when the goal gives 0
    default_touch_timeout: 5.0     # s: touch time-out when the goal gives 0
    contact_settle_time: 0.1       # s: window after a contact over which max g_sa is taken
    min_closing_speed: 0.1         # rad/s: floor of |omega_t| in eq. (22)
    desired_force_min: 35.0        # 8-bit: lower clamp of g_d; a 20 g octagon squeezed at 27.5
                                   # slipped out at the lift
    desired_force_max: 60.0        # 8-bit: upper clamp of g_d (an impact's peak at touch
                                   # gives a g_d the pads cannot reach without rolling)
    thumb_force_ratio: 2.0         # the thumb's g_d over the fingers': it opposes index and
                                   # middle together (at 1, both stalled at ~25 of 60)
    force_window: 0.2              # s: the force feedback is max(g_sa) over this window
    force_tolerance: 10.0          # 8-bit: shortfall g_d - g_sa that counts as settled
    force_settle_time: 0.2         # s: every finger settled this long -> HOLD
    grasp_timeout: 3.0             # s: longest GRASP phase; then HOLD if every finger is in
                                   # contact at desired_force_min or more (the thumb: times
                                   # thumb_force_ratio), else fail
    lost_debounce: 0.3             # s: in HOLD, no finger in contact this long -> object lost
    lost_force: 5.0                # 8-bit: a force feedback this high still counts as held
    contacts_timeout: 0.18         # s (node clock): longest gap between /hand/contacts
    stale_wall_timeout: 1.0        # s (wall): longest gap of /hand/contacts or of the clock
    sync_wait: 0.1                 # s (wall): longest wait for a period's contacts (lockstep)
    approach_speed: 1.7            # rad/s: move to the trajectory's first point
    open_speed: 1.0                # rad/s: release, then return to the open posture
    open_tolerance: 0.05           # rad: measured error from the open posture that is open
    open_timeout: 2.0              # s: after the open set-points are reached, open anyway
    open_service_timeout: 10.0     # s (wall): longest wait of ~/open
    # open_posture: [...]          # rad, 8 values in hand.motor_names order; unset: lower
                                   # limits, theta0 motors (thumb opposition) kept
    force_pid:                     # error g_d - g_sa (8-bit) -> offset along the closing direction
      kp: 0.0                      # rad per unit (the simulated g_sa is too noisy for it)
      ki: 0.015                    # rad per unit per s; at 0.02 a contact a period late set
                                   # the pads chattering on and off the object
      kd: 0.0                      # rad s per unit
      output_min: -0.3             # rad
      output_max: 0.3              # rad
    baseline:                      # actionsRenderingEngine close_hand (hand_sequences.ini)
      contact_model: springy       # springy: g_sp (rad) > threshold; tactile: g_sa (8-bit)
      waypoint_timeout: 2.0        # s per waypoint (close_hand tmo)
      reached_tolerance: 0.05      # rad
      waypoints:                   # rad per motor, one value per waypoint
        r_hand_finger: [0.0, 0.0, 0.0, 0.0]
        r_thumb_oppose: [1.5707963, 1.5707963, 1.5707963, 1.5707963]
        r_thumb_proximal: [0.1745329, 0.5235988, 0.6981317, 1.3962634]
        r_thumb_distal: [0.1745329, 0.1745329, 0.6981317, 2.7925268]
        r_index_proximal: [0.1745329, 0.9773844, 1.1519173, 1.4835299]
        r_index_distal: [0.1745329, 0.5235988, 0.6981317, 2.7925268]
        r_middle_proximal: [0.1745329, 0.8028515, 0.9773844, 1.4835299]
        r_middle_distal: [0.1745329, 0.7504916, 0.9250245, 2.7925268]
      velocities:                  # rad/s per motor (60 deg/s)
        r_hand_finger: 1.0471976
        r_thumb_oppose: 1.0471976
        r_thumb_proximal: 1.0471976
        r_thumb_distal: 1.0471976
        r_index_proximal: 1.0471976
        r_index_distal: 1.0471976
        r_middle_proximal: 1.0471976
        r_middle_distal: 1.0471976
      thresholds:                  # springy: rad of g_sp; tactile: 8-bit g_sa
        thumb: 0.1
        index: 0.1
        middle: 0.1
