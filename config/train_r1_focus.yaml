# Stage 2 of the student from R1 (issue 8): stage 1 (train_r1.yaml, runs/t_graph_r1) with
# 1. terrain weights that draw fewer episodes on the stairs (where R1's own labels run up to a fall) and
#    more on the uphill ramp;
# 2. a training evaluation off the study's conditions: yaw 0.025 (a validation offset,
#    config/validation.yaml) and validation seed 6000 on the random terrains. Which snapshot ships is
#    decided by python -m fly_g1_policy.rl.select --controller t_graph, not by this evaluation.
seed: 6
teacher: r1
teacher_checkpoint: models/r1_base.onnx   # R1 without the stairs residual (the teacher of this stage)
connectome: {}
core_init_seed: 0
init_from: runs/t_graph_r1/state.pt     # stage 1's last parameters (make train-student-r1 runs both)
lineage:
  - runs/t_graph/state.pt
  - runs/t_graph_takeover/state.pt
  - runs/t_graph_refine/state.pt
  - runs/t_graph_phase/state.pt
  - runs/t_graph_r1/state.pt
iterations: 60
max_wall_hours: 1.0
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
  lr: 3.0e-4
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
