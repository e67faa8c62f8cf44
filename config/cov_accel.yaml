# cov_accel_node parameters, each with its default (the descriptions are the node's own,
# `ros2 param describe /cov_accel <name>`). Use with
#   cov_accel_node --ros-args --params-file config/cov_accel.yaml
# or the launch file launch/cov_accel.launch.py. Every parameter is read-only: set at start.
/**:
  ros__parameters:
    # Compute backend: 'rtl' (the Verilator simulation of the coprocessor, started with the
    # node), 'golden' (the numpy model, bit-identical to the RTL) or 'conventional'
    # (Civera's sequential J P J', a float64 reference).
    backend: "rtl"
    # Hardware profile the times are modelled for (fpga_sim/profiles.json: device, LANES,
    # clock and its source, host link). Default: the default profile of that table, whose
    # clock is placed and routed.
    profile: ""
    # Parallel binary64 multiply-accumulate lanes of the coprocessor (1, 6, 36, ...); 0:
    # the profile's LANES.
    lanes: 0
    # Coprocessor clock in Hz, overriding the profile's; 0: the profile's clock.
    # fpga_time_s = total_cycles / clock_hz.
    clock_hz: 0.0
    # Largest number n of new features accepted in one request (the engine's MAX_N).
    max_n: 64
    # Largest prior state dimension N (13 + 6 m) accepted (the engine's MAX_STATE).
    max_state: 613
    # Base reply timeout of a coprocessor job in seconds (rtl only), to which the
    # coprocessor adds an allowance per word moved and per modelled cycle; a job over it is
    # abandoned, the simulator restarted, and the request answered success = false.
    request_timeout_s: 10.0
    # Number of simulator processes serving requests in parallel (rtl).
    pool_size: 1
    # Requests taken and waiting to be computed at most; one beyond it (or beyond
    # max_queued_mb) is answered at once with success = false and a sentence saying the
    # node is busy, not computed.
    max_queued_requests: 500
    # Megabytes (2^20 bytes) of request arrays (p, dydxv, dydhd, padd) waiting to be
    # computed at most; an empty queue takes any request.
    max_queued_mb: 256.0
    # rtl: leave each request's all-zero dv columns out of the engine's L and F chains
    # (DV_COLS; Civera's v, w columns: 7 of 13 kept), bit-exact for the finite inputs
    # validation admits; timing.multiplications counts what the engine issued.
    skip_zero_columns: true
    # Compare every result with conventional_augment (float64 J P J') and put the max abs
    # error in timing.max_abs_error (NaN when off). Costs O(N^3) per feature.
    validate: false
    # Path of the MCAP timing log (rosbag2 layout, one AccelTiming per request). Default:
    # cov_accel_timing_<date-time>_<pid>.mcap in the working directory; 'none' disables the
    # log.
    timing_log: ""
    # Publish each AccelTiming record on ~/timing (/cov_accel/timing).
    publish_timing: true
    # Service introspection of ~/compute_covariance: 'off', 'metadata' or 'contents'
    # (requests and responses on /cov_accel/compute_covariance/_service_event, what `ros2
    # bag record --services` captures).
    introspection: "contents"
    # The /diagnostics status stays WARN this many seconds after a simulator restart.
    diagnostics_restart_window_s: 60.0
