# Stage 4 of the shipped T_graph (issue 5): stage 3 plus phase sync. The walker's gait clock runs from the
# episode start; under student control the body drifts against it and the labels disagree with the body,
# so the teacher's clock is re-set at every foot touchdown. Warm start: stage 3's best.
seed: 4
teacher: reference
connectome: {}
core_init_seed: 0
init_from: runs/t_graph_refine/state.pt#best   # stage 3's best evaluation
lineage:                      # earlier stages, summarised in the exported provenance
  - runs/t_graph/state.pt
  - runs/t_graph_takeover/state.pt
  - runs/t_graph_refine/state.pt
iterations: 70
max_wall_hours: 0.9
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
  phase_sync: true           # teacher clock re-set at every foot touchdown (fly_g1_policy/train/phase.py)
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
