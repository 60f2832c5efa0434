# The seven fixed terrain instances of the study (section "Terrain conditions and measures").
#
# World frame: +x is the commanded walking direction, z up. Every instance has
#   * a flat spawn area around the spawn point (0, 0): features start at x = feature_start = 1.0 m;
#   * features over feature_length = 16 m (x in [1, 17]): 0.8 m/s x 12 s = 9.6 m plus margin for overshoot;
#   * a flat run-out after the features (to ground.x_max);
#   * a nominal 6 m wide corridor |y| <= corridor_half_width = 3 m.
# Geometry (all heights in m):
#   flat            plane z = 0.
#   rough           heightfield over x in [-3, 23], |y| <= 3 (its extent IS the height-query domain);
#                   0.1 m grid spacing (261 x 61 samples), sample heights iid uniform in [0, 0.06] for
#                   x in [1, 17], zero elsewhere; MuJoCo triangulates each cell into two triangles and the
#                   height query interpolates on the same triangles. Floor plane 2 cm below (z = -0.02) so the
#                   robot never meets two coincident surfaces; leaving the extent terminates ("domain").
#   uphill          10 deg ramp rising from (x=1, z=0) over 16 m (to z = 2.821), then a flat plateau.
#   downhill        flat plateau at z = 2.821 up to x = 1, 10 deg ramp down to z = 0 at x = 17, then flat.
#   upstairs        53 treads of 0.30 m rising 0.10 m each from x = 1 (top 5.3 m from x = 16.6 on, plateau).
#   downstairs      plateau at 5.3 m up to x = 1, then 53 treads of 0.30 m descending 0.10 m each.
#   discrete_steps  grid of 0.5 m x 0.5 m blocks over x in [1, 17], |y| <= 3 (32 x 12 blocks), top heights iid
#                   uniform in [0, 0.10]; flat z = 0 elsewhere.
# Slopes and stairs span the whole ground width (|y| <= 10 m); the height-query domain of every terrain but
# rough is the ground extent x in [-10, 40], |y| <= 10. Random instances take a seed; the evaluation seed
# below is the default (RL training passes other seeds).

ground:
  x_min: -10.0
  x_max: 40.0
  half_width: 10.0
  box_depth: 0.2          # boxes reach this far below z = 0 so that no gap opens under any feature
corridor_half_width: 3.0
spawn_xy: [0.0, 0.0]
feature_start: 1.0
feature_length: 16.0

instances:
  flat:
    kind: flat
  rough:
    kind: heightfield
    height_min: 0.0
    height_max: 0.06
    resolution: 0.1
    x_min: -3.0
    x_max: 23.0
    half_width: 3.0
    base_thickness: 0.1
    floor_z: -0.02
    seed: 7
  uphill:
    kind: slope
    angle_deg: 10.0
  downhill:
    kind: slope
    angle_deg: -10.0
  upstairs:
    kind: stairs
    step_height: 0.10
    tread: 0.30
  downstairs:
    kind: stairs
    step_height: -0.10
    tread: 0.30
  discrete_steps:
    kind: blocks
    height_min: 0.0
    height_max: 0.10
    block_size: 0.5
    half_width: 3.0
    seed: 11
