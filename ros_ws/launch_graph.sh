#!/usr/bin/env bash
# Starts the LG-RHP graph's node processes and supervises them (ros2 launch has no wheel).
#
#   ros_ws/launch_graph.sh [--run-dir DIR] [--domain-id ID] [--duration SEC] NAME=COMMAND...
#
# Each NAME=COMMAND is one node process (COMMAND is run by bash, e.g.
# "lgrhp-recorder --ros-args -p output_dir:=bags"). All nodes share loopback-only DDS
# (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST), the domain id ID and the log folder
# DIR/logs (ROS_LOG_DIR), and each writes its output to DIR/logs/NAME.log.
#
# The run ends, and every node is stopped (SIGINT, then SIGTERM, then SIGKILL, each after
# LGRHP_STOP_GRACE_S seconds, default 10, as launch_ros's sigterm_timeout), when:
#   - Ctrl-C or SIGTERM reaches this script               -> exit 130 / 143
#   - --duration SEC have passed                            -> exit 0
#   - a node exits with status 0 (it finished its job)      -> exit 0
#   - a node exits with an error: it is named on stderr     -> exit 1
# Each stopped node's exit status is logged ("stopped NAME: exit status N").
#
# If this script itself dies (even by SIGKILL), its nodes get SIGTERM from the kernel
# (PR_SET_PDEATHSIG, set by setpriv here and again by each node's start-up,
# lgrhp_ros.runtime), stop cleanly and leave no orphan.
set -u

run_dir="" domain_id="" duration=""
while [ $# -gt 0 ]; do
  case "$1" in
    --run-dir) run_dir="$2"; shift 2 ;;
    --domain-id) domain_id="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --help|-h) sed -n '2,21p' "$0"; exit 0 ;;
    --) shift; break ;;
    -*) echo "launch_graph: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
[ $# -gt 0 ] || { echo "launch_graph: no nodes given (NAME=COMMAND ...)" >&2; exit 2; }
[ -n "$run_dir" ] || run_dir="$(mktemp -d -t lgrhp-run.XXXXXX)"
[ -n "$domain_id" ] || domain_id=$(( ($$ % 199) + 1 ))
mkdir -p "$run_dir/logs"

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="$domain_id"
export ROS_LOG_DIR="$run_dir/logs"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export PYTHONUNBUFFERED=1
export LGRHP_LAUNCHER_PID=$$
unset ROS_STATIC_PEERS

# the children's death signal when this script dies (util-linux setpriv; the nodes set it too)
die_with_me=()
command -v setpriv >/dev/null && die_with_me=(setpriv --pdeathsig TERM --)

declare -A pid_of name_of
names=()
log() { echo "[launch_graph] $*" >&2; }

for spec in "$@"; do
  name="${spec%%=*}" cmd="${spec#*=}"
  if [ "$name" = "$spec" ] || [ -z "$name" ]; then
    log "bad node spec '$spec' (expected NAME=COMMAND)"; exit 2
  fi
  # setsid: each node leads its own process group, so stopping it reaches its children too
  setsid "${die_with_me[@]}" bash -c "exec $cmd" >"$run_dir/logs/$name.log" 2>&1 </dev/null &
  pid_of[$name]=$!
  name_of[$!]=$name
  names+=("$name")
  log "started $name (pid $!)"
done
log "domain id $ROS_DOMAIN_ID, logs in $run_dir/logs"

alive() { kill -0 "$1" 2>/dev/null; }

stop_all() {
  local sig pid name deadline
  for sig in INT TERM KILL; do
    for name in "${names[@]}"; do
      pid=${pid_of[$name]}
      alive "$pid" && kill -s "$sig" -- "-$pid" 2>/dev/null
    done
    deadline=$(( SECONDS + ${LGRHP_STOP_GRACE_S:-10} ))
    [ "$sig" = KILL ] && deadline=$(( SECONDS + 2 ))
    while [ $SECONDS -lt $deadline ]; do
      local any=0
      for name in "${names[@]}"; do alive "${pid_of[$name]}" && any=1; done
      [ $any = 0 ] && break
      sleep 0.1
    done
    [ $any = 0 ] && break
    [ "$sig" != KILL ] && log "nodes still running after SIG$sig, escalating"
  done
  # reap (logging each node's exit status), and make sure no grandchild survived its group
  local code
  for name in "${names[@]}"; do
    kill -s KILL -- "-${pid_of[$name]}" 2>/dev/null
    [ "$name" = "${done_name:-}" ] && continue
    wait "${pid_of[$name]}" 2>/dev/null
    code=$?
    log "stopped $name: exit status $code"
  done
}

on_signal() { log "received SIG$1, stopping the graph"; stop_all; exit "$2"; }
trap 'on_signal INT 130' INT
trap 'on_signal TERM 143' TERM

timer_pid=""
if [ -n "$duration" ]; then
  "${die_with_me[@]}" sleep "$duration" &
  timer_pid=$!
fi

while :; do
  finished=""
  wait -n -p finished
  status=$?
  if [ -n "$timer_pid" ] && [ "$finished" = "$timer_pid" ]; then
    log "duration of ${duration} s reached, stopping the graph"
    stop_all; exit 0
  fi
  [ -n "$finished" ] || continue
  name=${name_of[$finished]:-}
  [ -n "$name" ] || continue
  done_name=$name
  if [ "$status" -eq 0 ]; then
    log "node '$name' finished, stopping the graph"
    [ -n "$timer_pid" ] && kill "$timer_pid" 2>/dev/null
    stop_all; exit 0
  fi
  log "node '$name' exited with status $status; its log ($run_dir/logs/$name.log) ends with:"
  tail -n 15 "$run_dir/logs/$name.log" | sed 's/^/    /' >&2
  [ -n "$timer_pid" ] && kill "$timer_pid" 2>/dev/null
  stop_all
  log "stopped the graph because node '$name' failed"
  exit 1
done
