# The blind teacher's second stage: the swing held high over more of the step (docs/r1.md, blind teacher):
#   python -m fly_g1_policy.rl --config rl_blind_high --init-from <rl_blind export> --out runs/blind_high
# A foot that cannot see where the riser is must lift early, carry high and land late: the swing-height
# target reaches its apex at 0.3 of the clock's swing weight, and a linear shortfall term keeps a gradient
# for feet far below the target (the Gaussian kernel of feet_swing_height has almost none there).
# A variant of rl_blind.yaml (base) that changes only what is listed here.
base: rl_blind
rewards:
  feet_swing_height:
    weight: 2.0
    params: {apex: 0.15, sigma: 0.05, plateau: 0.3}   # m, m, -
  swing_clearance:               # swing-weighted shortfall (m) below `target` above the highest ground ahead
    weight: -5.0
    params: {target: 0.1}        # m
