planner:
  ros__parameters:
    population_size: 8               # GA individuals (paper: 8)
    initial_candidates: 512          # random candidates screened for the first population
    mutation_eta: 5.0                # polynomial mutation index (small = larger steps)
    max_generations: 60              # GA generations at most
    stall_generations: 4             # feasible generations without gain before stopping
    stall_tolerance: 0.02            # relative cost decrease that counts as a gain
    seed: 1                          # GA seed when the goal gives none
    theta0_thumb_bounds: [1.2217305, 1.5707963]  # rad, 70-90 deg (paper 0-90 deg; see README)
    theta0_index_bounds: [0.0, 0.2617994]     # rad (paper 0-15 deg)
    alpha_bounds: [0.045, 0.0648]    # m, spiral scale from joint 1 (paper 60-72 mm; iCub reach)
    beta_bounds: [1.5707963, 2.0943951]       # rad, spiral angle, 90-120 deg (paper 90-105)
    sampling_resolution: 0.008       # m, PIOPE grid spacing when the goal gives none
    time_budget: 10.0                # s, wall clock, when the goal gives none
    normal_angle_limit: 1.0471976    # rad, pad normal vs surface normal (60 deg)
    antipodal_friction: 0.0          # friction coefficient of the thumb-fingers antipodal check; 0 = off
    template_steps: 20               # phi samples of the touch-phase simulation
    phi_end: 2.6179939               # rad, end of the template range (150 deg)
    trajectory_points: 40            # points of the output trajectory
    velocity_scale: 0.5              # share of each motor's max velocity used
    max_acceleration: 5.0            # rad/s^2, of the fastest motor
    margin_scale: 0.0                # margin box / required PIOPE box (x, y); <= 1 = off (paper)
    margin_resolution: 0.003         # m, spacing of the margin samples
    margin_weight: 3.0               # cost factor per share of margin samples missed; 0 = paper
    max_samples: 5000                # most PIOPE samples per goal, margin included
    max_object_points: 100000        # most cloud points, or mesh vertices or triangles, per goal
    max_time_budget: 120.0           # s, the largest time_budget a goal may ask for
    grasp_point_tolerance: 0.01      # m, largest grasp-point distance to the object's surface
