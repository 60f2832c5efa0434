# The privileged reference R1 (issue 8): the pretrained walker's observation (config/reference.yaml, 100 entries,
# its gait clock included) plus terrain-height samples, trained by PPO on the terrain curriculum
# (python -m fly_g1_policy.rl). Inputs of models/r1.onnx: [walker observation (100), height scan (187)].
height_scan:
  # 17 x 11 = 187 points on a grid in the yaw (heading) frame centred on the pelvis, x forward, y left (m);
  # row-major: x outer, y inner. Each sample = clip(pelvis_z - offset - ground(x, y), -clip, clip) * scale;
  # outside the terrain's height-query domain (NaN) it reads as +clip (ground far below).
  x: [-0.8, 0.8, 17]             # start, stop, count
  y: [-0.5, 0.5, 11]
  offset: 0.75                   # m, about the nominal pelvis height: a flat ground reads 0
  clip: 1.0                      # m
  scale: 5.0
model:
  input: obs                     # [1, 287] float32
  output: action                 # [1, 29] float32, SDK order; targets = q0 + 0.25 a, arms held
intra_op_threads: 1
checkpoint: models/r1.onnx       # default checkpoint (relative to the checkout)
