# The one thing to source (ROS habit, like /opt/ros/jazzy/setup.bash), from any directory:
#
#     source tools/setup_env.sh        # bash or zsh; twice is the same as once
#
# It puts the project's .venv (made by tools/setup.sh) in front of the ROS search paths, so the
# ament index finds segman_msgs and segman_ros there (`ros2 interface show
# segman_msgs/srv/PlanManipulation`, `ros2 run segman_ros segman_planner`,
# `ros2 launch segman_ros segman_planner.launch.py` when ros2cli and launch are installed in the
# environment), and keeps DDS on this machine with the settings of tools/env.sh (decided in
# segman_ros/ros_env.py): ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID other than 0.
# The domain id is yours when you exported one (other than 0) before sourcing; else it is derived
# from your user id, so every terminal that sources this file meets the same graph.
#
# Sets: AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH, PATH, LD_LIBRARY_PATH (each gets .venv, .venv/bin or
# .venv/lib in front, once), ROS_VERSION, ROS_PYTHON_VERSION, ROS_DISTRO, ROS_DOMAIN_ID,
# ROS_AUTOMATIC_DISCOVERY_RANGE; unsets ROS_LOCALHOST_ONLY, ROS_STATIC_PEERS and the ROS wheels'
# bootstrap guard. PYTHONPATH is left alone: the venv's python3 (first on PATH) finds its packages.

_segman_setup_env() {
  local root venv src
  if [ -n "${BASH_VERSION:-}" ]; then
    src="${BASH_SOURCE[0]}"
  elif [ -n "${ZSH_VERSION:-}" ]; then
    eval 'src="${(%):-%x}"'
  else
    src="${SEGMAN_ROOT:-.}/tools/setup_env.sh"   # other shells: set SEGMAN_ROOT first
  fi
  root="$(cd "$(dirname "$src")/.." && pwd)" || return 1
  venv="$root/.venv"
  if [ ! -x "$venv/bin/python" ] || [ ! -d "$venv/share/segman_msgs" ]; then
    echo "setup_env.sh: $venv is not set up; run: bash $root/tools/setup.sh" >&2
    return 1
  fi

  _segman_prepend() {  # _segman_prepend VAR DIR: DIR first in the colon list VAR, exactly once
    local current
    eval "current=\"\${$1:-}\""
    case ":$current:" in
      *":$2:"*) ;;
      *) eval "export $1=\"$2${current:+:$current}\"" ;;
    esac
  }
  _segman_prepend AMENT_PREFIX_PATH "$venv"
  _segman_prepend CMAKE_PREFIX_PATH "$venv"
  _segman_prepend PATH "$venv/bin"
  _segman_prepend LD_LIBRARY_PATH "$venv/lib"
  unset -f _segman_prepend

  export ROS_VERSION=2 ROS_PYTHON_VERSION=3 ROS_DISTRO=jazzy
  # An inherited guard would keep the wheels' bootstrapper from setting up its library path.
  unset _ROS_WHEELS_BOOTSTRAP_COMPLETE

  # A domain id of one's own that every terminal agrees on, in ros_env.py's range.
  if [ -z "${ROS_DOMAIN_ID:-}" ] || [ "$ROS_DOMAIN_ID" = "0" ]; then
    ROS_DOMAIN_ID="$(python3 -c 'import os, sys; sys.path.insert(0, sys.argv[1]); import ros_env as r
print(r._DOMAIN_LO + os.getuid() % (r._DOMAIN_HI - r._DOMAIN_LO + 1))' "$root/segman_ros")" || return 1
    export ROS_DOMAIN_ID
  fi
  # The localhost-only DDS settings, from the one place that decides them.
  if [ -n "${BASH_VERSION:-}" ]; then
    . "$root/tools/env.sh"
  else  # tools/env.sh finds itself through BASH_SOURCE; this is the same call
    eval "$(python3 "$root/segman_ros/ros_env.py" --shell)"
  fi
}
_segman_setup_env
_segman_status=$?
unset -f _segman_setup_env
if [ "$_segman_status" -ne 0 ]; then unset _segman_status; return 1 2>/dev/null || exit 1; fi
unset _segman_status
