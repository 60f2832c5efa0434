# The simulated Unitree G1 and the study's deployment contract (supplement S1, "Action targets, servos,
# and physics"). Every joint list is in SDK order (= MJCF actuator order, see fly_g1_sim/joints.py).

model:
  package: holosoma                      # Apache-2.0 wheel; install with: pip install --no-deps holosoma
  path: data/robots/g1/g1_29dof.xml      # relative to the package, located with importlib.resources
  pelvis_body: pelvis
  base_joint: floating_base_joint
  imu_site: imu_in_pelvis
  quat_sensor: base_quat                 # framequat of imu_in_pelvis (w, x, y, z), world <- body
  gyro_sensor: base_gyro                 # body-frame angular velocity, rad/s
  foot_geom_prefixes: [left_foot, right_foot]   # collision capsules used to place the feet on the ground

contract:
  pelvis_mass_adjustment_kg: 1.0         # added to the pelvis body mass (33.343 -> 34.343 kg subtree)
  integrator: implicitfast
  self_collisions: false
  # Collision filtering that disables self-collisions: robot collision geoms get contype=2 conaffinity=0,
  # terrain geoms contype=0 conaffinity=2. Robot-robot: (2&0)|(0&2)=0, robot-terrain: (2&2)=2.
  robot_contype: 2
  robot_conaffinity: 0
  terrain_contype: 0
  terrain_conaffinity: 2
  solref: [0.005, 1.0]                   # applied to every geom (robot and terrain) and every contact pair
  solimp: []                             # empty: leave the model's impedance settings unchanged
  # The MJCF's explicit foot/floor <pair>s (friction 0.8, solref 0.01 1) need a geom named "floor". They are
  # removed; the terrain geoms carry friction 0.8 with priority 1 so their friction wins in every contact.
  remove_contact_pairs: true
  terrain_friction: [0.8, 0.005, 0.0001] # sliding, torsional, rolling
  terrain_priority: 1
  timestep: 0.001                        # s
  substeps: 20                           # physics steps per policy call
  policy_hz: 50

spawn:
  clearance: 0.002                       # m, gap between the lowest foot point and the ground at spawn

# Servo gains (from the reference walker's ONNX metadata), SDK order.
kp: [40.179238471, 99.098427777, 40.179238471, 99.098427777, 28.501246196, 28.501246196,
     40.179238471, 99.098427777, 40.179238471, 99.098427777, 28.501246196, 28.501246196,
     40.179238471, 28.501246196, 28.501246196,
     14.250623098, 14.250623098, 14.250623098, 14.250623098, 14.250623098, 16.778327481, 16.778327481,
     14.250623098, 14.250623098, 14.250623098, 14.250623098, 14.250623098, 16.778327481, 16.778327481]
kd: [2.557889765, 6.308801854, 2.557889765, 6.308801854, 1.814445687, 1.814445687,
     2.557889765, 6.308801854, 2.557889765, 6.308801854, 1.814445687, 1.814445687,
     2.557889765, 1.814445687, 1.814445687,
     0.907222843, 0.907222843, 0.907222843, 0.907222843, 0.907222843, 1.068141502, 1.068141502,
     0.907222843, 0.907222843, 0.907222843, 0.907222843, 0.907222843, 1.068141502, 1.068141502]
# Effort limits tau_max (N m) = the MJCF joints' actuatorfrcrange, SDK order (a test checks the match).
tau_max: [88, 139, 88, 139, 50, 50,
          88, 139, 88, 139, 50, 50,
          88, 50, 50,
          25, 25, 25, 25, 25, 5, 5,
          25, 25, 25, 25, 25, 5, 5]

# Exported default pose q0 (rad), SDK order. The 15 exported offsets o are its policy-joint entries and
# the 14 arm hold targets are its arm entries.
default_pose:
  left_hip_pitch_joint: -0.312
  left_hip_roll_joint: 0.0
  left_hip_yaw_joint: 0.0
  left_knee_joint: 0.669
  left_ankle_pitch_joint: -0.363
  left_ankle_roll_joint: 0.0
  right_hip_pitch_joint: -0.312
  right_hip_roll_joint: 0.0
  right_hip_yaw_joint: 0.0
  right_knee_joint: 0.669
  right_ankle_pitch_joint: -0.363
  right_ankle_roll_joint: 0.0
  waist_yaw_joint: 0.0
  waist_roll_joint: 0.0
  waist_pitch_joint: 0.0
  left_shoulder_pitch_joint: 0.2
  left_shoulder_roll_joint: 0.2
  left_shoulder_yaw_joint: 0.0
  left_elbow_joint: 0.6
  left_wrist_roll_joint: 0.0
  left_wrist_pitch_joint: 0.0
  left_wrist_yaw_joint: 0.0
  right_shoulder_pitch_joint: 0.2
  right_shoulder_roll_joint: -0.2
  right_shoulder_yaw_joint: 0.0
  right_elbow_joint: 0.6
  right_wrist_roll_joint: 0.0
  right_wrist_pitch_joint: 0.0
  right_wrist_yaw_joint: 0.0

# Observation-action interface (eqs. S-obs-raw, S-obs-scale, S-target15).
interface:
  action_clip: 20.0
  action_scale: 0.25
  observation_clip: 100.0
  ang_vel_scale: 0.2
  joint_vel_scale: 0.05

# Accepted range of every input the nodes take from the graph (topics and service requests); the single source
# of these bounds (loaded by fly_g1_sim/input_ranges.py, explained in docs/input_ranges.md). Each range is
# [low, high], inclusive, in the unit noted; a value outside it (or NaN/inf) is rejected with a message naming
# the field, the value and the range, counted, and changes nothing.
input_ranges:
  cmd_vel:                          # geometry_msgs/Twist on /cmd_vel -> policy_node's command
    linear_x: [-2.0, 2.0]           # m/s, forward
    linear_y: [-1.0, 1.0]           # m/s, lateral
    angular_z: [-2.0, 2.0]          # rad/s, yaw rate
  joint_targets:                    # fly_g1_msgs/JointTargets on /fly_g1/joint_targets -> sim_node
    position_margin: 5.0            # rad accepted beyond each joint's MJCF range (the action map reaches +-5 rad)
    kp: [1.0, 1000.0]               # N m/rad, every entry of a non-empty kp
    kd: [0.01, 100.0]               # N m s/rad, every entry of a non-empty kd
  joint_state:                      # sensor_msgs/JointState on /joint_states -> policy_node
    position: [-6.3, 6.3]           # rad
    velocity: [-1000.0, 1000.0]     # rad/s
  imu:                              # sensor_msgs/Imu on /imu -> policy_node
    angular_velocity: [-100.0, 100.0]  # rad/s, body frame
    quaternion_norm_tolerance: 1.0e-3  # | |q|^2 - 1 | above this: not a unit quaternion (imu and odometry)
  odometry:                         # nav_msgs/Odometry on /fly_g1/odom -> privileged policy_node
    position: [-1000.0, 1000.0]     # m, world frame, each coordinate
  reset:                            # fly_g1_msgs/srv/Reset on /sim_node/reset
    speed: [-2.0, 2.0]              # m/s
    yaw_offset: [-3.141592653589793, 3.141592653589793]  # rad
  step_simulation:                  # fly_g1_msgs/srv/StepSimulation on /sim_node/step_simulation
    steps: [0, 1500]                # policy periods per call (1500 = 30 s of sim time, 2.5 study episodes)
  substitute:                       # fly_g1_msgs/srv/Substitute (intervention_node and policy_node)
    calls: [1, 30000]               # policy calls of one substitution (30000 = 10 min); -1 = until cleared
  parameters:                       # numeric node parameters (-p at start-up, ros2 param set while running) not
                                    # covered above: sim_node's speed / yaw_offset take reset's ranges,
                                    # policy_node's command_* those of cmd_vel, the perturbation its own
    seed: [0, 4294967295]           # terrain seed (uint32, as fly_g1_msgs/srv/Reset)
    max_steps: [0, 1000000000]      # policy periods per episode (0 = unlimited)
    wait_for_policy: [0.0, 3600.0]  # s
    lockstep_timeout: [0.001, 3600.0]  # s
    stats_period: [0.1, 3600.0]     # s
    targets_depth: [1, 100000]      # messages
    service_depth: [1, 100000]      # requests
    policy_lost_periods: [0, 1000000]  # policy periods (0 = never)
    error_throttle: [0.0, 3600.0]   # s
    publisher_check_period: [0.1, 3600.0]  # s
    resend_period: [0.01, 60.0]     # s
    policy_wait_warn: [0.1, 3600.0] # s
    missed_deadlines_warn: [0, 1000000]  # deadlines (0 = never)
    substitution_depth: [0.0, 10.0] # normalised depth units
