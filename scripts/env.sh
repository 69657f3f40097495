# Source this file for an interactive shell in the project's environment:
#   source scripts/env.sh
# It activates .venv, sources the colcon workspace and keeps DDS on this machine.
_icub_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export VIRTUAL_ENV="$_icub_root/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# shellcheck disable=SC1091
[ -f "$_icub_root/ros2_ws/install/local_setup.bash" ] && . "$_icub_root/ros2_ws/install/local_setup.bash"
# Shared-memory transport only: no UDP socket, nothing leaves the machine. On a robot
# network, unset FASTDDS_BUILTIN_TRANSPORTS. ROS_AUTOMATIC_DISCOVERY_RANGE must stay
# unset here: its LOCALHOST setting makes rmw_fastrtps add a UDP transport of its own
# (tests/integration/test_foundation.py sees the sockets then).
export FASTDDS_BUILTIN_TRANSPORTS=SHM
unset ROS_AUTOMATIC_DISCOVERY_RANGE
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# Processes started from separate shells talk only if they share a domain; tests and
# scripts choose their own.
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-57}"
export ICUB_GRASP_ROOT="$_icub_root"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
unset _icub_root
