# The residual's first stage (docs/r1.md, residual run 8): rl_stairs_residual_mixed.yaml (base) with a gate
# that opens on drops as well as rises, so the residual also acts on descending stairs.
#   python -m fly_g1_policy.rl --config rl_stairs_residual_open --init-from models/r1_base.onnx --out runs/r1_residual_open
# A variant that changes only what is listed here.
base: rl_stairs_residual_mixed
residual:
  gate:
    rises_only: false
