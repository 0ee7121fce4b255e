#!/usr/bin/env bash
# Builds and installs the lgrhp_msgs interface package into a Python environment made
# from the ROS 2 Jazzy PyPI wheels:
#
#   ros_ws/build_msgs.sh VENV_DIR [BUILD_DIR]
#
# lgrhp_msgs/CMakeLists.txt is the standard ament_cmake file (it builds unchanged with colcon
# in a ROS 2 Jazzy workspace). Two things differ from a ROS install here:
#  - AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH point at the environment, where the wheels put
#    their share/ and lib/ folders;
#  - cmake/fix_wheel_include_dirs.cmake is injected (CMAKE_PROJECT_INCLUDE) to rewrite the
#    wheels' exported include paths of the machine they were built on.
set -euo pipefail
venv="$(cd "$1" && pwd)"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
build="${2:-$root/build/lgrhp_msgs}"
mkdir -p "$build"
export AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv" PATH="$venv/bin:$PATH"
cmake -S "$root/lgrhp_msgs" -B "$build" \
  -DCMAKE_INSTALL_PREFIX="$venv" \
  -DCMAKE_BUILD_TYPE=Release \
  -DBUILD_TESTING=OFF \
  -DPython3_EXECUTABLE="$venv/bin/python" \
  -DCMAKE_PROJECT_INCLUDE="$here/cmake/fix_wheel_include_dirs.cmake" > "$build/configure.log" 2>&1 \
  || { tail -n 30 "$build/configure.log" >&2; echo "lgrhp_msgs: cmake configure failed (log: $build/configure.log)" >&2; exit 1; }
cmake --build "$build" -j "$(nproc)" > "$build/build.log" 2>&1 \
  || { tail -n 30 "$build/build.log" >&2; echo "lgrhp_msgs: build failed (log: $build/build.log)" >&2; exit 1; }
cmake --install "$build" > "$build/install.log" 2>&1 \
  || { tail -n 30 "$build/install.log" >&2; echo "lgrhp_msgs: install failed" >&2; exit 1; }
"$venv/bin/python" -c "import lgrhp_msgs.msg" \
  || { echo "lgrhp_msgs: built, but the Python module does not import" >&2; exit 1; }
