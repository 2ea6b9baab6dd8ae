#!/usr/bin/env python3
"""Runs `deformservo` and checks its exit status, its output and the files of the run.

usage: check_cli.py DEFORMSERVO EXIT_CODE [--stderr TEXT]... [--stdout TEXT]...
                    [--files DIR NAME...] [--converged DIR] [--summary-is-trace DIR]
                    -- ARGS...

--summary-is-trace DIR recomputes DIR/summary.json from DIR/trace.csv by the definitions of
docs/outputs.md (an independent implementation of the summary's arithmetic).
"""
import csv
import json
import math
import os
import subprocess
import sys


def summary_from_trace(d):
    """The trace-derived fields of summary.json, recomputed; returns a list of failures."""
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    with open(os.path.join(d, "trace.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    servo = [r for r in rows if r["phase"] == "servo"]
    h = sum(1 for c in rows[0] if c.startswith("dy_"))
    vec = lambda r, p, n: [float(r[f"{p}_{j}"]) for j in range(n)]  # noqa: E731
    norm = lambda v: math.sqrt(sum(a * a for a in v))  # noqa: E731
    dt = s["dt"]
    bad = []

    def near(name, got, want, tol=1e-9):
        if want is None or got is None:
            if want is not got:
                bad.append(f"{name}: summary {got}, trace gives {want}")
        elif not math.isclose(got, want, rel_tol=tol, abs_tol=tol):
            bad.append(f"{name}: summary {got}, trace gives {want}")

    near("init_ticks", s["init_ticks"], len(rows) - len(servo), 0)
    near("ticks", s["ticks"], len(servo), 0)
    near("sim_time_s", s["sim_time_s"], len(rows) * dt)
    for i, r in enumerate(servo[:50]):
        near(f"t of servo row {i}", float(r["t"]), i * dt, 1e-9)
    if servo:
        first = vec(servo[0], "dy", h)
        for j in range(h):
            near(f"initial_error[{j}]", s["initial_error"][j], first[j], 1e-12)
        near("initial_error_norm", s["initial_error_norm"], norm(first), 1e-12)
    near("max_ee_speed", s["max_ee_speed"], max((norm(vec(r, "v", 3)) for r in servo),
                                                default=0.0), 1e-12)
    near("saturated_ticks", s["saturated_ticks"], sum(int(r["saturated"]) for r in servo), 0)
    near("rank_deficient_ticks", s["rank_deficient_ticks"],
         sum(int(r["rank_deficient"]) for r in servo), 0)
    sq = [sum((a - b) ** 2 for a, b in zip(vec(r, "m", h), vec(r, "ydot", h))) for r in servo]
    sq = [q for q in sq if math.isfinite(q)]
    near("flow_rms", s["flow_rms"], math.sqrt(sum(sq) / len(sq)) if sq else None, 1e-9)
    ms = [vec(r, "m", h) for r in servo]
    dm = [sum(((a - b) / dt) ** 2 for a, b in zip(m1, m0)) for m0, m1 in zip(ms, ms[1:])]
    dm = [q for q in dm if math.isfinite(q)]
    near("flow_roughness", s["flow_roughness"], math.sqrt(sum(dm) / len(dm)) if dm else None,
         1e-9)
    near("final_error_norm", s["final_error_norm"], norm(s["final_error"]), 1e-12)
    if s["converged"]:
        # The loops stop at the first measurement below the threshold, which has no row: every
        # servo row is above it, and the run settled when the last row was commanded.
        above = [i for i, r in enumerate(servo) if norm(vec(r, "dy", h)) < s["threshold"]]
        if above:
            bad.append(f"converged, but servo rows {above[:5]} are already below the threshold")
        if not s["final_error_norm"] < s["threshold"]:
            bad.append("converged with final_error_norm >= threshold")
        near("settle_time_s", s["settle_time_s"], len(servo) * dt)
    elif s["settle_time_s"] is not None:
        bad.append(f"not converged but settle_time_s = {s['settle_time_s']}")
    return bad


def main(argv):
    exe, want = argv[0], int(argv[1])
    rest = argv[2:]
    sep = rest.index("--")
    checks, args = rest[:sep], rest[sep + 1:]
    proc = subprocess.run([exe] + args, capture_output=True, text=True, timeout=1800)
    print(proc.stdout)
    print(proc.stderr, file=sys.stderr)
    ok = True
    if proc.returncode != want:
        print(f"FAIL: exit status {proc.returncode}, expected {want}")
        ok = False
    i = 0
    while i < len(checks):
        what = checks[i]
        if what in ("--stderr", "--stdout"):
            text = checks[i + 1]
            stream = proc.stderr if what == "--stderr" else proc.stdout
            if text not in stream:
                print(f"FAIL: {what[2:]} does not contain {text!r}")
                ok = False
            i += 2
        elif what == "--files":
            d = checks[i + 1]
            j = i + 2
            while j < len(checks) and not checks[j].startswith("--"):
                p = os.path.join(d, checks[j])
                if not os.path.isfile(p) or os.path.getsize(p) == 0:
                    print(f"FAIL: {p} is missing or empty")
                    ok = False
                j += 1
            i = j
        elif what == "--converged":
            with open(os.path.join(checks[i + 1], "summary.json")) as f:
                s = json.load(f)
            if s["converged"] is not True or s["final_error_norm"] >= s["threshold"]:
                print(f"FAIL: {checks[i + 1]} did not converge: {s['final_error_norm']}")
                ok = False
            i += 2
        elif what == "--summary-is-trace":
            for failure in summary_from_trace(checks[i + 1]):
                print(f"FAIL: {checks[i + 1]}: {failure}")
                ok = False
            i += 2
        else:
            print(f"FAIL: unknown check {what}")
            return 2
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
