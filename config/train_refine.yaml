# Stage 3 of the shipped T_graph (issue 5): the stage-2 takeover DAgger, warm-started from stage 2, with a
# tighter takeover threshold (0.7: the teacher corrects smaller deviations), two learner passes per
# iteration, a lower learning rate, and all nine flat-ground conditions as the evaluation set.
seed: 3
teacher: reference
connectome: {}
core_init_seed: 0
init_from: runs/t_graph_takeover/state.pt   # stage 2's final weights
iterations: 36                 # stage 4: train_phase.yaml
max_wall_hours: 1.05
workers: 2
rollout:
  episodes: 8
  max_calls: 600
  speed_range: [0.3, 0.8]
  yaw_range: [-0.05, 0.05]
  terrains: {flat: 0.7, rough: 0.1, uphill: 0.1, downhill: 0.1}
  terrain_seeds: [101, 102, 103, 104, 105, 106, 107, 108]
  action_noise_std: 0.1
  takeover_threshold: 0.7
  takeover_calls: 20
mixing:
  beta_start: 0.0
  beta_end: 0.0
  decay_iterations: 1
learner:
  batch_episodes: 16
  recent_fraction: 0.5
  passes: 2
  bptt: 25
  lr: 3.0e-4
  grad_clip: 1.0
  buffer_episodes: 256
  threads: 2
eval:
  every: 10
  conditions:
    - [flat, 0.3, -0.05]
    - [flat, 0.3, 0.0]
    - [flat, 0.3, 0.05]
    - [flat, 0.5, -0.05]
    - [flat, 0.5, 0.0]
    - [flat, 0.5, 0.05]
    - [flat, 0.8, -0.05]
    - [flat, 0.8, 0.0]
    - [flat, 0.8, 0.05]
checkpoint_every: 5
