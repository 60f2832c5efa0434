# ROS parameters of intervention_node.
intervention_node:
  ros__parameters:
    publish_events: true      # publish every intervention start/end on /fly_g1/events
