#!/usr/bin/env python3
"""Checks summary.json and the combined tables written by write_sample_runs: valid JSON,
every field of the hand-made run (tests/experiment/synthetic_run.hpp), and the closed-loop
summaries of the point task.

usage: check_summary.py OUTDIR
"""

import csv
import json
import math
import sys
from pathlib import Path

REQUIRED = ["experiment", "controller", "estimator", "converged", "settle_time_s",
            "initial_error", "final_error", "final_error_norm", "sim_time_s", "wall_time_s",
            "ticks", "max_ee_speed", "flow_rms", "jacobian_rel_error", "deadline_misses"]


def close(a, b):
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)


def check(cond, what):
    if not cond:
        raise SystemExit(f"check_summary: {what}")


def main(out):
    out = Path(out)
    s = json.loads((out / "synthetic" / "summary.json").read_text())
    for key in REQUIRED:
        check(key in s, f"missing {key}")
    check(s["experiment"] == 'synthetic "point"\\1', f"experiment {s['experiment']!r}")
    check(s["controller"] == "dynamic" and s["estimator"] == "perspective", "names")
    check(s["converged"] is True, "converged")
    check(close(s["settle_time_s"], 0.3), f"settle_time_s {s['settle_time_s']}")
    check(s["initial_error"] == [3, 4], f"initial_error {s['initial_error']}")
    check(s["final_error"] == [0, 0.5], f"final_error {s['final_error']}")
    check(close(s["final_error_norm"], 0.5), "final_error_norm")
    check(close(s["sim_time_s"], 0.7), f"sim_time_s {s['sim_time_s']}")
    check(close(s["wall_time_s"], 1.25), "wall_time_s")
    check(s["ticks"] == 5 and s["init_ticks"] == 2, "ticks")
    check(close(s["max_ee_speed"], 4), "max_ee_speed")
    check(close(s["flow_rms"], math.sqrt(3.5)), f"flow_rms {s['flow_rms']}")
    check(close(s["flow_roughness"], 25.0), f"flow_roughness {s['flow_roughness']}")
    check(close(s["flow_rms_per_feature"][0], math.sqrt(2.5)), "flow_rms_per_feature")
    check(close(s["jacobian_rel_error"], math.sqrt(2) / 4), "jacobian_rel_error")
    check(s["deadline_misses"] == 2, "deadline_misses")

    rows = list(csv.DictReader((out / "synthetic" / "table.csv").open(newline="")))
    check(len(rows) == 2, f"{len(rows)} table rows")
    check(rows[0]["experiment"] == 'synthetic "point"\\1', "CSV quoting")
    check(close(float(rows[0]["flow_rms"]), math.sqrt(3.5)), "CSV full precision")
    md = (out / "synthetic" / "table.md").read_text().splitlines()
    check(len(md) == 4 and all(line.startswith("|") for line in md), "Markdown table")

    table = list(csv.DictReader((out / "compare" / "summary.csv").open(newline="")))
    check([r["controller"] for r in table] == ["adaptive", "dynamic", "static"], "members")
    for name in ("adaptive", "dynamic", "static"):
        m = json.loads((out / "compare" / name / "summary.json").read_text())
        check(m["converged"] is True, f"{name} did not converge")
        check(0 < m["settle_time_s"] < 60, f"{name} settle_time_s {m['settle_time_s']}")
        check(m["final_error_norm"] < m["threshold"], f"{name} final error")
        check(m["jacobian_rel_error"] is None, f"{name}: no oracle, so null")
    print("check_summary: ok")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    main(sys.argv[1])
