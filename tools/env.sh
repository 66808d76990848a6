# Sourced by every launcher (tools/demo.sh, tools/test.sh, .ci/run): keeps DDS on localhost with a
# domain id of this run's own. The values come from segman_ros/ros_env.py, the one place that
# decides them.
_segman_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
eval "$(python3 "$_segman_root/segman_ros/ros_env.py" --shell)"
unset _segman_root
