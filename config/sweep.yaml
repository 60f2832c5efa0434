# The perturbation sweep (`fly-g1 sweep sweep`, docs/sweep.md): for T_graph against R1, how hard a push each
# survives, how much payload, which friction range, which motor strength, and how success falls off with
# sensor noise and latency. One perturbation kind is varied at a time (the others at their defaults), plus
# the unperturbed baseline; every level runs on every condition below.
output: results/sweep              # sweep directory (relative to the checkout)
controllers:
  t_graph: ""                      # checkpoint; empty = config/models.yaml t_graph
  reference: ""                    # R1 (config/models.yaml reference)
terrains:                          # fixed seeds (0 = the study's evaluation instance) and unseen random ones
  - name: flat
    seeds: [0]
  - name: rough
    seeds: [0]
    random_seeds: 2                # drawn from `seed` below
speeds: [0.5]                      # [m/s]
yaw_offsets: [-0.05, 0.0, 0.05]    # [rad]
repeats: 1                         # episodes per condition and level (each with its own episode seed)
seed: 0                            # draws the random terrain seeds and the episode seeds (noise)
policy_calls: null                 # per episode; null = config/protocol.yaml (600 calls, 12 s)
baseline: true                     # also run every condition unperturbed
perturbations:                     # fly_g1_sim/perturbation.py: levels per kind
  push_impulse: [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0]   # [N s] on the pelvis (robot ~34 kg)
  payload_mass: [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 5.0]           # [kg] on the torso
  friction_scale: [0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.5, 2.0]   # x the terrain's friction (0.8)
  motor_strength: [0.8, 0.85, 0.9, 0.95, 1.05, 1.1, 1.2]     # x every servo's kp, kd and torque limit
  obs_noise_std: [0.005, 0.01, 0.02, 0.03, 0.05, 0.1]       # std in units of the observation p
  obs_latency: [1]                                           # [policy calls] of the sensor input
  push:
    directions: [0.0, 1.5707963, 3.1415927, -1.5707963]      # [rad] forward, left, backward, right
    time: 3.0                      # [s] after the start (call 150)
    duration: 0.1                  # [s] the force acts (5 calls)
workers: 2                         # local processes (0 = in-process); --executor ray: CPUs of its head
ray:                               # `--executor ray` (docs/ray.md)
  max_retries: 3
  object_store_mb: 256
bootstrap: 2000                    # resamples of the median-E_v interval
confidence: 0.95                   # of the Wilson and bootstrap intervals
