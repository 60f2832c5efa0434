# The distillation every resource-matched control arm runs (issue 22; `make controls`, config/controls.yaml):
# from its own initialisation, teacher R1 (models/r1.onnx), the same rollouts, samples and gradient steps for
# every arm; an arm differs only by its core (`control:` or `core_kind:`) and the seeds.
# A variant of train_r1_stairs.yaml (all seven terrains, takeover 0.7 for 20 calls, phase sync, observation
# at x_t) that changes only what is listed here.
base: train_r1_stairs
seed: 1000                    # the arm's training seed k adds k
core_init_seed: 0             # the arm's seed k: k (0 = the shipped core's initialisation)
init_from: null               # from the initialisation, not from a trained student
lineage: []
rollout:                      # the seven terrains equally, as the validation suite and the study weigh them
  terrains: {flat: 1, rough: 1, uphill: 1, downhill: 1, upstairs: 1, downstairs: 1, discrete_steps: 1}
iterations: 30                # the per-arm budget (docs/controls.md: how it was chosen)
max_wall_hours: 1.0
mixing:                       # teacher share of the executed action 1 -> 0 over the first third
  beta_start: 1.0
  beta_end: 0.0
  decay_iterations: 10
learner:
  lr: 5.0e-4
eval:
  every: 30                   # the final parameters only; the learning curves come from the snapshots
  conditions:
    - [flat, 0.3, 0.0]
    - [flat, 0.5, 0.0]
    - [flat, 0.8, 0.0]
snapshot_every: 10            # runs/controls/<arm>_s<seed>/snapshots/it_<i>.onnx: the validation curve
