# ROS parameters of replay_node.
replay_node:
  ros__parameters:
    bag: ""                   # bag directory to play
    rate: 1.0                 # playback rate factor (0 = as fast as possible)
