# Node parameters of the Towers of Hanoi demo (scripts/hanoi_demo.sh), loaded after each
# node's own config/<node>.yaml. The stand-in arm has a seeded position-control error e_p
# (the client reads it and the arm's speed from hand_sim); the client adds the
# localisation error e_l (its --localisation-error option).
hand_sim:
  ros__parameters:
    use_sim_time: true
    real_time_factor: 0.0              # sim s per wall s; 0 = as fast as possible
    lockstep: true                     # one control period per controller command
    lockstep_timeout_s: 0.25           # s (wall): a /clock message lost under load (rclpy
                                       # takes it best-effort) stalls the loop this long
    clock_period_s: 0.02               # s of sim time between /clock messages
    position_error_m: [0.003, 0.002, 0.001]   # m, e_p half-widths (x, y, z), world axes
    base_linear_speed: 0.2             # m/s, stand-in arm
    seed: 3
    initial_base_position: [0.0, 0.0, 0.15]      # m
    initial_base_orientation: [1.0, 0.0, 0.0, 0.0]   # palm facing down
# At real_time_factor 0 the simulator runs as fast as lockstep with the controller allows;
# on a loaded machine the contact stream may then lag by a few control periods.
contact_evaluator:
  ros__parameters:
    use_sim_time: true
    stale_timeout: 0.5                 # s (node clock), inputs older than this are stale
grasp_controller:
  ros__parameters:
    use_sim_time: true
    contacts_timeout: 0.5              # s (node clock): longest gap between /hand/contacts
    stale_wall_timeout: 2.0            # s (wall): longest gap of /hand/contacts or the clock
    force_settle_time: 0.6             # s: a longer settled grasp holds through the 10 s test
# The planner keeps no time of the simulation (its budget is wall-clock time, its
# markers are stamped 0 = the latest transform): on sim time it would wake on every
# /clock message, and its multi-threaded executor spent half a core doing so.
planner:
  ros__parameters:
    use_sim_time: false
    # The margin term (beyond the paper's objective): among candidates that grasp the
    # whole required PIOPE the GA prefers the one that also grasps the table plane
    # around it, out to 3.5 times the required box; it searches 8 stalled generations
    # (4 alone). It widens the actual PIOPE measured in Experiment B (cube at 40 deg,
    # seed 1: 835 mm^2 against 741 without it) at the cost of planning time (1.3 / 2.1 s
    # for cube / octagon against 0.26 / 0.24 s: docs/benchmarks.md).
    margin_scale: 3.5
    margin_weight: 3.0
    stall_generations: 8
    # A wall-clock budget no machine spends, so that the jobs plan alike on every machine:
    # at the nodes' default of 10 s a machine six times slower than a quiet one stops the
    # cube's GA early and gets its best so far.
    time_budget: 60.0
