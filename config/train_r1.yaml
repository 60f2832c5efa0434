# Re-distillation of T_graph from the privileged reference R1 (issue 8, student part): the blind student
# (zero depth, no height samples; the study's 82-dim observation) learns R1's actions on all seven terrains.
# R1 keeps the walker's gait clock, so its clock is re-synchronised to the body at every touchdown (phase
# sync, as in stage 4). Warm start: the shipped student. Run: make train-student-r1
# (this stage, then train_r1_focus.yaml). The stages and their teachers: docs/training.md.
seed: 5
teacher: r1
teacher_checkpoint: models/r1_base.onnx   # R1 without the stairs residual (the teacher of this stage)
connectome: {}
core_init_seed: 0
init_from: models/t_graph.onnx       # the shipped student (runs/ are not committed)
lineage:
  - runs/t_graph/state.pt
  - runs/t_graph_takeover/state.pt
  - runs/t_graph_refine/state.pt
  - runs/t_graph_phase/state.pt
iterations: 34                     # stage 2: train_r1_focus.yaml
max_wall_hours: 1.5
workers: 2
rollout:
  episodes: 8
  max_calls: 600
  speed_range: [0.3, 0.8]
  yaw_range: [-0.05, 0.05]
  terrains: {flat: 0.2, rough: 0.1, uphill: 0.1, downhill: 0.1, upstairs: 0.2, downstairs: 0.1, discrete_steps: 0.2}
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
  lr: 3.0e-4
  grad_clip: 1.0
  buffer_episodes: 256
  threads: 2
eval:
  every: 10
  conditions:
    - [flat, 0.5, 0.0]
    - [rough, 0.5, 0.0]
    - [uphill, 0.5, 0.0]
    - [downhill, 0.5, 0.0]
    - [upstairs, 0.5, 0.0]
    - [downstairs, 0.5, 0.0]
    - [discrete_steps, 0.5, 0.0]
    - [upstairs, 0.8, 0.0]
    - [discrete_steps, 0.3, 0.0]
checkpoint_every: 5
