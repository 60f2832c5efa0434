# Distillation of the T_graph core from the reference walker (issue 5): `python -m fly_g1_policy.train`.
# DAgger-style: the executed action is beta * teacher + (1 - beta) * student (+ noise); every visited state is
# labelled with the teacher's action; truncated BPTT from the episode start through the recurrent core.
seed: 1
teacher: reference            # controller kind that labels (make_controller); its raw 29 -> the 15 policy joints
connectome: {}                # overrides merged over config/connectome.yaml (the smoke test uses a tiny core)
core_init_seed: 0             # init_params seed (the shipped core: config/core.yaml init.seed)
iterations: 105                # stage 1 of the shipped T_graph; stage 2: train_takeover.yaml
max_wall_hours: 1.6           # stop (save, export) when this much wall time has been used in total
workers: 2                    # rollout processes
rollout:
  episodes: 8                 # per iteration
  max_calls: 600              # 12 s at 50 Hz
  speed_range: [0.3, 0.8]     # m/s, uniform
  yaw_range: [-0.05, 0.05]    # rad, uniform
  terrains: {flat: 0.7, rough: 0.1, uphill: 0.1, downhill: 0.1}   # sampling weights
  terrain_seeds: [101, 102, 103, 104, 105, 106, 107, 108]         # training instances (never the evaluation ones)
  action_noise_std: 0.2       # raw-action units, on the executed action only (labels stay clean)
mixing:
  beta_start: 1.0
  beta_end: 0.0
  decay_iterations: 60        # linear from beta_start to beta_end over these iterations
learner:
  batch_episodes: 16
  recent_fraction: 0.5        # share of the batch drawn from the newest iteration's episodes
  passes: 1                   # passes over a fresh batch per iteration
  bptt: 25                    # truncation length (calls); h is carried (detached) across chunks
  lr: 1.0e-3
  grad_clip: 1.0
  buffer_episodes: 256        # aggregated DAgger data set (oldest dropped)
  threads: 2                  # torch intra-op threads
eval:
  every: 10                   # iterations
  conditions:                 # [terrain, speed, yaw]: student alone, no noise, evaluation instances
    - [flat, 0.3, 0.0]
    - [flat, 0.5, 0.0]
    - [flat, 0.8, 0.0]
checkpoint_every: 5           # iterations between state.pt saves (also on exit)
