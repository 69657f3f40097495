# contact_evaluator_node (paper section V-B, eqs. 18-21). Per-finger lists are in the
# hand description's finger order: thumb, index, middle. Write floats as floats (8.0).
# calibrate_contacts writes the three threshold lists from no-contact data; load its
# file after this one: --params-file contact_evaluator.yaml --params-file calibrated.yaml
contact_evaluator:
  ros__parameters:
    force_disturbance_thresholds: [5.0, 5.0, 5.0]   # h_fa, 8-bit units (g_fa, eq. 19)
    tactile_force_thresholds: [8.0, 8.0, 8.0]       # h_sa, 8-bit units (g_sa, eq. 18)
    hall_deviation_thresholds: [0.1, 0.1, 0.1]      # h_sp, rad (g_sp, eq. 20)
    release_fraction: 0.5         # release below this fraction of the thresholds
    debounce_samples: 1           # samples above a threshold to switch on
    release_samples: 5            # samples below the release level to switch off
    cutoff_frequency_hz: 4.0      # Hz, high-pass of eq. (19)
    sample_rate_hz: 50.0          # Hz, nominal tactile rate
    interval_tolerance: 0.1       # fraction of the period treated as jitter
    max_sample_interval: 0.1      # s, a longer tactile gap resets the filter
    # s: stale when the joint or motor stamps lag a tactile sample by more, or no
    # tactile sample arrives for this long (node clock)
    stale_timeout: 0.2
