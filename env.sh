# Source this file (bash or zsh): `source env.sh`.
# Puts the project venv, the colcon-built interfaces (fly_g1_msgs) and fly_g1_sim on the paths, selects
# Fast DDS with the project's loopback-only profile (every socket bound to 127.0.0.1) and a ROS_DOMAIN_ID,
# and, only where no real ros2cli is on PATH, this project's `ros2` command (bin/ros2).
if [ -n "${BASH_SOURCE[0]:-}" ]; then _fly_g1_root=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
else _fly_g1_root=$(cd "$(dirname "$0")" && pwd); fi
export FLY_G1_ROOT="$_fly_g1_root"
_fly_g1_venv=${FLY_G1_VENV:-$FLY_G1_ROOT/.venv}

if [ ! -f "$FLY_G1_ROOT/install/setup.sh" ] || [ ! -x "$_fly_g1_venv/bin/python" ]; then
  echo "fly_g1: not set up yet — run 'make setup' (or scripts/bootstrap.sh) first" >&2
  return 1 2>/dev/null || exit 1
fi

# A real ros2cli (e.g. /opt/ros/jazzy) seen before we touch PATH wins; ours is only a fallback.
_fly_g1_real_ros2=$(PATH=$(printf '%s' "$PATH" | tr ':' '\n' | grep -vxF "$FLY_G1_ROOT/bin" | paste -sd: -) command -v ros2 2>/dev/null || true)

VIRTUAL_ENV_DISABLE_PROMPT=1 . "$_fly_g1_venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in *":$_fly_g1_venv:"*) ;; *) export AMENT_PREFIX_PATH="$_fly_g1_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}";; esac
COLCON_TRACE= . "$FLY_G1_ROOT/install/local_setup.sh"

if [ -z "$_fly_g1_real_ros2" ]; then
  case ":$PATH:" in *":$FLY_G1_ROOT/bin:"*) ;; *) export PATH="$FLY_G1_ROOT/bin:$PATH";; esac
fi
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export FASTRTPS_DEFAULT_PROFILES_FILE="$FLY_G1_ROOT/ros/fastdds_loopback.xml"
export FASTDDS_DEFAULT_PROFILES_FILE="$FASTRTPS_DEFAULT_PROFILES_FILE"
# Do NOT set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (or ROS_LOCALHOST_ONLY): with it rmw_fastrtps adds a
# transport of its own that binds 0.0.0.0 and the external interface (measured with ss). The profile
# above alone keeps every socket on 127.0.0.1 (test/test_loopback.py checks it).
unset ROS_AUTOMATIC_DISCOVERY_RANGE ROS_LOCALHOST_ONLY ROS_STATIC_PEERS
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-42}
# headless MuJoCo rendering: Mesa software EGL works here (libOSMesa is not installed)
export MUJOCO_GL=${MUJOCO_GL:-egl}
export PYTHONPATH="$FLY_G1_ROOT${PYTHONPATH:+:$PYTHONPATH}"
unset _fly_g1_root _fly_g1_venv _fly_g1_real_ros2
