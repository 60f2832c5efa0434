# A tiny, fast configuration of R1's PPO (test/test_rl.py): 1 worker, 2 envs, 16 calls per iteration.
seed: 5
iterations: 3
workers: 1
envs_per_worker: 2
steps_per_iteration: 16
physics: {timestep: 0.005, substeps: 4, max_cached_models: 4, contract_envs: 1}
episode:
  duration_s: 0.4                # 20 calls: episodes end inside the run
  speed: [0.3, 0.8]
  yaw_offset: [-0.05, 0.05]
  terrain_seeds: [1000, 1999]
  seeds_per_terrain: 1
curriculum:
  terrains: [flat, upstairs]
  levels: [0.5, 1.0]
  start_level: 0
  window: 2
  promote: 0.8
  demote: 0.3
  weight_floor: 0.25
rewards:
  tracking_lin_vel: {weight: 1.0, params: {sigma: 0.5}}
  tracking_lin_vel_start: {weight: 0.5, params: {sigma: 0.5}}
  tracking_yaw_rate: {weight: 0.5, params: {sigma: 0.5}}
  orientation: {weight: -2.0}
  alive: {weight: 0.25}
  termination: {weight: -20.0}
  feet_stumble: {weight: -1.0}
  riser_clearance: {weight: -5.0, params: {rise_min: 0.02, margin: 0.03}}
  heading_drift: {weight: -1.0}
  heading: {weight: 0.5, params: {sigma: 0.35}}
feet: {lookahead: 0.1, max_normal_z: 0.5}
ppo:
  gamma: 0.99
  lam: 0.95
  clip: 0.2
  epochs: 2
  minibatches: 2
  learning_rate: 3.0e-4
  desired_kl: 0.01
  lr_bounds: [1.0e-5, 1.0e-3]
  critic_learning_rate: 1.0e-3
  value_coef: 1.0
  entropy_coef: 0.001
  max_grad_norm: 1.0
  init_noise_std: 0.25
  min_noise_std: 0.05
  value_warmup: 1

save_every: 1
threads: 1
