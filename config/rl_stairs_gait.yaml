# R1 with the blind teacher's gait terms (the study's privileged reference keeps its scan):
#   python -m fly_g1_policy.rl --config rl_stairs_gait --init-from models/r1.onnx --out runs/r1_gait
# Continues the shipped residual (gated on rises in the scan) with the phase-based swing-height term, the
# force-based stumble term and the shin-contact penalty of rl_blind.yaml, on the stair curriculum.
# A variant of rl_stairs_residual.yaml (base) that changes only what is listed here.
base: rl_stairs_residual
curriculum:
  fixed_levels: null             # the success-rate levels: stair rises from 2 cm up to 12 cm
rewards:
  feet_stumble: {weight: 0.0}    # replaced by the force form below
  feet_swing_height:             # per swinging side: exp(-(clearance - apex w)^2 / sigma^2)
    weight: 1.0
    params: {apex: 0.15, sigma: 0.05}   # m (plateau 1: the clock's sine swing)
  feet_stumble_force:
    weight: -1.0
    params: {ratio: 2.0}
  shin_contact: {weight: -1.0}
feet:
  lookahead: 0.15
  swing_phase_offset: 2.0
  shin_geoms: [left_shin, right_shin]
