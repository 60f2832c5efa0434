# The transforms of a TF tree (ROS 2's tf2_msgs/msg/TFMessage: same package, type and field list, so TF tools
# and bags recognise it). Published on /tf (moving frames) and /tf_static (fixed frames, latched).
geometry_msgs/TransformStamped[] transforms
