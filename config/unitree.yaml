# ROS parameters of the Unitree-interface nodes (docs/unitree.md): the bridge between the project's topics
# and unitree_hg LowCmd / LowState, and the strict simulated G1 that speaks LowCmd / LowState.
unitree_bridge:
  ros__parameters:
    lowstate_topic: /lowstate   # DDS rt/lowstate
    lowcmd_topic: /lowcmd       # DDS rt/lowcmd
    tick_period: 0.001          # [s] LowState tick unit: /joint_states + /imu are stamped tick x this, one per policy period
    rate: 500.0                 # [Hz] LowCmd re-sent at this rate (the G1 examples: every 2 ms)
    stale_periods: 5            # policy periods (50 Hz) without targets in mode policy: damping
    state_timeout: 0.1          # [s] LowState tick not advancing this long: lost (damping)
    ramp_time: 3.0              # [s] ramp from the measured pose to the spawn pose after ~/start
    tilt_limit: 0.8             # [rad] |roll| or |pitch| of the IMU beyond this in ramp or policy: damping
    target_fault_margin: 0.5    # [rad] a policy target beyond the joint limits by more: fault (damping); within it: clamped to the limits
    damping_kd_scale: 1.0       # damping: kp = 0, kd = this x the contract kd (config/robot.yaml)
    kp_cap_scale: 1.5           # policy gains capped at this x the contract kp
    kd_cap_scale: 1.5           # policy gains capped at this x the contract kd
    peer_wait: 2.0              # [s] discovery wait before checking that no other node publishes LowCmd
    peer_check_period: 1.0      # [s] how often another LowCmd publisher is looked for (found: damping)
    shutdown_damping: 0.2       # [s] damping commands sent after Ctrl-C before the node exits
    wait_for_subscriber: ""     # lockstep: forward LowState only once this node (e.g. recorder_node) subscribes /joint_states, /imu, /lowstate, /fly_g1/odom
    subscriber_settle: 3.0      # [s] and only this long after it first does (a listed subscription gets messages ~2-3 s later under load)
    lockstep: false             # SIMULATION ONLY (unitree_sim_node mode lockstep): one tagged LowCmd per LowState / targets, no ramp
    frame_id: pelvis            # frame of /imu
    error_throttle: 2.0         # [s] minimum interval between repeated bad-input error logs
unitree_sim_node:
  ros__parameters:
    mode: realtime              # realtime: 50 Hz against the wall clock | lockstep: wait for the LowCmd answering each LowState
    lowstate_topic: /lowstate
    lowcmd_topic: /lowcmd
    terrain: flat               # one of config/terrains.yaml
    speed: 0.5                  # forward speed command v [m/s] announced on /cmd_vel at reset
    yaw_offset: 0.0             # initial yaw offset [rad]
    seed: 0                     # terrain seed; 0 = the evaluation instance
    hoist: false                # a simulated hoist (elastic band on hoist_body, anchored where it spawns); ~/set_hoist switches it
    hoist_body: torso_link      # the body the band holds (at its centre of mass), like a hoist on the torso
    hoist_stiffness: 3000.0     # [N/m]
    hoist_damping: 300.0        # [N s/m]
    mode_machine: 5             # the robot type the LowState announces; LowCmds must copy it
    wait_for_bridge: 15.0       # [s] lockstep: re-send LowState 0 every 0.5 s until a LowCmd answers, at most this long
    lockstep_timeout: 1.0       # [s] wall time to wait for the answering LowCmd before holding the previous one
    max_steps: 0                # policy periods per episode (0 = unlimited)
    end_on_termination: true    # stop advancing when a termination rule fires
    exit_when_done: false       # shut the node down when the episode ends
    publish_odometry: true      # base ground truth on /fly_g1/odom
    lowcmd_depth: 10            # KEEP_LAST depth of the LowCmd subscription (small: a backlog would apply old commands late)
    stats_period: 5.0           # [s] timing and input-count log period
    error_throttle: 2.0         # [s] minimum interval between repeated rejection logs
