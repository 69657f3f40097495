# Node parameters of Experiments A and B (scripts/experiment_a.sh, experiment_b.sh), loaded
# after each node's own config/<node>.yaml. The hand stays where it is put (no position
# error), as in the paper's bench set-up; the simulator runs as fast as the graph allows.
hand_sim:
  ros__parameters:
    use_sim_time: true
    real_time_factor: 0.0              # sim s per wall s; 0 = as fast as possible
    lockstep: true                     # one control period per controller command
    lockstep_timeout_s: 0.25           # s (wall): a /clock message lost under load (rclpy
                                       # takes it best-effort) stalls the loop this long
    clock_period_s: 0.02               # s of sim time between /clock messages
    position_error_m: [0.0, 0.0, 0.0]  # m, e_p half-widths: none in Experiments A and B
    base_linear_speed: 0.2             # m/s, stand-in arm (acceleration as hand_sim.yaml:
                                       # the holds' criteria are set for the lift's 1 m/s^2)
    base_angular_speed: 2.0            # rad/s: the approach turns the open hand by 0.7 rad
    base_angular_acceleration: 10.0    # rad/s^2
    seed: 1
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
    open_speed: 3.0                    # rad/s: the open overlaps the next scene's set-up, which
                                       # removes what the hand releases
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
