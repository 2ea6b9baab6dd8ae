#!/usr/bin/env python3
"""Experiment files run by the four processes over LCM udpm on loopback, against the embedded
runner (`deformservo run` without --multiprocess, i.e. runSingle) on the same file.

  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT same-trajectory FILE [KEY=VALUE...]
      deformservo-launch --experiment FILE in lockstep: per tick x, v and dy as in runSingle's
      run.lcmlog (to 1e-9), and exactly one tick more (runSingle's final measurement)
  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT end-to-end FILE [KEY=VALUE...]
      deformservo run FILE --multiprocess: summary.json and trace.csv, the trace as runSingle's;
      with the oracle and the video on, jacobian_rel_error as runSingle's (to 1e-9, relative)
      and a video.avi of as many frames as runSingle's
  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT comparison FILE [KEY=VALUE...]
      deformservo run FILE --multiprocess on a comparison: every member on the processes, one
      after the other, summary.md and summary.csv, each member's summary as the embedded run's

  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT concurrent FILE [KEY=VALUE...]
      two deformservo run FILE --multiprocess at once, without --lcm-url: a URL each, and
      both traces as runSingle's

Exit status 77 (ctest: skipped) when this machine has no multicast route.
"""

import csv
import json
import math
import os
import subprocess
import sys
import tempfile

import lcm
import deformservo as ds

# The same arithmetic in the same order gives the same bits; this leaves room for reordering.
TOLERANCE = 1e-9
QUICK = ["outputs.plots=false", "outputs.video=false", "outputs.oracle_period=0"]
# end-to-end: the outputs that need the plant (the oracle) and the markers (the video).
WITH_PLANT_OUTPUTS = ["outputs.video=true", "outputs.oracle_period=0.1"]

# The failure, URL and multicast-route conventions of the process tests beside this file.
from multiprocess_test import fail, lcm_or_skip, url  # noqa: E402


def sets(overrides):
    return [a for kv in overrides for a in ("--set", kv)]


def per_tick(path):
    """tick -> (x, v, dy) from the first ROBOT_STATE, COMMAND and DEFORMATION of each tick."""
    decoders = {"ROBOT_STATE": ds.robot_state_t, "COMMAND": ds.command_t,
                "DEFORMATION": ds.deformation_t}
    seen = {ch: {} for ch in decoders}
    for ev in lcm.EventLog(path, "r"):
        t = decoders.get(ev.channel)
        if t is not None:
            m = t.decode(ev.data)
            seen[ev.channel].setdefault(m.tick, m)
    ticks = sorted(seen["ROBOT_STATE"])
    if not ticks or ticks != list(range(len(ticks))):
        fail(f"{path}: ROBOT_STATE ticks are not 0, 1, 2, ...")
    out = {}
    for t in ticks:
        if t not in seen["COMMAND"] or t not in seen["DEFORMATION"]:
            fail(f"{path}: tick {t} has no COMMAND or DEFORMATION")
        out[t] = (list(seen["ROBOT_STATE"][t].x), list(seen["COMMAND"][t].v),
                  list(seen["DEFORMATION"][t].dy))
    return out


def run_embedded(bin_dir, config, overrides, out):
    r = subprocess.run([f"{bin_dir}/deformservo", "run", config, *sets(overrides), "--out", out,
                        "--quiet"], timeout=600)
    if r.returncode not in (0, 1):  # 1: the run did not converge, which a short run may not
        fail(f"embedded run exited with {r.returncode}")
    return r.returncode


def max_diff(a, b):
    return max((abs(p - q) for p, q in zip(a, b)), default=0.0)


def same_trajectory(bin_dir, config, port, overrides):
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        emb = os.path.join(d, "embedded")
        rc = run_embedded(bin_dir, config, overrides, emb)
        mp = os.path.join(d, "processes.lcmlog")
        r = subprocess.run([f"{bin_dir}/deformservo-launch", "--mode", "lockstep", "--lcm-url",
                            url(port), "--sim-log", mp, "--experiment", config,
                            *sets(overrides)], timeout=600)
        # The launcher's verdict is the embedded run's: 0 converged (or feed-forward), 3 not.
        if r.returncode != (0 if rc == 0 else 3):
            fail(f"launcher exited with {r.returncode}, the embedded run with {rc}")
        a, b = per_tick(os.path.join(emb, "run.lcmlog")), per_tick(mp)
        # runSingle senses once more after its last command and logs nothing there; the
        # processes answer that tick too (and the sim stops without applying it).
        if len(b) != len(a) + 1:
            fail(f"runSingle logged {len(a)} ticks, the processes {len(b)} (expected one more)")
        worst = [0.0, 0.0, 0.0]
        for t in a:
            for i in range(3):
                worst[i] = max(worst[i], max_diff(a[t][i], b[t][i]))
        print(f"{len(a)} ticks: max |dx| {worst[0]:.3g} m, |dv| {worst[1]:.3g} m/s, "
              f"|ddy| {worst[2]:.3g}")
        if max(worst) > TOLERANCE:
            fail(f"the processes' trajectory differs from runSingle's by {max(worst):.3g}")
        print("same trajectory as runSingle")


def concurrent(bin_dir, config, port, overrides):
    """Two `deformservo run --multiprocess` at once without --lcm-url: each takes a URL of its
    own, and both runs end as the embedded run does, trace for trace."""
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        emb = os.path.join(d, "embedded")
        rc = run_embedded(bin_dir, config, overrides, emb)
        outs = [os.path.join(d, f"run{i}") for i in range(2)]
        runs = [subprocess.Popen([f"{bin_dir}/deformservo", "run", config, *sets(overrides),
                                  "--multiprocess", "--out", o, "--quiet"],
                                 stderr=subprocess.PIPE, text=True) for o in outs]
        errs = [r.communicate(timeout=600)[1] for r in runs]
        urls = set()
        for r, err in zip(runs, errs):
            if r.returncode != rc:
                fail(f"a concurrent run exited with {r.returncode}, embedded {rc}: {err}")
            for line in err.splitlines():
                if "deformservo-launch: started" in line:
                    urls.add(line.rsplit(" on ", 1)[-1])
        if len(urls) != 2:
            fail(f"the two runs did not each take a URL of their own: {urls}")
        want = read_trace(os.path.join(emb, "trace.csv"))
        for o in outs:
            got = read_trace(os.path.join(o, "trace.csv"))
            if len(got) != len(want):
                fail(f"{o}: {len(got)} trace rows, the embedded run {len(want)}")
            for a, b in zip(want, got):
                for key in ("x_0", "x_1", "x_2", "v_0", "v_1", "v_2"):
                    if abs(float(a[key]) - float(b[key])) > TOLERANCE:
                        fail(f"{o}: {key} differs from the embedded run at t = {a['t']}")
        print(f"two concurrent runs on {sorted(urls)}: both as the embedded run "
              f"({len(want)} rows)")


def read_trace(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def avi_frames(path):
    """dwTotalFrames of an AVI file's main header (avih)."""
    with open(path, "rb") as f:
        data = f.read(65536)
    i = data.find(b"avih")
    if i < 0:
        fail(f"{path}: no AVI main header")
    return int.from_bytes(data[i + 8 + 16:i + 8 + 20], "little")


def end_to_end(bin_dir, config, port, overrides):
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        emb, mp = os.path.join(d, "embedded"), os.path.join(d, "multiprocess")
        rc = run_embedded(bin_dir, config, overrides, emb)
        r = subprocess.run([f"{bin_dir}/deformservo", "run", config, *sets(overrides),
                            "--multiprocess", "--lcm-url", url(port), "--out", mp],
                           timeout=600, capture_output=True, text=True)
        print(r.stdout, r.stderr)
        if r.returncode != rc:  # 0 converged, 1 not: as the embedded run
            fail(f"deformservo run --multiprocess exited with {r.returncode}, embedded {rc}")
        for f in ["summary.json", "trace.csv", "run.lcmlog", "video.avi"]:
            if not os.path.isfile(os.path.join(mp, f)):
                fail(f"no {f} in {mp}")
        with open(os.path.join(mp, "summary.json")) as f:
            s = json.load(f)
        with open(os.path.join(emb, "summary.json")) as f:
            e = json.load(f)
        for key in ["converged", "ticks", "init_ticks", "saturated_ticks", "rank_deficient_ticks"]:
            if s[key] != e[key]:
                fail(f"summary.json {key}: multiprocess {s[key]}, embedded {e[key]}")
        if not math.isclose(s["final_error_norm"], e["final_error_norm"], abs_tol=TOLERANCE):
            fail(f"final_error_norm {s['final_error_norm']} vs {e['final_error_norm']}")
        jm, je = s["jacobian_rel_error"], e["jacobian_rel_error"]
        if s["controller"] == "adaptive":  # its J is no estimate of the deformation Jacobian
            if jm is not None or je is not None:
                fail(f"jacobian_rel_error of an adaptive run: multiprocess {jm}, embedded {je}")
        elif jm is None or je is None:
            fail(f"jacobian_rel_error: multiprocess {jm}, embedded {je} (expected numbers)")
        elif not math.isclose(jm, je, rel_tol=TOLERANCE, abs_tol=TOLERANCE):
            fail(f"jacobian_rel_error: multiprocess {jm!r}, embedded {je!r}")
        fm, fe = (avi_frames(os.path.join(x, "video.avi")) for x in (mp, emb))
        if fm != fe or fm < 2:
            fail(f"video.avi: multiprocess {fm} frames, embedded {fe}")
        if "no video" in r.stdout + r.stderr or "no jacobian_rel_error" in r.stdout + r.stderr:
            fail("the run still notes a missing output")
        # Progress while the processes run, not only at the start and the end.
        if not any(" servo  |dy| = " in line or " init   |dy| = " in line
                   for line in r.stderr.splitlines()[1:-1]):
            fail("no progress line while the processes ran")
        tm, te = read_trace(os.path.join(mp, "trace.csv")), read_trace(os.path.join(emb,
                                                                                     "trace.csv"))
        if len(tm) != s["ticks"] + s["init_ticks"] or len(tm) != len(te):
            fail(f"trace.csv has {len(tm)} rows, the embedded one {len(te)}, summary "
                 f"{s['ticks']} + {s['init_ticks']} ticks")
        phases = [row["phase"] for row in tm]
        if phases != [row["phase"] for row in te] or phases[0] != "init":
            fail("trace.csv phases differ from the embedded run's")
        worst = max(abs(float(rm[c]) - float(re[c])) for rm, re in zip(tm, te)
                    for c in rm if c not in ("phase",) and c.startswith(("x_", "v_", "dy_")))
        if worst > TOLERANCE:
            fail(f"trace.csv differs from the embedded one by {worst:.3g}")
        print(f"end to end: {len(tm)} trace rows as the embedded run's, converged {s['converged']}, "
              f"jacobian_rel_error {jm}, {fm} video frames")


def comparison(bin_dir, config, port, overrides):
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        emb, mp = os.path.join(d, "embedded"), os.path.join(d, "multiprocess")
        rc = run_embedded(bin_dir, config, overrides, emb)
        r = subprocess.run([f"{bin_dir}/deformservo", "run", config, *sets(overrides),
                            "--multiprocess", "--lcm-url", url(port), "--out", mp],
                           timeout=900, capture_output=True, text=True)
        print(r.stdout, r.stderr)
        if r.returncode != rc:
            fail(f"deformservo run --multiprocess exited with {r.returncode}, embedded {rc}")
        for f in ["summary.md", "summary.csv"]:
            if not os.path.isfile(os.path.join(mp, f)):
                fail(f"no {f} in {mp}")
        members = sorted(n for n in os.listdir(emb) if os.path.isdir(os.path.join(emb, n)))
        if len(members) < 2:
            fail(f"the embedded comparison has members {members}")
        for m in members:
            with open(os.path.join(mp, m, "summary.json")) as f:
                s = json.load(f)
            with open(os.path.join(emb, m, "summary.json")) as f:
                e = json.load(f)
            for key in ["experiment", "controller", "estimator", "converged", "ticks",
                        "init_ticks"]:
                if s[key] != e[key]:
                    fail(f"{m}: summary.json {key}: multiprocess {s[key]}, embedded {e[key]}")
            if not math.isclose(s["final_error_norm"], e["final_error_norm"], abs_tol=TOLERANCE):
                fail(f"{m}: final_error_norm {s['final_error_norm']} vs {e['final_error_norm']}")
        print(f"comparison: members {members} as the embedded run's")


def without_compare(config, d):
    """A copy of a comparison file without its compare section (the base run), in d; the
    scene's path made absolute."""
    lines = []
    with open(config) as f:
        for line in f:
            if line.startswith("compare:"):
                break
            if line.startswith("scene:"):
                scene = line.split(":", 1)[1].split("#")[0].strip()
                line = f"scene: {os.path.join(os.path.dirname(config), scene)}\n"
            lines.append(line)
    path = os.path.join(d, os.path.basename(config))
    with open(path, "w") as f:
        f.writelines(lines)
    return path


def main():
    bin_dir, config_dir, port, what = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    config = os.path.join(config_dir, sys.argv[5])
    overrides = QUICK + (WITH_PLANT_OUTPUTS if what == "end-to-end" else []) + sys.argv[6:]
    if "no-compare" in overrides:  # one member of a comparison: its overrides on the base
        overrides.remove("no-compare")
        tmp = tempfile.TemporaryDirectory()
        config = without_compare(config, tmp.name)
    if what == "same-trajectory":
        same_trajectory(bin_dir, config, port, overrides)
    elif what == "end-to-end":
        end_to_end(bin_dir, config, port, overrides)
    elif what == "comparison":
        comparison(bin_dir, config, port, overrides)
    elif what == "concurrent":
        concurrent(bin_dir, config, port, overrides)
    else:
        fail(f"unknown test {what}")


if __name__ == "__main__":
    main()
