#!/usr/bin/env bash
# The sweep's own cost: N short runs through `deformservo sweep -j 1` against the same N
# `deformservo run` commands (read from the sweep's plan) in a shell loop, one at a time.
#   bash bench/sweep_overhead.sh [N]      (default 100; build/ must be built)
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-100}
bin=$PWD/build/bin/deformservo
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/short.yaml" <<EOF
name: short
base: $PWD/config/foam_three_angles_analytic.yaml
samples: $n
set:
  duration: 0.5
  controller.exploration.period: 0
  outputs.video: false
  outputs.plots: false
  outputs.log: false
random:
  seed: {integer: [1, 1000000]}
EOF
t0=$(date +%s.%N)
"$bin" sweep "$work/short.yaml" --out "$work/sweep" -j 1 >/dev/null 2>&1
t1=$(date +%s.%N)
# The same runs, as a user would type them.
python3 - "$work" "$bin" > "$work/loop.sh" <<'EOF'
import json, shlex, sys
work, exe = sys.argv[1], sys.argv[2]
plan = json.load(open(f"{work}/sweep/sweep.json"))
for r in plan["runs"]:
    sets = " ".join(f"--set {shlex.quote(o)}" for o in r["overrides"])
    print(f"{exe} run {plan['base']} --out {work}/loop/{r['run']} --quiet {sets} > /dev/null || true")
EOF
t2=$(date +%s.%N)
bash "$work/loop.sh"
t3=$(date +%s.%N)
python3 - "$t0" "$t1" "$t2" "$t3" "$n" <<'EOF'
import sys
t0, t1, t2, t3, n = map(float, sys.argv[1:])
sweep, loop = t1 - t0, t3 - t2
print(f"{int(n)} runs: sweep -j 1 {sweep:.2f} s ({sweep / n * 1e3:.0f} ms a run), shell loop "
      f"{loop:.2f} s ({loop / n * 1e3:.0f} ms a run); sweep / loop = {sweep / loop:.3f}")
EOF
