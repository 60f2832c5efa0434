# The pretrained reference walker (stand-in for the study's privileged R1; see notes/platform.md).
model:
  package: holosoma_inference            # install with: pip install --no-deps holosoma-inference
  path: models/loco/g1_29dof/fastsac_g1_29dof.onnx
  input: actor_obs                       # [1, 100] float32
  output: action                         # [1, 29] float32, SDK order (= metadata dof_names)
intra_op_threads: 1
# Observation terms, concatenated in this (alphabetical) order; scale multiplies the raw term.
observation:
  - {name: actions, size: 29, scale: 1.0}           # previous raw action, clipped to +-actions_clip
  - {name: base_ang_vel, size: 3, scale: 0.25}      # body-frame gyro, rad/s
  - {name: command_ang_vel, size: 1, scale: 1.0}    # yaw-rate command, rad/s
  - {name: command_lin_vel, size: 2, scale: 1.0}    # (vx, vy) command, m/s
  - {name: cos_phase, size: 2, scale: 1.0}
  - {name: dof_pos, size: 29, scale: 1.0}           # q - q0, rad, SDK order
  - {name: dof_vel, size: 29, scale: 0.05}          # rad/s, SDK order
  - {name: projected_gravity, size: 3, scale: 1.0}
  - {name: sin_phase, size: 2, scale: 1.0}
actions_clip: 100.0
action_scale: 0.25                       # targets = q0 + 0.25 a, arm joints held at their hold targets
phase_init: [0.0, 3.141592653589793]     # (left, right) foot phase at the first call, rad
gait_period_s: 1.0                       # phase advances 2 pi / (gait_period_s * policy_hz) per call
