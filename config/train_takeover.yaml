# Stage 2 of the shipped T_graph (issue 5): DAgger with teacher takeover, warm-started from stage 1
# (config/train.yaml, the pure-mixing schedule). The student drives (beta = 0); when its raw action leaves
# the teacher's by more than takeover_threshold (inf-norm, raw-action units) the teacher alone acts for
# takeover_calls calls, then hands back.
seed: 2
teacher: reference
connectome: {}
core_init_seed: 0
init_from: runs/t_graph/state.pt      # stage 1's final weights
iterations: 59                 # stage 3: train_refine.yaml
max_wall_hours: 1.4
workers: 2
rollout:
  episodes: 8
  max_calls: 600
  speed_range: [0.3, 0.8]
  yaw_range: [-0.05, 0.05]
  terrains: {flat: 0.7, rough: 0.1, uphill: 0.1, downhill: 0.1}
  terrain_seeds: [101, 102, 103, 104, 105, 106, 107, 108]
  action_noise_std: 0.1
  takeover_threshold: 1.0
  takeover_calls: 20
mixing:
  beta_start: 0.0
  beta_end: 0.0
  decay_iterations: 1
learner:
  batch_episodes: 16
  recent_fraction: 0.5
  passes: 1
  bptt: 25
  lr: 5.0e-4
  grad_clip: 1.0
  buffer_episodes: 256
  threads: 2
eval:
  every: 10
  conditions:
    - [flat, 0.3, 0.0]
    - [flat, 0.5, 0.0]
    - [flat, 0.8, 0.0]
checkpoint_every: 5
