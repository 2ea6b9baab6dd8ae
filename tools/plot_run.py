#!/usr/bin/env python3
"""Plots one deformservo run as PNGs that mirror the paper's figures (docs/outputs.md):

  error.png            error coordinates dy_j over time            (Figs 9, 10, 18)
  error_norm.png       ||dy|| over time, log scale, threshold       (Figs 18, 20)
  image_trajectory.png marker pixels in the image plane            (Fig 21)
  ee_position.png      end-effector position x over time           (Figs 13, 14, 19)
  velocity.png         velocity inputs v over time                 (Figs 22-24)
  flow.png             measured flow ydot_j against m_j(t)          (Figs 11, 12, 27-29)

The input is a trace.csv of the C++ TraceWriter, or an LCM log of the run (channels TICK,
ROBOT_STATE, FEATURE_POINTS, COMMAND, DEFORMATION). Times are seconds since the start of the
servo phase (of the log, for an LCM log). Headless (Agg backend).

usage: python3 tools/plot_run.py RUN [--out DIR] [--title TEXT] [--threshold T]
                                 [--phase servo|init|all] [--lcmtypes DIR]
  RUN: trace.csv, a .lcmlog file, or a run directory holding trace.csv (or run.lcmlog)
"""

import argparse
import csv
import glob
import json
import math
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
DPI = 100
SIZE = (8, 5)


class Run:
    """Columns of a run as numpy arrays: t (N), phase (N strings), x, v (N x 3), y, dy, ydot,
    m (N x h), s (N x 2k)."""

    def __init__(self, t, phase, x, v, y, dy, ydot, m, s):
        self.t, self.phase = np.asarray(t, float), np.asarray(phase)
        self.x, self.v = np.asarray(x, float), np.asarray(v, float)
        self.y, self.dy = np.asarray(y, float), np.asarray(dy, float)
        self.ydot, self.m = np.asarray(ydot, float), np.asarray(m, float)
        self.s = np.asarray(s, float)

    def select(self, phase):
        if phase == "all":
            keep = np.ones(len(self.t), bool)
        else:
            keep = self.phase == phase
        if not keep.any():
            keep = np.ones(len(self.t), bool)
        t = self.t[keep]
        if phase == "all" and (self.phase == "init").any() and (self.phase == "servo").any():
            # One clock for both phases: the servo phase starts after the initialisation.
            init = self.phase[keep] == "init"
            dt = np.median(np.diff(t[init])) if init.sum() > 1 else 0.0
            t = np.where(init, t, t + t[init].max() + dt)
        return Run(t, self.phase[keep], self.x[keep], self.v[keep], self.y[keep], self.dy[keep],
                   self.ydot[keep], self.m[keep], self.s[keep])

    @property
    def h(self):
        return self.dy.shape[1]

    @property
    def k(self):
        return self.s.shape[1] // 2


def fail(msg):
    raise SystemExit(f"plot_run: {msg}")


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        fail(f"{path}: empty file, expected a trace.csv header")
    header, body = rows[0], rows[1:]
    if not body:
        fail(f"{path}: no data rows")
    col = {name: i for i, name in enumerate(header)}
    for need in ("t", "phase", "x_0", "v_0", "y_0", "dy_0", "ydot_0", "m_0", "s_0"):
        if need not in col:
            fail(f"{path}: missing column {need!r} (is this a trace.csv?)")

    def block(prefix):
        names = sorted((n for n in header if n.startswith(prefix + "_")
                        and n[len(prefix) + 1:].isdigit()), key=lambda n: int(n.split("_")[-1]))
        idx = [col[n] for n in names]
        try:
            return [[float(r[i]) for i in idx] for r in body]
        except (ValueError, IndexError) as e:
            fail(f"{path}: bad number in the {prefix} columns: {e}")

    t = [float(r[col["t"]]) for r in body]
    phase = [r[col["phase"]] for r in body]
    return Run(t, phase, block("x"), block("v"), block("y"), block("dy"), block("ydot"),
               block("m"), block("s"))


def import_lcm(lcmtypes):
    """lcm and the generated types: from the path, else the build tree and the venv of
    tools/install-deps.sh (Debian's python3 has matplotlib; the venv has lcm)."""
    for d in [lcmtypes, REPO / "build" / "lcmtypes" / "python"]:
        if d and Path(d).is_dir():
            sys.path.append(str(d))
    try:
        import lcm  # noqa: F401
    except ImportError:
        sys.path.extend(glob.glob("/opt/deformservo/venv/lib/python3*/site-packages"))
    try:
        import lcm
        import deformservo as ds
    except ImportError as e:
        fail(f"reading an LCM log needs lcm and the generated types ({e}); run "
             "tools/install-deps.sh and build, or pass --lcmtypes build/lcmtypes/python")
    return lcm, ds


def read_lcm(path, lcmtypes=None):
    lcm, ds = import_lcm(lcmtypes)
    decoders = {"TICK": ds.tick_t, "ROBOT_STATE": ds.robot_state_t,
                "FEATURE_POINTS": ds.feature_points_t, "COMMAND": ds.command_t,
                "DEFORMATION": ds.deformation_t}
    by_tick = {name: {} for name in decoders}
    for ev in lcm.EventLog(str(path), "r"):
        t = decoders.get(ev.channel)
        if t is None:
            continue
        try:
            msg = t.decode(ev.data)
        except Exception:  # undecodable events are counted by tools/log-summary.py
            continue
        by_tick[ev.channel][msg.tick] = msg
    ticks = sorted(by_tick["DEFORMATION"])
    if not ticks:
        fail(f"{path}: no DEFORMATION messages")
    last = {}
    cols = {k: [] for k in ("t", "x", "v", "s")}
    y, dy, ydot, m = [], [], [], []
    for n in ticks:
        d = by_tick["DEFORMATION"][n]
        tick = by_tick["TICK"].get(n)
        cols["t"].append((tick.sim_utime if tick else d.header.utime) / 1e6)
        for key, ch, get in (("x", "ROBOT_STATE", lambda r: list(r.x)),
                             ("v", "COMMAND", lambda c: list(c.v)),
                             ("s", "FEATURE_POINTS", lambda f: [c for p in f.s for c in p])):
            msg = by_tick[ch].get(n)
            if msg is not None:
                last[key] = get(msg)  # a frame slower than the ticks: hold the last value
            cols[key].append(last.get(key))
        y.append(list(d.y))
        dy.append(list(d.dy))
        ydot.append(list(d.ydot))
        m.append(list(d.m))
    for key, width in (("x", 3), ("v", 3), ("s", 2)):
        first = next((r for r in cols[key] if r is not None), [math.nan] * width)
        cols[key] = [r if r is not None else [math.nan] * len(first) for r in cols[key]]
    t0 = cols["t"][0]
    return Run([t - t0 for t in cols["t"]], ["servo"] * len(ticks), cols["x"], cols["v"], y, dy,
               ydot, m, cols["s"])


def read_run(path, lcmtypes=None):
    p = Path(path)
    if p.is_dir():
        for name in ("trace.csv", "run.lcmlog"):
            if (p / name).exists():
                p = p / name
                break
        else:
            fail(f"{path}: no trace.csv or run.lcmlog in this directory")
    if not p.exists():
        fail(f"{path}: no such file")
    if p.suffix == ".csv":
        return read_csv(p)
    return read_lcm(p, lcmtypes)


def point_targets(run):
    """Targets s* of the markers that are point features (y_{2j}, y_{2j+1} = s_i): y - dy."""
    targets = {}
    for j in range(run.h // 2):
        yj = run.y[0, 2 * j:2 * j + 2]
        for i in range(run.k):
            if np.allclose(yj, run.s[0, 2 * i:2 * i + 2], atol=1e-9):
                targets[i] = run.y[-1, 2 * j:2 * j + 2] - run.dy[-1, 2 * j:2 * j + 2]
    return targets


def save(fig, out, name):
    path = Path(out) / name
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_error(run, out, title):
    fig, ax = plt.subplots(figsize=SIZE)
    for j in range(run.h):
        ax.plot(run.t, run.dy[:, j], label=f"$\\Delta y_{{{j + 1}}}$")
    ax.axhline(0, color="k", lw=0.5)
    ax.set(xlabel="time (s)", ylabel="error (feature units)",
           title=f"{title}: error coordinates")
    ax.legend()
    ax.grid(alpha=0.3)
    return save(fig, out, "error.png")


def plot_error_norm(run, out, title, threshold):
    fig, ax = plt.subplots(figsize=SIZE)
    norm = np.linalg.norm(run.dy, axis=1)
    ax.semilogy(run.t, np.maximum(norm, 1e-12), label=r"$\|\Delta y\|$")
    if threshold:
        ax.axhline(threshold, color="r", ls="--", label="threshold")
    ax.set(xlabel="time (s)", ylabel=r"$\|\Delta y\|$", title=f"{title}: error norm")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    return save(fig, out, "error_norm.png")


def plot_image(run, out, title):
    fig, ax = plt.subplots(figsize=SIZE)
    targets = point_targets(run)
    for i in range(run.k):
        mu, nu = run.s[:, 2 * i], run.s[:, 2 * i + 1]
        line, = ax.plot(mu, nu, label=f"marker {i}")
        ax.plot(mu[0], nu[0], "o", color=line.get_color())
        ax.plot(mu[-1], nu[-1], "s", color=line.get_color())
        if i in targets:
            ax.plot(*targets[i], "x", color="g", ms=12, mew=2)
    ax.invert_yaxis()  # nu points down in the image
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel=r"$\mu$ (px)", ylabel=r"$\nu$ (px)",
           title=f"{title}: image plane (o start, square end, x target)")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return save(fig, out, "image_trajectory.png")


def plot_position(run, out, title):
    fig, ax = plt.subplots(figsize=SIZE)
    for i, name in enumerate("xyz"):
        ax.plot(run.t, run.x[:, i], label=name)
    ax.set(xlabel="time (s)", ylabel="end-effector position (m, base frame)",
           title=f"{title}: end-effector position")
    ax.legend()
    ax.grid(alpha=0.3)
    return save(fig, out, "ee_position.png")


def plot_velocity(run, out, title):
    fig, ax = plt.subplots(figsize=SIZE)
    for i, name in enumerate("xyz"):
        ax.plot(run.t, run.v[:, i], label=f"$v_{name}$")
    ax.set(xlabel="time (s)", ylabel="velocity input (m/s)", title=f"{title}: velocity inputs")
    ax.legend()
    ax.grid(alpha=0.3)
    return save(fig, out, "velocity.png")


def plot_flow(run, out, title):
    fig, axes = plt.subplots(run.h, 1, figsize=(SIZE[0], max(SIZE[1], 2.2 * run.h)),
                             sharex=True, squeeze=False)
    for j in range(run.h):
        ax = axes[j, 0]
        ax.plot(run.t, run.ydot[:, j], label=r"measured $\dot y_{%d}$" % (j + 1))
        ax.plot(run.t, run.m[:, j], "--", label=r"$m_{%d}(t)$" % (j + 1))
        ax.set_ylabel("flow (units/s)")
        ax.legend(fontsize="small", loc="upper right")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(f"{title}: measured flow against m(t)")
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    return save(fig, out, "flow.png")


def plot_run(run, out, title, threshold=None):
    os.makedirs(out, exist_ok=True)
    return [plot_error(run, out, title), plot_error_norm(run, out, title, threshold),
            plot_image(run, out, title), plot_position(run, out, title),
            plot_velocity(run, out, title), plot_flow(run, out, title)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="trace.csv, an LCM log, or a run directory")
    ap.add_argument("--out", help="output directory (default: the run's directory)")
    ap.add_argument("--title", help="plot title prefix (default: summary.json's experiment)")
    ap.add_argument("--threshold", type=float,
                    help="stop threshold drawn on error_norm.png (default: summary.json's)")
    ap.add_argument("--phase", choices=["servo", "init", "all"], default="servo")
    ap.add_argument("--lcmtypes", help="directory of the generated Python LCM types")
    a = ap.parse_args(argv)
    run_dir = Path(a.run) if Path(a.run).is_dir() else Path(a.run).parent
    summary = {}
    if (run_dir / "summary.json").exists():
        summary = json.loads((run_dir / "summary.json").read_text())
    title = a.title or summary.get("experiment") or run_dir.name
    threshold = a.threshold if a.threshold is not None else summary.get("threshold")
    run = read_run(a.run, a.lcmtypes).select(a.phase)
    for p in plot_run(run, a.out or run_dir, title, threshold):
        print(p)


if __name__ == "__main__":
    main()
