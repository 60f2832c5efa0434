# A tiny validation suite for tests (config/controls_smoke.yaml): flat ground, one yaw offset.
yaw_offsets: [0.025]             # rad, initial base yaw (not an evaluation offset)
seeds: [6000]
terrains: [flat]
