#!/usr/bin/env bash
# Creates or updates the project's environment (called by ./lgrhp when needed):
#   1. a Python 3.11 virtual environment with the pinned packages of requirements.lock,
#   2. the lgrhp_msgs interfaces built into it (build_msgs.sh, in the background),
#   3. the project's Python packages installed editable,
#   4. the controller's QP functions and tick compiled into the cache (in the background),
#   5. the MuJoCo Talos model.
# Finally it writes the set-up stamp ./lgrhp compares to decide whether to run this again.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$1"
stamp="$2"

python="${LGRHP_PYTHON:-}"
if [ -z "$python" ]; then
  for candidate in python3.11 python3; do
    if command -v "$candidate" >/dev/null && "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
      python="$candidate"; break
    fi
  done
fi
[ -n "$python" ] || { echo "lgrhp setup: needs Python 3.11 (the ROS 2 Jazzy wheels are built for cp311); set LGRHP_PYTHON" >&2; exit 1; }
command -v cmake >/dev/null || { echo "lgrhp setup: needs cmake (apt-get install cmake) to build lgrhp_msgs" >&2; exit 1; }
command -v c++ >/dev/null || { echo "lgrhp setup: needs a C/C++ compiler (apt-get install g++) to build lgrhp_msgs" >&2; exit 1; }

t0=$SECONDS
step() { echo "[lgrhp setup $(( SECONDS - t0 ))s] $*" >&2; }
if [ ! -x "$venv/bin/python" ]; then
  step "creating the virtual environment $venv"
  "$python" -m venv "$venv"
fi
pip=("$venv/bin/python" -m pip --disable-pip-version-check)
step "installing pinned packages (requirements.lock, two pip processes)"
"${pip[@]}" install --quiet "$(grep -E '^pip==' "$root/requirements.lock")" 2> >(grep -v "is ignored: it is neither" >&2)
# (filtered: this machine's pip configuration warns about every absent local index folder)
# The lock is the whole environment (ros_ws/tools/freeze_lock.py), so no resolution is needed
# (--no-deps; `pip check` below verifies it): its packages go in in two pip processes at once,
# the large binary wheels in one, the ROS wheels and the small packages in the other. pip
# installs one wheel after another, and unpacking is most of its time: 56 s instead of 94 s here.
mkdir -p "$root/build"
large='^(torch|casadi|mujoco|pin|coal|cmeel.*|eigenpy|numpy|scipy|matplotlib)=='
grep -vE '^(#|pip==)' "$root/requirements.lock" | grep -iE "$large" > "$root/build/lock-large.txt" || true
grep -vE '^(#|pip==)' "$root/requirements.lock" | grep -viE "$large" > "$root/build/lock-rest.txt"
pids=()
for part in large rest; do
  "${pip[@]}" install --quiet --no-deps -r "$root/build/lock-$part.txt" > "$root/build/setup-pip-$part.log" 2>&1 &
  pids+=($!)
done
for i in 0 1; do
  if ! wait "${pids[$i]}"; then
    part=$([ "$i" = 0 ] && echo large || echo rest)
    grep -v "is ignored: it is neither" "$root/build/setup-pip-$part.log" | tail -n 30 >&2
    echo "lgrhp setup: installing the pinned packages failed (log: build/setup-pip-$part.log)" >&2
    exit 1
  fi
done
# The interfaces need only the pinned packages, the controller's compiled code the project's
# packages as well: both build in the background (they are most of the set-up; on two cores
# they overlap) while the packages install and the MuJoCo model is written.
step "building lgrhp_msgs in the background"
msgs_log="$root/build/setup-msgs.log"
"$root/ros_ws/build_msgs.sh" "$venv" > "$msgs_log" 2>&1 &
msgs_pid=$!
compile_pid=""
trap 'kill $msgs_pid $compile_pid 2>/dev/null || true' EXIT
step "installing the project's packages"
packages=()
for p in lgrhp_core lgrhp_ros bags sim_node planner_node oracle_node controller_node offline ros_ws/lgrhp_cli; do
  [ -f "$root/$p/pyproject.toml" ] && packages+=(-e "$root/$p")
done
# compat mode: plain .pth path entries, so the package folders at the repository root can never
# shadow the packages as namespace packages when Python runs from there
"${pip[@]}" install --no-deps --no-build-isolation --config-settings editable_mode=compat "${packages[@]}" > "$root/build/setup-packages.log" 2>&1 \
  || { tail -n 30 "$root/build/setup-packages.log" >&2; echo "lgrhp setup: installing the project's packages failed" >&2; exit 1; }
step "compiling the controller's QP functions and its tick in the background (CasADi code generation, C and C++ compilers, about 1 min)"
compile_log="$root/build/setup-compile.log"
"$venv/bin/python" -P -m lgrhp_controller.build_qp_functions > "$compile_log" 2>&1 &
compile_pid=$!
step "generating the MuJoCo Talos model"
"$venv/bin/python" -P -m lgrhp_sim.mujoco_model >&2
step "waiting for lgrhp_msgs"
if ! wait "$msgs_pid"; then
  cat "$msgs_log" >&2
  exit 1
fi
step "waiting for the controller's compiled code"
if ! wait "$compile_pid"; then
  tail -n 20 "$compile_log" >&2
  echo "lgrhp setup: not everything compiled (log: $compile_log); the controller runs the rest interpreted or in Python (slower)" >&2
fi
trap - EXIT
"${pip[@]}" check >/dev/null || { echo "lgrhp setup: the environment has inconsistent dependencies" >&2; exit 1; }
echo "$3" > "$stamp"
step "done: $(du -sh "$venv" | cut -f1) in $venv"
