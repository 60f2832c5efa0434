# ROS parameters of sim_node (defaults; override with --ros-args -p name:=value or --params-file).
sim_node:
  ros__parameters:
    mode: realtime            # realtime: 50 Hz against the wall clock | lockstep: wait for the targets answering each observation
    terrain: flat             # one of config/terrains.yaml
    speed: 0.5                # forward speed command v [m/s] announced on /cmd_vel at reset
    yaw_offset: 0.0           # initial yaw offset [rad]
    seed: 0                   # terrain seed; 0 = the evaluation instance
    hold_for_policy: true     # hold each episode at step 0 (no physics, no sim time) until a policy answers observation 0
    wait_for_policy: 15.0     # [s] lockstep ~/step_simulation at step 0: re-send observation 0 until a policy answers, at most this long
    resend_period: 0.5        # [s] period of re-sending observation 0 while waiting for a policy's first answer
    policy_wait_warn: 5.0     # [s] warn this often while no policy answers (held at step 0, or lockstep deadlines missed)
    missed_deadlines_warn: 3  # lockstep: warn after this many missed deadlines in a row (0 = never)
    wait_for_subscriber: ""   # node name (e.g. recorder_node): ~/step_simulation 0 at step 0 first waits for its matched subscriptions
    lockstep_timeout: 1.0     # [s] wall time to wait for targets in lockstep before holding the previous ones
    max_steps: 0              # policy periods per episode before the episode ends (0 = unlimited; the study: 600)
    end_on_termination: true  # stop advancing (hold the state) when a termination rule fires
    exit_when_done: false     # shut the node down when the episode ends (demo and study runs)
    start_paused: false
    publish_odometry: true    # base ground truth on /fly_g1/odom (nav_msgs/Odometry) for analysis
    stats_period: 5.0         # [s] how often to log rate / jitter / missed deadlines
    publisher_check_period: 1.0  # [s] how often to look for other publishers of /joint_states (a second sim_node)
    service_depth: 1000       # KEEP_LAST depth of the request queues of ~/reset, ~/set_pause, ~/step_simulation (a burst of concurrent calls beyond it is lost in transport)
    targets_depth: 1000       # KEEP_LAST depth of the /fly_g1/joint_targets subscription (a burst beyond it is lost in transport)
    policy_lost_periods: 25   # realtime: warn after this many policy periods (0.5 s) without joint targets (0 = never)
    frame_id: pelvis          # frame of /imu
    error_throttle: 2.0       # [s] minimum interval between repeated bad-input error logs
    publish_tf: true          # /tf every call; latched /tf_static, /robot_description, /fly_g1/terrain (MarkerArray)
    viewer: false             # open MuJoCo's passive viewer on the live simulation (needs a display)
    # perturbation of every episode (fly_g1_sim/perturbation.py, docs/sweep.md); the defaults change nothing
    push_impulse: 0.0         # [N s] push on the pelvis (0 = none)
    push_direction: 0.0       # [rad] push direction in the heading frame (0 forward, pi/2 left)
    push_time: 2.0            # [s] after the reset: the push's first policy call (20 ms grid)
    push_duration: 0.1        # [s] the push force acts this long (whole calls, at least one)
    payload_mass: 0.0         # [kg] added to the torso body
    friction_scale: 1.0       # factor on the terrain's friction
    motor_strength: 1.0       # factor on every servo's kp, kd and torque limit
    obs_noise_std: 0.0        # Gaussian noise std in units of the observation p on /imu and /joint_states
    obs_latency: 0            # policy calls /imu and /joint_states lag behind the state (0 or 1)
