# A tiny, fast configuration of the distillation (test/test_train.py): 170-entry core, 2 short episodes.
seed: 3
teacher: reference
core_init_seed: 0
connectome:
  synthetic:
    classes:
      DN: {count: 60, signs: {pos: 36, neg: 20, unspecified: 4}, groups: [syn_DNa, syn_DNb, syn_DNc]}
      IN: {count: 80, signs: {pos: 40, neg: 36, unspecified: 4}, groups: [syn_00A, syn_00B, syn_01A]}
      MN: {count: 30, signs: {pos: 30, neg: 0, unspecified: 0}, groups: [syn_tibia_flexor, syn_tibia_extensor]}
    group_size: {min: 5}
    blocks:
      DN: {DN: 60, IN: 200, MN: 60}
      IN: {DN: 40, IN: 250, MN: 120}
      MN: {DN: 5, IN: 20, MN: 10}
    total_nnz: 765
    unsigned_rows_nnz: 40
iterations: 4
max_wall_hours: 1.0
workers: 1
rollout:
  episodes: 2
  max_calls: 30
  speed_range: [0.3, 0.8]
  yaw_range: [-0.05, 0.05]
  terrains: {flat: 1.0}
  terrain_seeds: [101]
  action_noise_std: 0.2
mixing: {beta_start: 1.0, beta_end: 0.5, decay_iterations: 4}
learner:
  batch_episodes: 4
  recent_fraction: 0.5
  passes: 4
  bptt: 10
  lr: 3.0e-3
  grad_clip: 1.0
  buffer_episodes: 16
  threads: 1
eval:
  every: 2
  conditions:
    - [flat, 0.5, 0.0]
checkpoint_every: 1
