#!/usr/bin/env python3
"""Tests of `deformservo sweep` on short analytic runs.

  check_sweep.py DEFORMSERVO CONFIG_DIR WORK_DIR CASE

CASE: determinism (two sweeps, the same rows; a run's experiment.yaml reproduces it alone),
resume (an interrupted sweep continues without redoing finished runs), errors (strict sweep
files: file:line: key, exit 2), dask (the same sweep on a local Dask cluster gives the local
backend's rows), stats (the tables against the rows, computed here by hand).
"""

import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

VOLATILE = {"process_s", "wall_time_s", "wall_median_s"}


def fail(what):
    print("FAIL:", what)
    sys.exit(1)


def sweep_file(work, config, name, samples=3, extra=""):
    p = Path(work) / f"{name}.yaml"
    p.write_text(f"""name: {name}
description: short analytic runs of the foam task
base: {config}/foam_three_angles_analytic.yaml
seed: 11
samples: {samples}
set:
  duration: 12
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  target: {{ramp: 1, settle: 1}}
grid:
  controller.law: [dynamic, static]
random:
  target.displacement: {{sphere: [0.005, 0.03]}}
  controller.Ky: {{uniform: [2, 4]}}
{extra}""")
    return p


def run(exe, args, **kw):
    return subprocess.run([exe, "sweep", *args], capture_output=True, text=True, timeout=900,
                          **kw)


def rows(out):
    with open(Path(out) / "runs.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in VOLATILE} for r in csv.DictReader(f)]


def determinism(exe, config, work):
    # The scene's modulus is written 5.0e4 (a number to yaml-cpp, a string to YAML 1.1).
    f = sweep_file(work, config, "det", extra="  scene_set.material.young_modulus: "
                   "{log_uniform: [0.5, 2.0e0], relative: scale}\n")
    a, b = Path(work) / "a", Path(work) / "b"
    for out in (a, b):
        shutil.rmtree(out, ignore_errors=True)
        r = run(exe, [str(f), "--out", str(out), "-j", "2"])
        if r.returncode != 0:
            fail(f"sweep exit {r.returncode}: {r.stderr}")
    ra, rb = rows(a), rows(b)
    if len(ra) != 6:
        fail(f"expected 2 groups x 3 samples = 6 rows, got {len(ra)}")
    if ra != rb:
        fail("two sweeps of one file gave different rows")
    # The samples are the same in both groups, and differ between samples.
    by = {}
    for r in ra:
        by.setdefault(r["sample"], set()).add(r["target.displacement"])
    if any(len(v) != 1 for v in by.values()) or len({next(iter(v)) for v in by.values()}) != 3:
        fail(f"samples not shared across the grid or not distinct: {by}")
    for r in ra:
        d = json.loads(r["target.displacement"])
        n = math.sqrt(sum(x * x for x in d))
        if not 0.005 <= n <= 0.03 or not 2 <= float(r["controller.Ky"]) <= 4:
            fail(f"a sample outside its distribution: {r}")
    # One run alone from its experiment.yaml: the same trace.
    run_dir = a / "runs" / "r00004"
    alone = Path(work) / "alone"
    p = subprocess.run([exe, "run", str(run_dir / "experiment.yaml"), "--out", str(alone),
                        "--quiet", "--force"], capture_output=True, text=True, timeout=300)
    if p.returncode not in (0, 1) or \
            (alone / "trace.csv").read_bytes() != (run_dir / "trace.csv").read_bytes():
        fail(f"the run's experiment.yaml does not reproduce it (exit {p.returncode}): {p.stderr}")
    for r in ra:
        if not 0.5 * 5e4 <= float(r["scene_set.material.young_modulus"]) <= 2 * 5e4:
            fail(f"a relative draw off its base value: {r['scene_set.material.young_modulus']}")
    written = (run_dir / "experiment.yaml").read_text()
    if "material.young_modulus=" not in written:
        fail("the run's experiment.yaml lacks its scene_set")
    print(f"determinism: {len(ra)} identical rows; r00004 reproduced from its experiment.yaml")


def multiprocess(exe, config, work):
    """-j 2 on the processes: the runs at once do not hear each other, and give the rows of the
    embedded sweep (lockstep with the ideal arm is the embedded run, bit for bit)."""
    f = sweep_file(work, config, "mp", samples=2)
    emb, mp = Path(work) / "embedded", Path(work) / "multiprocess"
    for out, extra in ((emb, []), (mp, ["--multiprocess"])):
        shutil.rmtree(out, ignore_errors=True)
        r = run(exe, [str(f), "--out", str(out), "-j", "2", *extra])
        if r.returncode != 0:
            fail(f"sweep {extra} exit {r.returncode}: {r.stderr}")
    re_, rm = rows(emb), rows(mp)
    if len(re_) != 4 or re_ != rm:
        diff = [(a, b) for a, b in zip(re_, rm) if a != b][:1]
        fail(f"the sweep on the processes differs from the embedded one: {diff}")
    print(f"multiprocess: {len(rm)} rows of a -j 2 sweep on the processes as the embedded ones")


def resume(exe, config, work):
    f = sweep_file(work, config, "res", samples=4)
    out = Path(work) / "res"
    shutil.rmtree(out, ignore_errors=True)
    proc = subprocess.Popen([exe, "sweep", str(f), "--out", str(out), "-j", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if len(list(out.glob("runs/*/sweep_run.json"))) >= 2:
            break
        if proc.poll() is not None:
            fail(f"the sweep ended before it could be interrupted: {proc.communicate()}")
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    done = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("runs/*/sweep_run.json")}
    if proc.returncode != 130 or not 2 <= len(done) < 8:
        fail(f"interrupted sweep: exit {proc.returncode}, {len(done)} runs done: {err}")
    r = run(exe, [str(f), "--out", str(out), "-j", "2"])
    if r.returncode != 0 or f"{len(done)} already done, {8 - len(done)} to run" not in r.stderr:
        fail(f"resumed sweep: exit {r.returncode}: {r.stderr}")
    for name, mtime in done.items():
        if (out / "runs" / name / "sweep_run.json").stat().st_mtime_ns != mtime:
            fail(f"{name} was run again")
    fresh = Path(work) / "res_fresh"
    shutil.rmtree(fresh, ignore_errors=True)
    if run(exe, [str(f), "--out", str(fresh), "-j", "2"]).returncode != 0 or \
            rows(out) != rows(fresh):
        fail("the resumed sweep's rows differ from an uninterrupted one's")
    # Another sweep into the same directory is refused, not mixed in.
    g = sweep_file(work, config, "res", samples=4, extra="  seed: {integer: [1, 9]}\n")
    r = run(exe, [str(g), "--out", str(out)])
    if r.returncode != 2 or "another sweep" not in r.stderr:
        fail(f"a different sweep into the same --out: exit {r.returncode}: {r.stderr}")
    print(f"resume: interrupted after {len(done)} runs, continued with {8 - len(done)}; "
          "rows equal an uninterrupted sweep's")


def errors(exe, config, work):
    cases = [  # the extra line is line 17 of sweep_file's text
        ("colour: red\n", "bad1.yaml:17: colour: unknown key"),
        ("  tracker.noise: {gaussian: [0, 1]}\n",
         "bad2.yaml:17: random.tracker.noise: expected exactly one of"),
        ("  tracker.noise: {uniform: [2, 1]}\n",
         "bad3.yaml:17: random.tracker.noise.uniform: lo must not exceed hi"),
        ("  controller.Ky: {uniform: [1, 2]}\n",
         "bad4.yaml:17: random.controller.Ky: duplicate key (first on line 16)"),
        ("  controller.lambda: {uniform: [0.9, 1.1], relative: scale}\n",
         "bad5.yaml:17: controller.lambda: relative needs a base value"),
    ]
    for i, (extra, want) in enumerate(cases, 1):
        name = f"bad{i}"
        p = sweep_file(work, config, name, extra=extra)
        r = run(exe, [str(p), "--out", str(Path(work) / name)])
        if r.returncode != 2 or want not in r.stderr:
            fail(f"{name}: exit {r.returncode}, expected 2 and {want!r} in: {r.stderr}")
    # A key the experiment does not know is refused before any run, by deformservo's own check.
    p = sweep_file(work, config, "badkey", extra="  controller.colour: {uniform: [1, 2]}\n")
    r = run(exe, [str(p), "--out", str(Path(work) / "badkey")])
    if r.returncode != 2 or "controller.colour" not in r.stderr or \
            (Path(work) / "badkey" / "runs").exists():
        fail(f"unknown experiment key: exit {r.returncode}: {r.stderr}")
    print(f"errors: {len(cases) + 1} bad sweep files refused with file:line: key")


def dask(exe, config, work):
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("SKIPPED: no dask.distributed (tools/install-deps.sh installs it)")
        sys.exit(77)
    f = sweep_file(work, config, "dk")
    local, remote = Path(work) / "dk_local", Path(work) / "dk_dask"
    for out, backend in ((local, "local"), (remote, "dask")):
        shutil.rmtree(out, ignore_errors=True)
        r = run(exe, [str(f), "--out", str(out), "-j", "2", "--backend", backend])
        if r.returncode != 0:
            fail(f"{backend}: exit {r.returncode}: {r.stderr[-2000:]}")
    if rows(local) != rows(remote):
        fail("the Dask cluster's rows differ from the local backend's")
    print(f"dask: a local cluster of 2 workers gave the local backend's {len(rows(local))} rows")


def stats(exe, config, work):
    f = sweep_file(work, config, "st", samples=4,
                   extra="  controller.D: {choice: [0.5, 10]}\n")
    out = Path(work) / "st"
    shutil.rmtree(out, ignore_errors=True)
    r = run(exe, [str(f), "--out", str(out), "-j", "2", "--set", "duration=11"])
    if r.returncode != 0:
        fail(f"sweep exit {r.returncode}: {r.stderr}")
    data = json.loads((out / "runs.json").read_text())
    with open(out / "groups.csv", newline="") as fh:
        groups = list(csv.DictReader(fh))
    for g in groups:
        mine = [d for d in data if d["group"] == g["group"]]
        ok = [d for d in mine if d["status"] == "converged"]
        if int(g["runs"]) != len(mine) or int(g["converged"]) != len(ok):
            fail(f"group {g['group']}: counts {g['runs']}/{g['converged']} vs the rows")
        for d in mine:
            s = json.loads((out / "runs" / d["run"] / "summary.json").read_text())
            if (d["status"] == "converged") != (s["converged"] is True):
                fail(f"{d['run']}: status {d['status']} but summary converged={s['converged']}")
        # Wilson's interval by hand: n = 4, k converged.
        n, k = len(mine), len(ok)
        z = 1.959963984540054
        p = k / n
        c = (p + z * z / (2 * n)) / (1 + z * z / n)
        h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        if abs(float(g["ci95_low"]) - max(0, c - h)) > 1e-12 or \
                abs(float(g["ci95_high"]) - min(1, c + h)) > 1e-12:
            fail(f"group {g['group']}: Wilson interval {g['ci95_low']}-{g['ci95_high']}")
        settle = sorted(d["settle_time_s"] for d in ok)
        if settle and abs(float(g["settle_median_s"]) - (settle[(len(settle) - 1) // 2] +
                                                         settle[len(settle) // 2]) / 2) > 1e-12:
            fail(f"group {g['group']}: settle median {g['settle_median_s']} vs {settle}")
    failed = [d for d in data if d["status"] == "failed"]
    if not failed or not [d for d in data if d["status"] == "converged"]:
        fail("the stats case needs both converged and failed runs (11 s, D 0.5 or 10): "
             f"{[d['status'] for d in data]}")
    report = (out / "report.md").read_text()
    for want in ["| group |", "settle_cdf.png", "success_vs_initial_error.png", failed[0]["run"]]:
        if want not in report:
            fail(f"report.md does not mention {want}")
    for png in ["settle_cdf.png", "success_vs_initial_error.png", "jacobian_error.png",
                "success_vs_target_displacement.png", "success_vs_controller_Ky.png"]:
        if not (out / png).is_file() or (out / png).stat().st_size < 5000:
            fail(f"missing plot {png}")
    print(f"stats: {len(groups)} groups match their {len(data)} rows ({len(failed)} failed)")


def main(argv):
    exe, config, work, case = argv
    Path(work).mkdir(parents=True, exist_ok=True)
    {"determinism": determinism, "resume": resume, "errors": errors, "dask": dask,
     "stats": stats, "multiprocess": multiprocess}[case](exe, config, work)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
