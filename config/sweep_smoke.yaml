# A tiny variant of sweep.yaml (base) for tests: one terrain, one condition, short episodes, two kinds.
base: sweep
output: results/sweep_smoke
terrains:
  - name: flat
    seeds: [0]
yaw_offsets: [0.0]
policy_calls: 25                   # 0.5 s episodes (success needs 0.7 x v x 0.5 s)
perturbations:
  push_impulse: [20.0]
  payload_mass: [5.0]
  friction_scale: []
  motor_strength: []
  obs_noise_std: []
  obs_latency: []
  push:
    directions: [0.0]
    time: 0.2
workers: 0
bootstrap: 200
