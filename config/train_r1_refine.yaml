# Stage 3 of the student from R1 (issue 8): stage 2 (train_r1_focus.yaml, runs/t_graph_r1_focus) with a
# lower learning rate (1e-4), so that consecutive saves differ less. Snapshots every snapshot_every
# iterations; which one ships is decided by python -m fly_g1_policy.rl.select --controller t_graph, not by
# the training evaluation.
seed: 7
teacher: r1
teacher_checkpoint: models/r1_base.onnx   # R1 without the stairs residual (the teacher of this stage)
connectome: {}
core_init_seed: 0
init_from: runs/t_graph_r1_focus/state.pt   # stage 2's last parameters (iteration 60)
lineage:
  - runs/t_graph/state.pt
  - runs/t_graph_takeover/state.pt
  - runs/t_graph_refine/state.pt
  - runs/t_graph_phase/state.pt
  - runs/t_graph_r1/state.pt
  - runs/t_graph_r1_focus/state.pt
iterations: 50
max_wall_hours: 0.6
workers: 2
rollout:
  episodes: 8
  max_calls: 600
  speed_range: [0.3, 0.8]
  yaw_range: [-0.05, 0.05]
  terrains: {flat: 0.15, rough: 0.15, uphill: 0.2, downhill: 0.15, upstairs: 0.1, downstairs: 0.05, discrete_steps: 0.2}
  terrain_seeds: [101, 102, 103, 104, 105, 106, 107, 108]
  action_noise_std: 0.1
  takeover_threshold: 0.7
  takeover_calls: 20
  phase_sync: true
mixing:
  beta_start: 0.0
  beta_end: 0.0
  decay_iterations: 1
learner:
  batch_episodes: 16
  recent_fraction: 0.5
  passes: 2
  bptt: 25
  lr: 1.0e-4
  grad_clip: 1.0
  buffer_episodes: 256
  threads: 2
eval:
  every: 10
  conditions:                      # [terrain, speed, yaw(, seed of a random terrain)]
    - [flat, 0.5, 0.025]
    - [rough, 0.5, 0.025, 6000]
    - [uphill, 0.3, 0.025]
    - [uphill, 0.5, 0.025]
    - [downhill, 0.8, 0.025]
    - [upstairs, 0.3, 0.025]
    - [downstairs, 0.3, 0.025]
    - [discrete_steps, 0.3, 0.025, 6000]
    - [discrete_steps, 0.5, 0.025, 6000]
checkpoint_every: 5
snapshot_every: 5                  # runs/<out>/snapshots/it_<iteration>.onnx: the candidates rl.select ranks
