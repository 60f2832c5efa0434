# Choices of `fly-g1 analyze`, `fly-g1 report` and `fly-g1 render` (figures, rendered frames, video).
# Display names of the terrains (the paper's condition table).
display_names:
  flat: "Flat"
  rough: "Rough, 0-6 cm"
  uphill: "Uphill, 10°"
  downhill: "Downhill, 10°"
  upstairs: "Upstairs, 10 cm"
  downstairs: "Downstairs, 10 cm"
  discrete_steps: "Discrete steps, 10 cm"
probe_kinds: [depth_neg, depth_pos, depth_alt, zero_upstream, zero_motor_state, zero_input]
probe_labels:
  depth_neg: "depth -0.5"
  depth_pos: "depth +0.5"
  depth_alt: "depth ±0.5 alternating"
  zero_upstream: "zero upstream state β"
  zero_motor_state: "zero motor state h"
  zero_input: "zero body-and-command p"
policy_hz: 50.0               # policy calls per second (call dt = 1 / policy_hz)
corridor_half_width: 3.0      # m, the +/-3 m corridor drawn on trajectories
traces:                       # forward-position traces: intact t_graph, yaw 0
  speed: 0.5
  terrains: [flat, rough, upstairs]
trajectory_cases:             # sampled x-y trajectories of the termination and drift cases (yaw 0)
  - [upstairs, 0.3]
  - [rough, 0.8]
  - [discrete_steps, 0.8]
activity:                     # core activity figure: intact t_graph episode
  terrain: rough
  speed: 0.5
  group_times: [2.0, 4.0, 8.0, 12.0]   # s
  class_every: 0.1                      # s
frames:
  width: 480                  # px
  height: 360
  backends: [egl, osmesa]     # MUJOCO_GL values tried in this order
  headlight_ambient: 0.45     # MuJoCo headlight intensities (0..1) for brighter frames
  headlight_diffuse: 0.7
  camera: {distance: 3.2, azimuth: 135.0, elevation: -18.0, lookat_height: 0.7}
  atlas: {speed: 0.5, time: 4.0}
  rough_sequence: {terrain: rough, speed: 0.5, times: [2.0, 4.0, 8.0, 12.0]}
  reset_matched: {terrain: flat, speed: 0.5, times: [0.40, 0.80, 1.28]}
  slope_stair: {terrains: [uphill, downhill, upstairs, downstairs], speed: 0.5, times: [2.0, 6.0]}
video:
  fps: 25                     # output frames per second (every policy_hz / fps-th state)
  width: 480
  height: 360
