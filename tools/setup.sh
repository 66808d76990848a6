#!/usr/bin/env bash
# One idempotent set-up step, called by both README commands (tools/demo.sh, tools/test.sh).
#   1. checks the prerequisites (Python 3.11, cmake, a C/C++ compiler, Python headers);
#   2. creates .venv inside the repo and installs requirements.txt (ROS 2 Jazzy wheels, planning
#      stack, test tools) when requirements.txt changed;
#   3. builds msg_defs/ (the segman_msgs interface package) with CMake against the wheels and
#      installs it into .venv, when an interface file changed;
#   4. installs segman_ros itself (editable) into .venv.
# Each step leaves a stamp in .venv; a second run skips what is done and takes seconds.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
BUILD="$ROOT/build"
PY="${SEGMAN_PYTHON:-python3}"

say() { printf '[setup] %s\n' "$*" >&2; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }
stamp_ok() { [ -f "$VENV/.stamp-$1" ] && [ "$(cat "$VENV/.stamp-$1")" = "$2" ]; }
hash_of() { cat "$@" | sha256sum | cut -c1-16; }

# --- 1. prerequisites
command -v "$PY" >/dev/null 2>&1 || die "no '$PY' on PATH: install CPython 3.11 (or set SEGMAN_PYTHON)."
pyver="$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
[ "$pyver" = "3.11" ] || die "'$PY' is Python $pyver; the ROS 2 Jazzy wheels need CPython 3.11 (set SEGMAN_PYTHON)."
"$PY" -c 'import venv, ensurepip' 2>/dev/null || die "Python's venv/ensurepip modules are missing (Debian: apt-get install python3.11-venv)."
command -v cmake >/dev/null 2>&1 || die "cmake is missing (Debian: apt-get install cmake); it builds msg_defs/."
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || die "no C compiler (Debian: apt-get install build-essential)."
command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || die "no C++ compiler (Debian: apt-get install g++)."
pyinc="$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
[ -f "$pyinc/Python.h" ] || die "Python headers missing ($pyinc/Python.h; Debian: apt-get install python3.11-dev)."

# --- 2. virtual environment and pinned requirements
if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV"
  "$PY" -m venv "$VENV"
fi
# The wheels' bootstrapper re-executes the venv's Python with a guard variable; a guard inherited
# from another venv would skip that and break 'import rclpy' (see README, "Set-up").
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
req_hash="$(hash_of "$ROOT/requirements.txt")"
if ! stamp_ok requirements "$req_hash"; then
  say "installing requirements.txt into .venv (a minute on a cold cache)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$ROOT/requirements.txt"
  echo "$req_hash" > "$VENV/.stamp-requirements"
fi

# --- 3. the interface package
msg_hash="$(cd "$ROOT" && hash_of requirements.txt msg_defs/CMakeLists.txt msg_defs/package.xml msg_defs/msg/* msg_defs/srv/* msg_defs/action/*)"
if ! stamp_ok msgs "$msg_hash" || ! "$VENV/bin/python" -c 'import segman_msgs.srv' 2>/dev/null; then
  say "building msg_defs/ (segman_msgs) with CMake (about 30 s)"
  rm -rf "$BUILD/segman_msgs"
  mkdir -p "$BUILD/segman_msgs"
  export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
  cmake -S "$ROOT/msg_defs" -B "$BUILD/segman_msgs" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_INSTALL_PREFIX="$VENV" -DPython3_EXECUTABLE="$VENV/bin/python" \
    -DBUILD_TESTING=OFF > "$BUILD/segman_msgs.configure.log" 2>&1 \
    || { tail -30 "$BUILD/segman_msgs.configure.log" >&2; die "configuring msg_defs/ failed (log: $BUILD/segman_msgs.configure.log)"; }
  cmake --build "$BUILD/segman_msgs" -j "$(nproc)" > "$BUILD/segman_msgs.build.log" 2>&1 \
    || { tail -30 "$BUILD/segman_msgs.build.log" >&2; die "building msg_defs/ failed (log: $BUILD/segman_msgs.build.log)"; }
  cmake --install "$BUILD/segman_msgs" > "$BUILD/segman_msgs.install.log" 2>&1 \
    || die "installing msg_defs/ failed (log: $BUILD/segman_msgs.install.log)"
  "$VENV/bin/python" -c 'import segman_msgs.srv, segman_msgs.action, segman_msgs.msg' \
    || die "segman_msgs was built but does not import from .venv"
  echo "$msg_hash" > "$VENV/.stamp-msgs"
fi

# --- 4. segman_ros itself (editable: the source tree is what runs)
pkg_hash="$(hash_of "$ROOT/setup.py" "$ROOT/package.xml")"
if ! stamp_ok package "$pkg_hash" || ! "$VENV/bin/python" -c 'import segman_ros' 2>/dev/null; then
  say "installing segman_ros (editable) into .venv"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e "$ROOT"
  echo "$pkg_hash" > "$VENV/.stamp-package"
fi
bash "$ROOT/tools/venv_ament_index.sh" "$VENV"   # segman_ros in the venv's ament index
say "ready: $VENV"
