# PPO training of the privileged reference R1: python -m fly_g1_policy.rl --out runs/r1 (runs: docs/r1.md)
# Observation/inputs: config/r1.yaml; robot contract: config/robot.yaml; terrains: config/terrains.yaml.
seed: 0
iterations: 4000                 # PPO iterations (the run can be stopped and resumed at any time)
workers: 2                       # rollout processes
envs_per_worker: 32
steps_per_iteration: 48          # policy calls per env per iteration (2 x 32 x 48 = 3,072 samples)
physics:                         # training timestep (evaluation keeps the contract's 1 ms x 20)
  timestep: 0.005                # s
  substeps: 4                    # 4 x 5 ms = one 50 Hz call
  max_cached_models: 24          # compiled terrain models kept per worker (shared by its envs)
  contract_envs: 8               # of envs_per_worker: rolled out at the robot contract's timestep
episode:
  duration_s: 12.0               # the protocol's T; time-outs bootstrap the value
  speed: [0.2, 0.9]              # forward command (m/s), uniform
  yaw_offset: [-0.1, 0.1]        # initial base yaw (rad), uniform
  terrain_seeds: [1000, 1999]    # seeds of random instances (rough, blocks); never the evaluation seeds
  seeds_per_terrain: 4           # distinct random instances in use per env
curriculum:
  terrains: [flat, rough, uphill, downhill, upstairs, downstairs, discrete_steps]
  levels: [0.2, 0.4, 0.6, 0.8, 1.0, 1.2]   # difficulty multipliers (fly_g1_sim.terrain.DIFFICULTY_KEYS)
  start_level: 0                 # index into levels
  window: 20                     # episodes per (terrain, level) before a decision
  promote: 0.8                   # success rate at which a terrain moves one level up
  demote: 0.3                    # ... and one level down
  weight_floor: 0.25             # terrain sampling weight = floor + failure rate at its level
rewards:                         # per call: weight x term(params); names = fly_g1_policy.rl.rewards terms
  tracking_lin_vel:              # exp(-|v_xy - v*|^2 / sigma^2), heading frame
    weight: 0.0
    params: {sigma: 0.25}        # m/s: standing still at 0.5 m/s earns exp(-4) of the term
  tracking_lin_vel_start:        # the same in the start-heading frame (what progress along x measures)
    weight: 1.5
    params: {sigma: 0.25}        # m/s
  tracking_yaw_rate:             # exp(-(w_z - w*)^2 / sigma^2)
    weight: 0.5
    params: {sigma: 0.25}        # rad/s
  lin_vel_z: {weight: -0.2}      # v_z^2
  ang_vel_xy: {weight: -0.05}    # |w_xy|^2
  orientation: {weight: -2.0}    # |g_xy|^2 (projected gravity)
  torques: {weight: -1.0e-5}     # sum tau^2 (N m)^2
  action_rate: {weight: -0.01}   # |a_t - a_(t-1)|^2 over the 15 acting outputs
  termination: {weight: -5.0}    # on the study's termination rule
  feet_stumble: {weight: -1.0}   # sides whose foot touches a vertical face (riser, block side)
  riser_clearance:               # m, swing-foot shortfall below `margin` over a riser just ahead
    weight: -2.0
    params:
      rise_min: 0.05             # m: ground ahead higher than under the foot by this = a riser to clear
      margin: 0.03               # m: wanted swing-foot height above the riser top
  heading:                       # exp(-drift^2 / sigma^2), drift = yaw now minus yaw at the start
    weight: 0.0
    params: {sigma: 0.35}        # rad: at 0.35 rad of drift the term earns exp(-1) of its weight
feet:                            # how the foot terms' quantities are found (fly_g1_policy.rl.feet)
  lookahead: 0.10                # m along the heading: where the next riser is looked for
  max_normal_z: 0.5              # a foot contact with |n_z| below this is a stumble (a face steeper than 60 deg)
ppo:
  gamma: 0.99
  lam: 0.95
  clip: 0.2
  epochs: 3
  minibatches: 2
  learning_rate: 1.0e-6          # initial actor rate; then adapted to desired_kl within lr_bounds
  desired_kl: 0.01
  lr_bounds: [1.0e-6, 5.0e-5]
  critic_learning_rate: 1.0e-3   # fixed; the critic's own Adam and gradient clip (fly_g1_policy.rl.ppo)
  value_coef: 1.0
  entropy_coef: 0.001
  max_grad_norm: 1.0
  init_noise_std: 0.1            # raw action units (target = q0 + 0.25 a)
  min_noise_std: 0.03
  value_warmup: 30               # iterations that train the critic only (the warm-started actor is kept)
# The critic's privileged inputs: fly_g1_policy.rl.env.CRITIC_EXTRAS (heading-frame velocity, pelvis height,
# yaw drift).
save_every: 10                   # iterations between state.pt / log.csv / curves.png
threads: 2                       # torch threads of the learner
