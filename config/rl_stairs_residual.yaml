# A residual policy on the frozen R1 for the stairs (docs/r1.md; make train-r1 runs its three stages):
#   python -m fly_g1_policy.rl --config rl_stairs_residual --init-from models/r1.onnx --out runs/r1_residual
# --init-from a plain R1 (models/r1_base.onnx) puts its actor in the frozen base; --init-from a residual R1
# (models/r1.onnx) continues its residual. Only the residual and the noise are trained.
# A variant of rl_stairs.yaml (base) that changes only what is listed here.
base: rl_stairs
snapshot_every: 30               # iterations between state copies in <out>/snapshots/ (rl.select candidates)
residual:                        # fly_g1_policy.rl.residual: base + gate x scale x tanh(MLP) on 15 outputs
  hidden: [128, 64]              # widths of the residual MLP (its last layer starts at zero)
  activation: elu                # elu | silu
  scale: 0.5                     # raw action units: the residual's bound (targets move <= 0.25 x 0.5 rad)
  gate:                          # residual weight from the scan's largest rise between x-adjacent points
    step_low: 0.07               # m: at or below, weight 0 (the base's action exactly)
    step_high: 0.09              # m: at or above, weight 1 (a 10 cm riser opens it fully)
    rises_only: true             # only ground rising along +x opens it: descending stairs keep R1's action
curriculum:
  weights:                       # fixed terrain sampling weights (normalised); the residual acts only where
                                 # the gate opens (rises of 7-9 cm and more), so its samples are upstairs
    flat: 0.03
    rough: 0.03
    uphill: 0.03
    downhill: 0.02
    upstairs: 0.75
    downstairs: 0.04
    discrete_steps: 0.10
  fixed_levels:                  # level indices held fixed (index 4 = difficulty 1.0: the evaluation's 10 cm)
    upstairs: 4
    downstairs: 4
ppo:
  learning_rate: 1.0e-4          # the residual's starting rate (a new network); adapted to desired_kl
  lr_bounds: [1.0e-5, 1.0e-3]
