primitives: [a.yaml]
max_catch_up_ticks: 99999999999999999999
timing_window: -5
