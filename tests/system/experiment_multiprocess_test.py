#!/usr/bin/env python3
"""Experiment files run by the four processes over LCM udpm on loopback, against the embedded
runner (`deformservo run` without --multiprocess: the same components in one process) on the
same file.

  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT same-trajectory FILE [KEY=VALUE...]
      deformservo-launch --experiment FILE in lockstep: per tick x, v and dy as in the embedded
      run.lcmlog (to 1e-9), and as many ticks
  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT end-to-end FILE [KEY=VALUE...]
      deformservo run FILE --multiprocess: summary.json and trace.csv, the trace as the embedded
      run's; with the oracle and the video on, jacobian_rel_error as the embedded run's (to
      1e-9, relative) and a video.avi of as many frames
  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT comparison FILE [KEY=VALUE...]
      deformservo run FILE --multiprocess on a comparison: every member on the processes, one
      after the other, summary.md and summary.csv, each member's summary as the embedded run's

  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT concurrent FILE [KEY=VALUE...]
      two deformservo run FILE --multiprocess at once, without --lcm-url: a URL each, and
      both traces as the embedded run's

  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT report FILE [KEY=VALUE...]
      deformservo report on the logs of an embedded and of a multi-process run: each run's
      summary.json (but the wall time) and trace.csv byte for byte, and its video frames; exit 2 for outputs in the way, no experiment or a comparison; and
      deformservo-replay --experiment over the log, the run's estimator and broyden side by side
  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT realtime FILE [KEY=VALUE...]
      deformservo run FILE --mode realtime: the outputs of a run and the embedded run's verdict;
      deformservo report on its log gives its summary
  experiment_multiprocess_test.py BIN_DIR CONFIG_DIR PORT log-size FILE [KEY=VALUE...]
      deformservo run FILE --multiprocess with outputs.log_images jpeg, png, none and jpeg with
      log_image_every 3: every frame at the camera's rate, encoded as said, and the log well
      under 5 MB per second of run (100 MB for 20 s)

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
        # The launcher's verdict is the embedded run's: 0 converged (or feed-forward), 1 not.
        if r.returncode != rc:
            fail(f"launcher exited with {r.returncode}, the embedded run with {rc}")
        a, b = per_tick(os.path.join(emb, "run.lcmlog")), per_tick(mp)
        # Both answer the last tick too (and neither applies its command).
        if len(b) != len(a):
            fail(f"the embedded run logged {len(a)} ticks, the processes {len(b)}")
        worst = [0.0, 0.0, 0.0]
        for t in a:
            for i in range(3):
                worst[i] = max(worst[i], max_diff(a[t][i], b[t][i]))
        print(f"{len(a)} ticks: max |dx| {worst[0]:.3g} m, |dv| {worst[1]:.3g} m/s, "
              f"|ddy| {worst[2]:.3g}")
        if max(worst) > TOLERANCE:
            fail(f"the processes' trajectory differs from the embedded run's by {max(worst):.3g}")
        print("same trajectory as the embedded run")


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
        # Every law's J-hat is compared with the oracle: for Algorithm 2, its model's.
        if jm is None or je is None:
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


def read_json(path):
    with open(path) as f:
        return json.load(f)


def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


def same_summary(a, b, what):
    """Every field of two summary.json but the wall time (a report does not know it)."""
    for key in a:
        if key != "wall_time_s" and a[key] != b.get(key):
            fail(f"{what}: summary.json {key}: {a[key]!r} against {b.get(key)!r}")


def run_report(bin_dir, args, want_rc, what):
    r = subprocess.run([f"{bin_dir}/deformservo", "report", *args], timeout=600,
                       capture_output=True, text=True)
    print(r.stdout, r.stderr)
    if r.returncode != want_rc:
        fail(f"{what}: deformservo report {' '.join(args)} exited with {r.returncode}, "
             f"expected {want_rc}")
    return r


def report(bin_dir, config, port, overrides):
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        emb, mp = os.path.join(d, "embedded"), os.path.join(d, "multiprocess")
        rc = run_embedded(bin_dir, config, overrides, emb)
        r = subprocess.run([f"{bin_dir}/deformservo", "run", config, *sets(overrides),
                            "--multiprocess", "--lcm-url", url(port), "--out", mp, "--quiet"],
                           timeout=600)
        if r.returncode != rc:
            fail(f"deformservo run --multiprocess exited with {r.returncode}, embedded {rc}")
        for run_dir in (emb, mp):
            out = run_dir + "-report"
            run_report(bin_dir, [os.path.join(run_dir, "run.lcmlog"), "--out", out,
                                      "--quiet"], rc, run_dir)
            rs = read_json(os.path.join(out, "summary.json"))
            same_summary(read_json(os.path.join(run_dir, "summary.json")), rs, out)
            if rs["wall_time_s"] is not None:
                fail(f"{out}: a report's wall time is {rs['wall_time_s']}, expected null")
            if read_bytes(os.path.join(out, "trace.csv")) != read_bytes(
                    os.path.join(run_dir, "trace.csv")):
                fail(f"{out}/trace.csv is not the run's")
            # Both logs carry MARKERS_TRUTH: the report's video is the run's.
            fm, fr = (avi_frames(os.path.join(x, "video.avi")) for x in (run_dir, out))
            if fm != fr or fm < 2:
                fail(f"{out}/video.avi: the run's {fm} frames, the report's {fr}")
            if not os.path.isfile(os.path.join(out, "experiment.yaml")):
                fail(f"{out}: no experiment.yaml")
        # Into the run's own directory: refused without --force, then the log is left intact.
        log = os.path.join(mp, "run.lcmlog")
        before = read_bytes(log)
        r = run_report(bin_dir, [log], 2, "outputs in the way")
        if "--force" not in r.stderr:
            fail("the refusal does not name --force")
        run_report(bin_dir, [log, "--force", "--quiet"], rc, "--force")
        if read_bytes(log) != before or not os.path.isfile(os.path.join(mp, "experiment.yaml")):
            fail("report --force in the run's directory changed its log or its experiment")
        # With --set, the experiment beside the outputs is rewritten with it (in place).
        exp = read_bytes(os.path.join(mp, "experiment.yaml"))
        run_report(bin_dir, [log, "--force", "--quiet", "--set", "outputs.video=false"], rc,
                   "--set")
        again = read_bytes(os.path.join(mp, "experiment.yaml"))
        if again == exp or b"video" not in again:
            fail("report --set left the experiment beside the outputs without the override")
        same_summary(read_json(os.path.join(emb, "summary.json")),
                     read_json(os.path.join(mp, "summary.json")), "the report in place")
        # No experiment beside the log, and a comparison: bad input.
        lone = os.path.join(d, "lone")
        os.makedirs(lone)
        with open(os.path.join(lone, "run.lcmlog"), "wb") as f:
            f.write(before)
        r = run_report(bin_dir, [os.path.join(lone, "run.lcmlog")], 2, "no experiment")
        if "--experiment" not in r.stderr:
            fail("the refusal does not name --experiment")
        comparison_file = os.path.join(os.path.dirname(config), "point_laws_comparison.yaml")
        r = run_report(bin_dir, [log, "--experiment", comparison_file, "--out",
                                 os.path.join(d, "c")], 2, "a comparison")
        print("report: the logs of an embedded and a multi-process run give their outputs")
        replay(bin_dir, config, overrides, mp, d)


def replay(bin_dir, config, overrides, run_dir, d):
    """deformservo-replay --experiment over a run's log: the run's estimator gives the run's
    flow RMS and Jacobian error, another estimator its own, side by side; a replay with
    other filters than the run's warns that it differs from the logged J-hat."""
    s = read_json(os.path.join(run_dir, "summary.json"))
    table = os.path.join(d, "replay.json")
    cmd = [f"{bin_dir}/deformservo-replay", "--in", os.path.join(run_dir, "run.lcmlog"),
           "--experiment", config, *sets(overrides)]
    r = subprocess.run([*cmd, "--estimators", f"{s['estimator']},broyden", "--json", table],
                       timeout=600, capture_output=True, text=True)
    print(r.stdout, r.stderr)
    if r.returncode != 0 or "warning" in r.stderr:
        fail(f"deformservo-replay exited with {r.returncode}: {r.stderr}")
    rows = read_json(table)
    if [row["estimator"] for row in rows] != [s["estimator"], "broyden"]:
        fail(f"replay rows {rows}")
    own, other = rows
    if own["online_max_difference"] is None or own["online_max_difference"] > 1e-9:
        fail(f"the run's estimator replayed differs from its J-hat by {own['online_max_difference']}")
    for key in ("flow_rms", "jacobian_rel_error"):
        if not math.isclose(own[key], s[key], rel_tol=1e-9):
            fail(f"replay {key} {own[key]!r}, the run's summary {s[key]!r}")
    if other["online_max_difference"] is not None or other["jacobian_rel_error"] is None:
        fail(f"broyden's row {other}")
    r = subprocess.run([*cmd, "--estimators", "broyden,affine", "--out",
                        os.path.join(d, "J.lcmlog")], timeout=600, capture_output=True, text=True)
    if r.returncode != 2 or "one estimator" not in r.stderr:
        fail(f"replay --out with two estimators: exit {r.returncode}, {r.stderr}")
    r = subprocess.run([*cmd, "--set", "controller.flow_gamma=5"], timeout=600,
                       capture_output=True, text=True)
    if r.returncode != 0 or "warning" not in r.stderr or "differs from the log's J-hat" not in \
            r.stderr:
        fail(f"a replay with another flow filter does not warn: {r.stderr}")
    print(f"replay: {own['estimator']} gives the run's flow RMS {own['flow_rms']:.4g} and J "
          f"error {own['jacobian_rel_error']:.4g}; broyden {other['flow_rms']:.4g}, "
          f"{other['jacobian_rel_error']:.4g}")


def realtime(bin_dir, config, port, overrides):
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        emb, rt = os.path.join(d, "embedded"), os.path.join(d, "realtime")
        rc = run_embedded(bin_dir, config, overrides, emb)
        r = subprocess.run([f"{bin_dir}/deformservo", "run", config, *sets(overrides),
                            "--mode", "realtime", "--lcm-url", url(port), "--out", rt],
                           timeout=600, capture_output=True, text=True)
        print(r.stdout, r.stderr)
        if r.returncode != rc:
            fail(f"deformservo run --mode realtime exited with {r.returncode}, embedded {rc}")
        if "real time" not in r.stdout:
            fail("the run does not say it runs in real time")
        for f in ["summary.json", "trace.csv", "run.lcmlog", "experiment.yaml"]:
            if not os.path.isfile(os.path.join(rt, f)):
                fail(f"no {f} in {rt}")
        s, e = read_json(os.path.join(rt, "summary.json")), read_json(os.path.join(emb,
                                                                                   "summary.json"))
        if s["converged"] != e["converged"]:
            fail(f"real time: converged {s['converged']}, embedded {e['converged']}")
        # The wall clock changes a tick here and there, not the run; on a loaded machine the
        # log lacks a message of some ticks, which the summary leaves out of its counts.
        for key in ("ticks", "init_ticks"):
            if abs(s[key] - e[key]) > 0.05 * e[key] + 10:
                fail(f"real time: {s[key]} {key}, embedded {e[key]}")
        if len(read_trace(os.path.join(rt, "trace.csv"))) > s["ticks"] + s["init_ticks"]:
            fail("trace.csv has more rows than the run has ticks")
        out = os.path.join(d, "report")
        run_report(bin_dir, [os.path.join(rt, "run.lcmlog"), "--out", out, "--quiet"], rc,
                   "real time")
        same_summary(s, read_json(os.path.join(out, "summary.json")), "report of a real-time log")
        print(f"real time: {s['ticks']} servo ticks (embedded {e['ticks']}), converged "
              f"{s['converged']}, {s['deadline_misses']} deadline misses; the report agrees")


def camera_frames(path):
    """(encoding, bytes) of every CAMERA_IMAGE in a log."""
    return [(m.encoding, bytes(m.data)) for m in
            (ds.camera_image_t.decode(ev.data) for ev in lcm.EventLog(path, "r")
             if ev.channel == "CAMERA_IMAGE")]


def log_size(bin_dir, config, port, overrides):
    lcm_or_skip(port)
    with open(os.path.join(os.path.dirname(config), "..", "scenes", "foam.yaml")) as f:
        fps = float(next(line for line in f if "frame_rate:" in line).split(":")[1].split("#")[0])
    signatures = {1: b"\x89PNG", 2: b"\xff\xd8"}
    with tempfile.TemporaryDirectory() as d:
        counts = {}
        for policy, every in (("jpeg", 1), ("png", 1), ("none", 1), ("jpeg", 3)):
            out = os.path.join(d, f"{policy}-{every}")
            r = subprocess.run([f"{bin_dir}/deformservo", "run", config, *sets(overrides),
                                "--set", f"outputs.log_images={policy}", "--set",
                                f"outputs.log_image_every={every}", "--multiprocess",
                                "--lcm-url", url(port), "--out", out, "--quiet"], timeout=600)
            if r.returncode not in (0, 1):
                fail(f"{policy}/{every}: the run exited with {r.returncode}")
            log = os.path.join(out, "run.lcmlog")
            sim_time = read_json(os.path.join(out, "summary.json"))["sim_time_s"]
            frames = camera_frames(log)
            counts[(policy, every)] = len(frames)
            size = os.path.getsize(log)
            print(f"log_images {policy}, every {every}: {len(frames)} frames, "
                  f"{size / 1e6:.2f} MB for {sim_time:.2f} s of run "
                  f"({size / 1e6 / sim_time:.2f} MB/s)")
            for enc, data in frames:
                want = {"jpeg": 2, "png": 1}[policy]
                if enc != want or not data.startswith(signatures[want]):
                    fail(f"{policy}: a frame with encoding {enc} and bytes {data[:4]!r}")
            if policy == "jpeg" and every == 1:
                if abs(len(frames) - sim_time * fps) > 2:
                    fail(f"{len(frames)} frames in {sim_time} s: not the camera's {fps} Hz")
                if size / sim_time > 2.5e6:
                    fail(f"the log takes {size / sim_time / 1e6:.2f} MB per second of run")
        if counts[("none", 1)] != 0:
            fail(f"log_images none logged {counts[('none', 1)]} frames")
        n = counts[("jpeg", 1)]
        if counts[("png", 1)] != n or counts[("jpeg", 3)] != (n + 2) // 3:
            fail(f"frames logged: {counts}")
        print("log size: frames at the camera's rate, compressed as outputs.log_images says")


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
    overrides = QUICK + (WITH_PLANT_OUTPUTS if what in ("end-to-end", "report") else []) + \
        sys.argv[6:]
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
    elif what == "report":
        report(bin_dir, config, port, overrides)
    elif what == "realtime":
        realtime(bin_dir, config, port, overrides)
    elif what == "log-size":
        log_size(bin_dir, config, port, overrides)
    else:
        fail(f"unknown test {what}")


if __name__ == "__main__":
    main()
