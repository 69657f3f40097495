hand_sim:
  ros__parameters:
    real_time_factor: 1.0           # sim s per wall s; 0 = as fast as possible
    lockstep: false                 # wait for a command each 20 ms control period
    lockstep_timeout_s: 1.0         # s (wall) to wait for that command
    clock_period_s: 0.0             # s (sim) between /clock messages; 0 = every physics step
    free_run_until_s: 0.0           # s (sim): free of lockstep until then; 0 = not free
    free_run_clock_period_s: 0.1    # s (sim) between /clock messages while free
    paused: false                   # hold the simulation (no physics, /clock, sensors)
    position_error_m: [0.0, 0.0, 0.0]   # m, uniform e_p half-widths added to base commands
    base_linear_speed: 0.1          # m/s, stand-in arm
    base_angular_speed: 1.0         # rad/s
    base_linear_acceleration: 1.0   # m/s^2: speeds up and brakes smoothly (no jolt)
    base_angular_acceleration: 5.0  # rad/s^2
    seed: 0
    timestep_s: 0.002               # s, physics step
    tactile_noise_std: 0.5          # 8-bit counts
    tactile_full_scale_force_n: 1.0 # N on one taxel that reads 255
    initial_base_position: [0.0, 0.0, 0.15]       # m, world
    initial_base_orientation: [1.0, 0.0, 0.0, 0.0]  # (x, y, z, w): palm facing down
    initial_scene: scene            # scene, scene_cube, scene_octagon, scene_hanoi
    viewer: false                   # MuJoCo viewer, only where DISPLAY is set
