# ROS parameters of recorder_node.
recorder_node:
  ros__parameters:
    output: ""                # bag directory; empty = bags/<timestamp>
    all_topics: true
    topics: [""]              # used when all_topics is false
