# The residual's second stage (docs/r1.md, residual run 9): rl_stairs_residual.yaml (base) with 45 % of the
# episodes upstairs and 25 % downstairs, the other terrains replayed.
#   python -m fly_g1_policy.rl --config rl_stairs_residual_mixed --init-from STAGE1.onnx --out runs/r1_residual_mixed
# A variant that changes only what is listed here.
base: rl_stairs_residual
curriculum:
  weights:
    flat: 0.06
    rough: 0.06
    uphill: 0.06
    downhill: 0.04
    upstairs: 0.45
    downstairs: 0.25
    discrete_steps: 0.08
