#!/usr/bin/env bash
# Run the node graph on a few generated terrains, one after the other, and collect each run's
# verdict from its machine-readable summary (./lgrhp run --summary-json, schema in
# ros_ws/lgrhp_cli/lgrhp_cli/summary.py).
#
#   examples/run_many.sh [FAMILY [SEED...]]       e.g.  examples/run_many.sh CS1 0 1 2
#
# FAMILY: flat (default), CS1, CS2 or CS2-any; SEEDS default to 0 1. Environment: CYCLES (steps
# per run, default 4; 0 = the whole terrain), METHOD (lgrhp or baseline), OUT (default
# build/run_many). Each run leaves OUT/NAME.json (its summary), OUT/NAME.log (what it printed),
# its bag in OUT/bags/NAME and its logs in OUT/runs/NAME. Exits 1 if any run failed.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
family="${1:-flat}"
[ $# -gt 0 ] && shift
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(0 1)
out="${OUT:-$repo/build/run_many}"
mkdir -p "$out"

failed=0
printf '%-22s %-10s %-9s %-6s %-13s %s\n' run verdict walked fell "cycles on time" "exit"
for seed in "${seeds[@]}"; do
  name="${family}_${seed}_$(date +%Y%m%d_%H%M%S)"
  status=0
  # ./lgrhp run exits 0 when the robot walked every step, 1 when the run failed (a fall, a failed
  # episode), 2 when it refused its input, and with the launcher's status when a node failed
  "$repo/lgrhp" run --family "$family" --seed "$seed" --cycles "${CYCLES:-4}" --method "${METHOD:-lgrhp}" \
    --name "$name" --output-dir "$out/bags" --run-dir "$out/runs/$name" --summary-json "$out/$name.json" \
    > "$out/$name.log" 2>&1 || status=$?
  [ "$status" -eq 0 ] || failed=1
  if [ ! -f "$out/$name.json" ]; then  # refused before it started: no summary, the reason is in the log
    printf '%-22s %-10s %-9s %-6s %-13s %s   (%s)\n' "$name" refused - - - "$status" "$(tail -1 "$out/$name.log")"
    continue
  fi
  # the summary is plain JSON: any language reads it; here Python's standard library
  python3 - "$out/$name.json" "$name" "$status" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
walked = f"{s['steps_walked']}/{s['cycles']['asked']}" if s["steps_walked"] is not None else "-"
on_time = f"{s['cycles']['online']}/{s['cycles']['planned']}"
print(f"{sys.argv[2]:<22} {s['verdict']:<10} {walked:<9} {'yes' if s['fell'] else 'no':<6} {on_time:<13} {sys.argv[3]}")
PY
done
exit "$failed"
