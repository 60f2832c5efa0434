# ROS parameters of policy_node.
policy_node:
  ros__parameters:
    controller: t_graph       # t_graph | reference | hold
    checkpoint: ""            # ONNX file for t_graph; empty = config/models.yaml t_graph (reference: from its package)
    command_vx: 0.5           # default forward command [m/s] until /cmd_vel arrives
    command_vy: 0.0
    command_yaw_rate: 0.0
    publish_full_state: false # include the full 3,609-state h in /fly_g1/core_state
    substitution_depth: 0.5   # |d| of the depth substitutions (depth_neg/pos/alt), normalised depth units
    error_throttle: 2.0       # [s] throttle of bad-input error logs
    publisher_check_period: 1.0  # [s] how often to look for other publishers of /fly_g1/joint_targets (a second policy_node)
    motor_state_reset: false  # start with the motor-state reset on (the study's reset runs); toggle via the service

