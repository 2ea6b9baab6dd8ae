#!/usr/bin/env bash
# Runs every experiment of config/ (section 6 of the paper and the default) into results/,
# with all outputs, then prints one line per run. Extra arguments go to each `deformservo run`.
set -uo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build >/dev/null
cmake --build build -j "$(nproc)" --target deformservo >/dev/null || exit 1
status=0
for f in config/*.yaml; do
  build/bin/deformservo run "$f" --quiet "$@"
  rc=$?
  echo "$(basename "$f" .yaml): exit status $rc"
  [[ $rc -eq 0 ]] || status=1
done
/usr/bin/python3 - <<'PY'
import glob, json
for p in sorted(glob.glob("results/**/summary.json", recursive=True)):
    s = json.load(open(p))
    f = lambda v, fmt="%.4g": "-" if v is None else fmt % v
    print(f"{p[8:-13]:40s} {s['controller']:11s} {s['estimator']:11s} "
          f"converged={str(s['converged']):5s} settle={f(s['settle_time_s'], '%.2f'):>6s} s "
          f"|dy0|={s['initial_error_norm']:.4g} flow_rms={f(s['flow_rms'])} "
          f"roughness={f(s['flow_roughness'])} J_err={f(s['jacobian_rel_error'])}")
PY
exit $status
