#!/usr/bin/env bash
# Registers segman_ros in the ament index of the venv, as a ROS install of it would be registered:
#   .venv/share/ament_index/resource_index/packages/segman_ros   (the package marker)
#   .venv/share/segman_ros/{package.xml,config,launch}           (links to the source tree)
#   .venv/lib/segman_ros/segman_planner                          (link to .venv/bin/segman_planner,
#                                                                 where `ros2 run` and launch look)
# An editable pip install leaves setup.py's data_files out, so tools/setup.sh calls this after it.
# Idempotent; links rather than copies, so edits in the tree are what the index serves.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${1:-$ROOT/.venv}"
PKG=segman_ros

link() {  # link TARGET NAME: NAME -> TARGET, unless NAME is a real file or folder (a real install)
  if [ -e "$2" ] && [ ! -L "$2" ]; then return 0; fi
  ln -sfn "$1" "$2"
}
mkdir -p "$VENV/share/ament_index/resource_index/packages" "$VENV/share/$PKG" "$VENV/lib/$PKG"
[ -e "$VENV/share/ament_index/resource_index/packages/$PKG" ] \
  || cp "$ROOT/resource/$PKG" "$VENV/share/ament_index/resource_index/packages/$PKG"
link "$ROOT/package.xml" "$VENV/share/$PKG/package.xml"
link "$ROOT/config" "$VENV/share/$PKG/config"
link "$ROOT/launch" "$VENV/share/$PKG/launch"
link "$VENV/bin/segman_planner" "$VENV/lib/$PKG/segman_planner"
