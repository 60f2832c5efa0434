# A blind teacher for the student (issue: stairs without seeing them; docs/r1.md "A blind teacher"):
#   python -m fly_g1_policy.rl --config rl_blind --init-from models/r1_base.onnx --out runs/blind
# The frozen R1 base plus an ungated residual, both reading flat ground in place of the height scan
# (residual.blind), so the actor sees only what T_graph sees plus the walker's gait clock; the critic keeps
# the scan. The swing is shaped by a phase-based swing-height term whose apex is measured from the highest
# ground under or just ahead of the swing foot, a force-based stumble term and a shin-contact penalty.
# A variant of rl_stairs_residual.yaml (base) that changes only what is listed here.
base: rl_stairs_residual
residual:
  scale: 1.0                     # raw action units: targets move <= 0.25 rad (room for a 5-7 cm higher apex)
  gate: null                     # ungated: a blind actor has no scan to open a gate with
  blind: true
curriculum:
  weights:                       # 60 % of the episodes on stairs-like terrain
    flat: 0.1
    rough: 0.1
    uphill: 0.1
    downhill: 0.1
    upstairs: 0.3
    downstairs: 0.2
    discrete_steps: 0.1
  fixed_levels: null             # the success-rate levels: stair rises from 2 cm (level 0) up to 12 cm
rewards:
  feet_stumble: {weight: 0.0}    # replaced by the force form below
  feet_swing_height:             # per swinging side: exp(-(clearance - apex w)^2 / sigma^2), w the swing weight
    weight: 1.0
    params:
      apex: 0.15                 # m above the highest ground under or just ahead of the foot, at mid-swing
      sigma: 0.05                # m
  feet_stumble_force:            # sides whose horizontal contact force exceeds ratio x the vertical one
    weight: -1.0
    params: {ratio: 2.0}
  shin_contact: {weight: -1.0}   # shin contacts with the terrain
feet:
  lookahead: 0.15                # m ahead of the toe: the ground a swing foot must clear
  swing_phase_offset: 2.0        # rad: swing weight max(0, sin(phase + 2.0)) follows the walker's swing
  shin_geoms: [left_shin, right_shin]
