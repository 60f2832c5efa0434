# ROS parameters of intervention_node.
intervention_node:
  ros__parameters:
    publish_events: true      # publish every intervention start/end on /fly_g1/events
    policy_timeout: 5.0       # [s] wait for policy_node's /fly_g1/policy/* service and its answer
