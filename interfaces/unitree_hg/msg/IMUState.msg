# The pelvis IMU (unitree_hg, field list as in unitree_ros2; licence: ../LICENSE-NOTE.md).
float32[4] quaternion     # body -> world, w first
float32[3] gyroscope      # body angular velocity [rad/s]
float32[3] accelerometer  # specific force [m/s^2]
float32[3] rpy            # roll, pitch, yaw [rad]
int16 temperature         # [deg C]
