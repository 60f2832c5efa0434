# Evaluation protocol of the study (section "Terrain conditions and measures", supplement E_v equation).
speeds: [0.3, 0.5, 0.8]          # forward command v (m/s); command = (v, 0, 0)
yaw_offsets: [-0.05, 0.0, 0.05]  # initial base yaw (rad)
duration_s: 12.0                 # T
policy_calls: 600                # T * 50 Hz
success_factor: 0.7              # success: survived all calls and world-x displacement >= 0.7 v T
termination:
  min_height: 0.4                # m, pelvis height above the ground under it ("height")
  max_tilt: 1.0                  # rad, |roll| or |pitch| ("orientation")
  # a non-finite ground-relative height (outside the height-query domain) terminates as "domain"
