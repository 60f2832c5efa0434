# PPO training of the privileged reference R1 (issue 8): python -m fly_g1_policy.rl --out runs/r1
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
  # Try 10 (session 6): run 8 passed 40/63 at this timestep but 33/63 at the contract's 1 ms x 20 and
  # fine-tuning at 1 ms x 20 alone (try 9) degraded; now a quarter of the envs roll out at 1 ms x 20.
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
rewards:                         # per call; names = fly_g1_policy.rl.rewards terms
  # Try 3 (alive 0.25, termination -20, lr up to 1e-3) walked faster first (progress 0.76 -> 0.92 of the
  # command) but then learnt to stand still (progress ~0, few falls): no alive bonus, a smaller fall
  # penalty, more weight on tracking and a lower lr ceiling now.
  # Try 12 (session 6): tracking in the start-heading frame (world rotated by the initial yaw) replaces
  # the heading-frame term: tries 1-9 could walk at speed in a turned direction at full reward.
  tracking_lin_vel: 0.0          # exp(-|v_xy - v*|^2 / sigma^2), heading frame
  tracking_lin_vel_start: 1.5    # the same in the start-heading frame (what progress along x measures)
  tracking_yaw_rate: 0.5         # exp(-w_z^2 / sigma^2)
  lin_vel_z: -0.2                # v_z^2
  ang_vel_xy: -0.05              # |w_xy|^2
  orientation: -2.0              # |g_xy|^2 (projected gravity)
  torques: -1.0e-5               # sum tau^2 (N m)^2
  action_rate: -0.01             # |a_t - a_(t-1)|^2 over the 15 acting outputs
  termination: -5.0              # on the study's termination rule
  # Try 7 (session 5): runs 1-6 fell on the first risers because the swing foot clears ~7 cm and catches
  # the 10 cm riser (diagnosed with fly_g1_policy.rl.feet on run 4's actor); these two shape only that.
  # Try 7 used riser_clearance -5 and rise_min 0.02: rough degraded (level 5 -> 2); try 8 is milder.
  feet_stumble: -1.0             # sides whose foot touches a vertical face (riser, block side)
  riser_clearance: -2.0          # m, swing-foot shortfall below `margin` over a riser just ahead
  # Try 10 (session 6): run 8's R1 turns steadily (flat 0.8 m/s ends 4.5-5.1 m to the side at 1 ms x 20)
  # and loses the progress along x; the heading-frame tracking terms do not see turning. Its first form,
  # heading_drift -2 (rad^2), made a fall cheaper than walking on once turned (falls 12 -> 27 % in 200
  # iterations). Try 11's bounded kernel (weight 1) cut the final drift from 1.0 to ~0.6 rad in 500
  # iterations but made standing still pay at 0.3 m/s (rough, downhill, downstairs 0/3 there); try 12
  # drops it.
  heading: 0.0                   # exp(-drift^2 / heading_sigma^2), drift = yaw now minus yaw at the start
feet:                            # thresholds of the foot terms (fly_g1_policy.rl.feet)
  lookahead: 0.10                # m along the heading: where the next riser is looked for
  max_normal_z: 0.5              # a foot contact with |n_z| below this is a stumble (a face steeper than 60 deg)
  rise_min: 0.05                 # m: ground ahead higher than under the foot by this = a riser to clear
  margin: 0.03                   # m: wanted swing-foot height above the riser top
heading_sigma: 0.35              # rad: at 0.35 rad of drift the heading term earns exp(-1) of its weight
# Try 13 (session 7): run 12 was upright but too slow on 10 deg uphill (0.3 m/s: 0.7-2.0 of 2.52 m; 0.5 m/s:
# 3.4-4.9 of 4.2 m); at sigma 0.35 half the commanded 0.3 m/s still earned exp(-0.18) = 0.83 of the term.
# Run 13 (2,773 iterations from run 12's actor): after ~350 worse iterations, uphill reached level 4-5 and
# upstairs 2-3; its last actor passes 47/63 at 1 ms x 20 (run 12's: 35/63).
# Its third start (session 8, the budget's last ~22 min, to 7410): downstairs level 4-5; the last actor
# passes 51/63 (downstairs 1/9 -> 7/9, upstairs 2/9 -> 0/9).
tracking_sigma: 0.25             # sigma (m/s, rad/s): standing still at 0.5 m/s earns exp(-4) of the term
ppo:
  gamma: 0.99
  lam: 0.95
  clip: 0.2
  epochs: 3
  minibatches: 2
  learning_rate: 1.0e-6          # start low (3e-4 gave KL 0.76 at the first actor update); adapted to desired_kl
  desired_kl: 0.01
  # Try 5 (ceiling 1e-4, from try 4's best) degraded: reward/call 1.3 -> 0.85 in 280 it. Tries 1-7 shared
  # this rate with the critic, which then never fitted (value loss ~240); try 8 gives it its own rate.
  lr_bounds: [1.0e-6, 5.0e-5]
  critic_learning_rate: 1.0e-3   # fixed; the critic's own Adam and gradient clip (fly_g1_policy.rl.ppo)
  value_coef: 1.0
  entropy_coef: 0.001
  max_grad_norm: 1.0
  init_noise_std: 0.1            # raw action units (target = q0 + 0.25 a); 0.25 made the walker fall
  min_noise_std: 0.03
  value_warmup: 30               # iterations that train the critic only (the warm-started actor is kept)
# The critic's privileged inputs: fly_g1_policy.rl.env.CRITIC_EXTRAS (heading-frame velocity, pelvis height,
# yaw drift).
save_every: 10                   # iterations between state.pt / log.csv / curves.png
threads: 2                       # torch threads of the learner
