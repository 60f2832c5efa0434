# ROS parameters of replay_node (and `ros2 bag play`, which runs it in-process).
replay_node:
  ros__parameters:
    bag: ""                   # bag directory (or .mcap file) to play
    rate: 1.0                 # playback rate factor (0 = as fast as possible)
    topics: [""]              # play only these topics (empty = all)
    start_delay: 1.0          # [s] wait after creating the publishers (DDS discovery) before the first message
    wait_for_topics: [""]     # then wait until each of these topics' publishers has matched a subscription
    wait_timeout: 30.0        # [s] longest such wait; then play anyway, with a warning
    clock_hz: 50.0            # [Hz] synthesized /clock rate when the bag has no /clock (0 = none)
    qos_depth: 1000           # [messages] history depth of the playback publishers
    loop: false               # play the bag again and again
    exit_when_done: true      # shut down after the last message
