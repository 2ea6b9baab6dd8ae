#!/usr/bin/env python3
"""Runs tools/plot_run.py or tools/plot_compare.py and checks that every PNG it names is a
valid PNG of a sensible size whose pixels are not all alike (not blank), and that the same
figures, built in-process, mark the servo phase's start exactly when init rows are shown.

usage: check_plots.py EXPECTED_COUNT TOOL ARGS...
       check_plots.py --self-test PLOT_RUN_PY DIR
         the checks reject bad input, and on synthetic runs written to DIR the plots say what
         they mean: feature names and units, the servo start, the eq 2 limits, the titles
"""

import csv
import importlib.util
import json
import math
import os
import shutil
import struct
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot  # noqa: E402
import numpy as np  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"
SERVO_STARTS = "servo starts"


def check(ok, what):
    """An explicit check: `assert` is a no-op under python -O."""
    if not ok:
        raise SystemExit(f"check_plots: {what}")


def check_png(path):
    with open(path, "rb") as f:
        head = f.read(33)
    if head[:8] != PNG or head[12:16] != b"IHDR":
        raise SystemExit(f"check_plots: {path} is not a PNG")
    width, height = struct.unpack(">II", head[16:24])
    if not (400 <= width <= 4000 and 300 <= height <= 4000):
        raise SystemExit(f"check_plots: {path} is {width} x {height} px")
    img = mpimg.imread(path)[..., :3]
    ink = np.mean(np.any(img < 0.9, axis=-1))  # share of pixels that are not near white
    # Axes and text are grey; the data lines are coloured: an empty plot has no colour.
    data = np.mean(img.max(axis=-1) - img.min(axis=-1) > 0.25)
    colours = len(np.unique((img.reshape(-1, 3) * 255).astype(np.uint8), axis=0))
    if ink < 0.01 or data < 0.002 or colours < 8:
        raise SystemExit(f"check_plots: {path} looks blank ({ink:.3%} ink, {data:.3%} "
                         f"coloured, {colours} colours)")
    print(f"{path}: {width} x {height}, {ink:.1%} ink, {data:.2%} coloured, {colours} colours")


def import_tool(path):
    spec = importlib.util.spec_from_file_location(os.path.basename(path)[:-3], path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# --- what a figure draws ---------------------------------------------------------------------

def axes_of(fig):
    return [ax for ax in fig.axes if ax.axison]


def labels(ax):
    return ax.get_legend_handles_labels()[1]


def servo_lines(ax):
    """axvline(0) labelled "servo starts": x data (0, 0) over the axes' height."""
    return [ln for ln in ax.get_lines() if ln.get_label() == SERVO_STARTS
            and list(ln.get_xdata()) == [0, 0] and ln.get_linestyle() == "--"]


def dashed_levels(ax):
    """y of the dashed horizontal lines (axhline: x data (0, 1) in axes coordinates)."""
    return sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines()
                  if list(ln.get_xdata()) == [0, 1] and ln.get_linestyle() == "--"
                  and ln.get_ydata()[0] == ln.get_ydata()[1])


def data_t(ax):
    """x of the curves that are not reference lines."""
    xs = [np.asarray(ln.get_xdata(), float) for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
    return np.concatenate(xs) if xs else np.array([])


def check_servo_marker(figs, source):
    """Every time plot marks t = 0 once when it shows init rows (t < 0), and never otherwise."""
    for name, fig in figs.items():
        if name.startswith("image_trajectory"):
            check(not any(servo_lines(ax) for ax in fig.axes), f"{source} {name}: servo start "
                  "drawn in the image plane")
            continue
        for ax in axes_of(fig):
            t = data_t(ax)
            want = int(len(t) > 0 and t.min() < 0)
            got = len(servo_lines(ax))
            check(got == want, f"{source} {name}: {got} servo-start lines on an axes whose "
                  f"time runs from {t.min() if len(t) else 'nothing'}, expected {want}")
            check(want == (SERVO_STARTS in labels(ax)), f"{source} {name}: legend and marker "
                  "disagree")


# --- synthetic runs --------------------------------------------------------------------------

DT, INIT_TICKS, SERVO_TICKS = 0.01, 50, 100
KAPPA_THETA = [{"name": "kappa(0,1,2)", "unit": ""}, {"name": "theta(1,2)", "unit": "rad"}]


def write_run(run_dir, k, features, limits, experiment, controller="dynamic"):
    """A trace.csv of INIT_TICKS init and SERVO_TICKS servo rows (t restarting at 0 in each
    phase, as TraceWriter writes it) and a summary.json with features and velocity_limits.
    Point features (unit px) follow their markers' pixels."""
    os.makedirs(run_dir, exist_ok=True)
    h = len(features)
    points = features[0]["unit"] == "px"
    header = (["t", "phase"] + [f"{c}_{i}" for c in ("x", "v") for i in range(3)]
              + [f"{c}_{j}" for c in ("y", "dy", "ydot", "m") for j in range(h)]
              + [f"s_{i}" for i in range(2 * k)] + ["saturated", "rank_deficient"])
    rows = []
    for n in range(INIT_TICKS + SERVO_TICKS):
        init = n < INIT_TICKS
        t = (n if init else n - INIT_TICKS) * DT
        tau = n * DT
        s = [100 + 40 * i + 10 * math.sin(tau + i) for i in range(2 * k)]
        y = s[:h] if points else [0.5 * math.cos(tau + j) for j in range(h)]
        y_star = [110 + 20 * j if points else 0.1 * (j + 1) for j in range(h)]
        dy = [a - b for a, b in zip(y, y_star)]
        ydot = [0.5 * math.cos(tau + j) for j in range(h)]
        m = [0.45 * math.cos(tau + j + 0.1) for j in range(h)]
        x = [0.5 + 0.01 * math.sin(tau), 0.1, -0.1]
        v = [0.008 * math.sin(3 * tau + i) for i in range(3)]
        rows.append([t, "init" if init else "servo"] + x + v + y + dy + ydot + m + s + [0, 0])
    with open(os.path.join(run_dir, "trace.csv"), "w", newline="") as f:
        csv.writer(f).writerows([header] + rows)
    summary = {"experiment": experiment, "controller": controller, "estimator": "perspective",
               "threshold": 0.01, "dt": DT, "features": features, "velocity_limits": limits}
    with open(os.path.join(run_dir, "summary.json"), "w") as f:
        json.dump(summary, f)
    return run_dir


def check_synthetic(plot_run_py, out):
    pr = import_tool(plot_run_py)
    pc = import_tool(os.path.join(os.path.dirname(plot_run_py), "plot_compare.py"))
    mixed = write_run(os.path.join(out, "mixed"), 3, KAPPA_THETA, [0.01, 0.02, 0.03],
                      "mixed_task")
    point = write_run(os.path.join(out, "point"), 2,
                      [{"name": f"{c}({i})", "unit": "px"} for i in range(2) for c in "uv"],
                      [0.05, 0.05, 0.05], "point_task", "adaptive")
    bare = os.path.join(out, "bare")  # the mixed run's trace alone
    os.makedirs(bare, exist_ok=True)
    shutil.copy(os.path.join(mixed, "trace.csv"), bare)

    # Mixed units (a curvature and an angle), both phases on the servo phase's clock.
    figs, _ = pr.make_figures([mixed, "--phase", "all"])
    check_servo_marker(figs, "mixed --phase all")
    ax = figs["error.png"].axes[0]
    check(ax.get_ylabel() == "error (units per feature, see legend)", f"ylabel {ax.get_ylabel()!r}")
    got = labels(ax)
    for name, unit in ((r"\kappa_{0,1,2}", "(dimensionless)"), (r"\theta_{1,2}", "(rad)")):
        check(any(name in lb and r"\Delta" in lb and lb.endswith(unit) for lb in got),
              f"error legend {got} lacks {name} {unit}")
    check(not any("y_" in lb or "feature units" in lb for lb in got), f"generic names in {got}")
    check(SERVO_STARTS in got, f"no servo start in the error legend {got}")
    check(ax.get_title().startswith("mixed_task: "), f"title {ax.get_title()!r}")
    t = data_t(ax)
    check(math.isclose(t.min(), -INIT_TICKS * DT) and 0 in t
          and math.isclose(t.max(), (SERVO_TICKS - 1) * DT),
          f"time runs {t.min()}..{t.max()}, expected init before 0 and servo from 0")
    check("time since servo start" in ax.get_xlabel(), f"xlabel {ax.get_xlabel()!r}")
    check("mixed units" in figs["error_norm.png"].axes[0].get_ylabel(), "error norm ylabel")
    ax = figs["velocity.png"].axes[0]
    check(dashed_levels(ax) == [-0.03, -0.02, -0.01, 0.01, 0.02, 0.03],
          f"velocity limit lines at {dashed_levels(ax)}, expected +-c = 0.01, 0.02, 0.03")
    check(any("c_x" in lb for lb in labels(ax)), f"velocity legend {labels(ax)}")
    flow = [a.get_ylabel() for a in figs["flow.png"].axes]
    check(flow == ["flow (1/s)", "flow (rad/s)"], f"flow ylabels {flow}")
    title = figs["image_trajectory.png"].axes[0].get_title()
    check("target" not in title and "target" not in labels(figs["image_trajectory.png"].axes[0]),
          f"image title promises targets that a curvature task cannot draw: {title!r}")
    close_all(figs)

    figs, _ = pr.make_figures([mixed])  # the servo phase alone: nothing to mark
    check_servo_marker(figs, "mixed --phase servo")
    check(data_t(figs["error.png"].axes[0]).min() == 0, "servo phase does not start at 0")
    close_all(figs)
    figs, _ = pr.make_figures([mixed, "--phase", "init"])  # all before the marked start
    check_servo_marker(figs, "mixed --phase init")
    check(math.isclose(data_t(figs["error.png"].axes[0]).max(), -DT), "init does not end at -dt")
    close_all(figs)

    # Point features: one unit, targets drawn, equal limits drawn once.
    figs, _ = pr.make_figures([point])
    ax = figs["error.png"].axes[0]
    check(ax.get_ylabel() == "error (px)", f"point ylabel {ax.get_ylabel()!r}")
    check(any(r"\Delta u_{0}$" in lb and "(px)" in lb for lb in labels(ax)), f"{labels(ax)}")
    check(figs["error_norm.png"].axes[0].get_ylabel() == r"$\|\Delta y\|$ (px)", "norm ylabel")
    ax = figs["image_trajectory.png"].axes[0]
    check("x target" in ax.get_title() and "target" in labels(ax), f"{ax.get_title()!r}")
    xs = [(ln.get_xdata()[0], ln.get_ydata()[0]) for ln in ax.get_lines() if ln.get_marker() == "x"]
    check(np.allclose(sorted(xs), [(110, 130), (150, 170)]),
          f"targets drawn at {xs}, expected y - dy of u(i), v(i)")
    ax = figs["velocity.png"].axes[0]
    check(dashed_levels(ax) == [-0.05, 0.05], f"point limit lines {dashed_levels(ax)}")
    check([a.get_ylabel() for a in figs["flow.png"].axes] == ["flow (px/s)"] * 4, "flow ylabels")
    close_all(figs)

    # No summary.json: generic names and units, titled by the file, no limits.
    figs, _ = pr.make_figures([bare, "--phase", "all"])
    check_servo_marker(figs, "bare --phase all")
    ax = figs["error.png"].axes[0]
    check(ax.get_title().startswith("trace (no summary.json)"), f"bare title {ax.get_title()!r}")
    check(ax.get_ylabel() == "error (feature units)", f"bare ylabel {ax.get_ylabel()!r}")
    check(r"$\Delta y_{0}$" in labels(ax), f"bare legend {labels(ax)}")
    check(dashed_levels(figs["velocity.png"].axes[0]) == [], "limit lines without limits")
    check(figs["flow.png"].axes[0].get_ylabel() == "flow (feature units/s)", "bare flow ylabel")
    close_all(figs)

    # Comparison: the runs' common names and units, each run's limits, one clock.
    mixed2 = write_run(os.path.join(out, "mixed_static"), 3, KAPPA_THETA, [0.04, 0.04, 0.04],
                       "mixed_task_static", "static")
    figs, _ = pc.make_figures(["--phase", "all", mixed, mixed2])
    check_servo_marker(figs, "compare --phase all")
    flow = figs["flow_compare.png"].axes
    check([a.get_ylabel() for a in flow] == ["flow (1/s)", "flow (rad/s)"] * 2,
          f"compare flow ylabels {[a.get_ylabel() for a in flow]}")
    check(r"\theta_{1,2}" in flow[1].get_title() and "rad/s" in flow[1].get_title(),
          f"compare flow title {flow[1].get_title()!r}")
    vel = figs["velocity_compare.png"].axes
    check([dashed_levels(a) for a in vel] == [[-0.03, -0.02, -0.01, 0.01, 0.02, 0.03],
                                              [-0.04, 0.04]],
          f"compare limit lines {[dashed_levels(a) for a in vel]}")
    check("mixed units" in figs["error_norm_compare.png"].axes[0].get_ylabel(), "compare norm")
    close_all(figs)
    figs, _ = pc.make_figures([mixed, point])  # h = 2 and 4: no common names
    titles = [a.get_title() for a in figs["flow_compare.png"].axes if a.axison]
    check(all("y_{" in t for t in titles), f"differing runs keep their names: {titles}")
    check_servo_marker(figs, "compare --phase servo")
    close_all(figs)
    other = write_run(os.path.join(out, "mixed_other"), 3,
                      [KAPPA_THETA[0], {"name": "theta(2,3)", "unit": "rad"}], None,
                      "other_markers")  # velocity_limits null: no lines, no failure
    figs, _ = pc.make_figures([mixed, other])  # same h, other names: no common names
    titles = [a.get_title() for a in figs["flow_compare.png"].axes]
    check(all("y_{" in t for t in titles), f"differently named runs share names: {titles}")
    close_all(figs)
    print(f"self-test: synthetic runs in {out} plotted with names, units, servo start, limits")


def close_all(figs):
    for fig in figs.values():
        matplotlib.pyplot.close(fig)


def self_test(plot_run, out):
    os.makedirs(out, exist_ok=True)
    blank = os.path.join(out, "blank.png")
    fig, ax = matplotlib.pyplot.subplots(figsize=(8, 5))  # axes and labels, no data
    ax.set(xlabel="time (s)", ylabel="error", title="no data")
    fig.savefig(blank, dpi=100)
    try:
        check_png(blank)
    except SystemExit:
        pass
    else:
        raise SystemExit("check_plots: a blank PNG passed the check")
    bad = os.path.join(out, "not_a_trace.csv")
    with open(bad, "w") as f:
        f.write("a,b\n1,2\n")
    res = subprocess.run([sys.executable, plot_run, bad, "--out", out], capture_output=True,
                         text=True)
    if res.returncode == 0 or "not_a_trace.csv" not in res.stderr or "t" not in res.stderr:
        raise SystemExit(f"check_plots: plot_run accepted a bad CSV: {res.stderr!r}")
    print(f"self-test: blank PNG rejected; bad CSV: {res.stderr.strip()}")
    check_synthetic(plot_run, os.path.join(out, "synthetic"))


def main(argv):
    if len(argv) == 4 and argv[1] == "--self-test":
        self_test(argv[2], argv[3])
        return
    if len(argv) < 3:
        raise SystemExit(__doc__)
    expected = int(argv[1])
    res = subprocess.run([sys.executable] + argv[2:], capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"check_plots: {argv[2]} failed ({res.returncode}):\n{res.stderr}")
    paths = [line for line in res.stdout.splitlines() if line.endswith(".png")]
    if len(paths) != expected:
        raise SystemExit(f"check_plots: expected {expected} PNGs, got {paths}")
    for p in paths:
        check_png(p)
    figs, _ = import_tool(argv[2]).make_figures(argv[3:])
    check(sorted(figs) == sorted(os.path.basename(p) for p in paths), "figures and PNGs differ")
    check_servo_marker(figs, os.path.basename(argv[2]))
    close_all(figs)
    print("check_plots: ok")


if __name__ == "__main__":
    main(sys.argv)
