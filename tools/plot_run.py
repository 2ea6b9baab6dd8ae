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
servo phase, for every input and phase (init rows have t < 0). Feature names and units, the
velocity limits of eq 2 and the title come from the run's summary.json when there is one.
Headless (Agg backend).

usage: python3 tools/plot_run.py RUN [--out DIR] [--title TEXT] [--threshold T]
                                 [--phase servo|init|all] [--lcmtypes DIR]
  RUN: trace.csv, a .lcmlog file, or a run directory holding trace.csv (or run.lcmlog)
"""

import argparse
import csv
import json
import math
import os
import re
import sys
from pathlib import Path
from typing import NamedTuple

import matplotlib

sys.path.insert(0, str(Path(__file__).resolve().parent))
import lcm_types  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
DPI = 100
SIZE = (8, 5)
TIME_LABEL = "time since servo start (s)"
AXES = "xyz"


class Run:
    """Columns of a run as numpy arrays: t (N), phase (N strings), x, v (N x 3), y, dy, ydot,
    m (N x h), s (N x 2k). servo_at_zero: t = 0 is the start of the servo phase (false only
    for a run that never reached it: then its init rows keep their own clock)."""

    def __init__(self, t, phase, x, v, y, dy, ydot, m, s, servo_at_zero=True):
        self.t, self.phase = np.asarray(t, float), np.asarray(phase)
        self.x, self.v = np.asarray(x, float), np.asarray(v, float)
        self.y, self.dy = np.asarray(y, float), np.asarray(dy, float)
        self.ydot, self.m = np.asarray(ydot, float), np.asarray(m, float)
        self.s = np.asarray(s, float)
        self.servo_at_zero = servo_at_zero

    def select(self, phase):
        if phase == "all":
            keep = np.ones(len(self.t), bool)
        else:
            keep = self.phase == phase
        if not keep.any():
            keep = np.ones(len(self.t), bool)
        return Run(self.t[keep], self.phase[keep], self.x[keep], self.v[keep], self.y[keep],
                   self.dy[keep], self.ydot[keep], self.m[keep], self.s[keep], self.servo_at_zero)

    @property
    def shows_servo_start(self):
        """Init rows are shown on the servo phase's clock: the plots mark where it starts."""
        return self.servo_at_zero and bool((self.phase == "init").any())

    @property
    def h(self):
        return self.dy.shape[1]

    @property
    def k(self):
        return self.s.shape[1] // 2


class Feature(NamedTuple):
    """One coordinate of y as summary.json's "features" names it: name "u(0)", "v(0)",
    "theta(1,2)", "kappa(0,1,2)"; unit "px", "rad", "" (dimensionless), or None (unknown)."""
    name: str
    unit: str | None


# "theta(1,2)" -> ("theta", "1,2"); the generic "y3" -> ("y", "3"). Marker ids only, so that
# nothing from the file reaches mathtext unescaped.
_NAME = re.compile(r"^([A-Za-z]+)(?:\(([\d, ]*)\)|(\d+))$")
_SYMBOLS = {"theta": r"\theta", "kappa": r"\kappa"}


def generic_features(h):
    return [Feature(f"y{j}", None) for j in range(h)]


def features_of(summary, h):
    """summary.json's features when they name all h coordinates, else y0..y{h-1} (older runs,
    a bare log, or a summary of another task)."""
    fs = summary.get("features")
    if (isinstance(fs, list) and len(fs) == h
            and all(isinstance(f, dict) and isinstance(f.get("name"), str)
                    and isinstance(f.get("unit"), str) for f in fs)):
        return [Feature(f["name"], f["unit"]) for f in fs]
    if fs:
        print(f"plot_run: summary.json's features do not name the trace's {h} coordinates; "
              f"using y0..y{h - 1}", file=sys.stderr)
    return generic_features(h)


def named(features):
    """The features come from summary.json (the generic ones have no unit)."""
    return any(f.unit is not None for f in features)


def tex(feature, op=""):
    r"""A coordinate's name as mathtext: "theta(1,2)" -> $\theta_{1,2}$; op "Delta" gives
    $\Delta \theta_{1,2}$, "dot" $\dot{\theta}_{1,2}$. Names of another form stay plain text."""
    m = _NAME.match(feature.name)
    if not m:
        plain = feature.name.replace("$", r"\$")
        return {"": plain, "Delta": "Δ" + plain, "dot": f"d/dt {plain}"}[op]
    sym, sub = m.group(1), (m.group(2) if m.group(2) is not None else m.group(3))
    sym = _SYMBOLS.get(sym, sym if len(sym) == 1 else r"\mathrm{%s}" % sym)
    body = {"": sym, "Delta": r"\Delta " + sym, "dot": r"\dot{%s}" % sym}[op]
    sub = sub.replace(" ", "")
    return f"${body}_{{{sub}}}$" if sub else f"${body}$"


def unit_text(unit):
    return "feature units" if unit is None else unit or "dimensionless"


def rate_text(unit):
    return "feature units/s" if unit is None else f"{unit or '1'}/s"


def legend_label(feature, op=""):
    """The name, with the unit when it is known: legends carry the units of mixed features."""
    label = tex(feature, op)
    return label if feature.unit is None else f"{label} ({unit_text(feature.unit)})"


def axis_label(quantity, features, rate=False):
    units = {f.unit for f in features}
    if len(units) > 1:
        return f"{quantity} (units per feature, see legend)"
    unit = units.pop() if units else None
    return f"{quantity} ({rate_text(unit) if rate else unit_text(unit)})"


def norm_label(features):
    units = {f.unit for f in features}
    if len(units) > 1:  # the paper's ||Delta y|| of the beam mixes curvature and an angle
        return r"$\|\Delta y\|$ (mixed units: %s)" % ", ".join(sorted(map(unit_text, units)))
    return r"$\|\Delta y\|$ (%s)" % unit_text(units.pop() if units else None)


def velocity_limits(summary):
    """c_i of eq 2 (m/s) per axis from summary.json's velocity_limits, None where unknown or
    not a positive finite number; None when there is none."""
    c = summary.get("velocity_limits")
    if not isinstance(c, list) or len(c) != 3:
        return None
    c = [float(x) if isinstance(x, (int, float)) and not isinstance(x, bool)
         and math.isfinite(x) and x > 0 else None for x in c]
    return c if any(x is not None for x in c) else None


def mark_servo_start(ax, runs):
    if any(run.shows_servo_start for run in runs):
        ax.axvline(0, color="k", ls="--", lw=1, label="servo starts")


def draw_velocity(ax, run, limits):
    """v_x, v_y, v_z and the eq 2 bounds +-c_i: one grey pair when all c_i agree, else one
    pair per axis in its curve's colour."""
    lines = [ax.plot(run.t, run.v[:, i], label=f"$v_{name}$")[0] for i, name in enumerate(AXES)]
    known = [(i, c) for i, c in enumerate(limits or []) if c is not None]
    if len(known) == 3 and len({c for _, c in known}) == 1:
        c = known[0][1]
        pairs = [("0.3", rf"eq 2 limit $\pm c$ = {c:g} m/s", c)]
    else:
        pairs = [(lines[i].get_color(), rf"eq 2 limit $\pm c_{AXES[i]}$ = {c:g} m/s", c)
                 for i, c in known]
    for colour, label, c in pairs:
        ax.axhline(c, color=colour, ls="--", lw=1, label=label)
        ax.axhline(-c, color=colour, ls="--", lw=1)
    mark_servo_start(ax, [run])


def draw_flow(ax, run, j, feature):
    ax.plot(run.t, run.ydot[:, j], label="measured " + tex(feature, "dot"))
    ax.plot(run.t, run.m[:, j], "--",
            label=r"estimate $m = \hat{J}\dot{x}$ of " + tex(feature, "dot"))
    mark_servo_start(ax, [run])
    ax.set_ylabel(axis_label("flow", [feature], rate=True))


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

    t = np.array([float(r[col["t"]]) for r in body])
    phase = np.array([r[col["phase"]] for r in body])
    t, servo_at_zero = servo_clock(t, phase)
    return Run(t, phase, block("x"), block("v"), block("y"), block("dy"), block("ydot"),
               block("m"), block("s"), servo_at_zero)


def servo_clock(t, phase):
    """trace.csv restarts t at each phase; one clock for both puts the init rows before
    t = 0, the servo phase's first tick, which comes one period after the last init tick."""
    init, servo = phase == "init", phase == "servo"
    if not servo.any():
        return t, False
    if not init.any():
        return t, True
    steps = np.diff(t[init]) if init.sum() > 1 else np.diff(t[servo])
    dt = float(np.median(steps)) if len(steps) else 0.0
    return np.where(init, t - t[init].max() - dt, t), True


def import_lcm(lcmtypes):
    try:
        return lcm_types.import_lcm(lcmtypes)
    except ImportError as e:
        fail(str(e))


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
    y, dy, ydot, m, init = [], [], [], [], []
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
        init.append(d.phase == ds.deformation_t.INIT)
    for key, width in (("x", 3), ("v", 3), ("s", 2)):
        first = next((r for r in cols[key] if r is not None), [math.nan] * width)
        cols[key] = [r if r is not None else [math.nan] * len(first) for r in cols[key]]
    t = np.array(cols["t"])
    init = np.array(init)
    if init.all():
        # No tick is marked SERVO (or FINAL): a log without phases; its first tick is t = 0.
        init[:] = False
    t0 = t[~init][0]  # the sim clock runs on through both phases: init ticks get t < 0
    return Run(t - t0, np.where(init, "init", "servo"), cols["x"], cols["v"], y, dy, ydot, m,
               cols["s"])


def locate(path):
    """The data file of RUN: itself, or a run directory's trace.csv (else run.lcmlog)."""
    p = Path(path)
    if p.is_dir():
        for name in ("trace.csv", "run.lcmlog"):
            if (p / name).exists():
                return p / name
        fail(f"{path}: no trace.csv or run.lcmlog in this directory")
    if not p.exists():
        fail(f"{path}: no such file")
    return p


def read_run(path, lcmtypes=None):
    p = locate(path)
    if p.suffix == ".csv":
        return read_csv(p)
    return read_lcm(p, lcmtypes)


def read_summary(path):
    """summary.json next to RUN's data file, or {} (a bare log or trace, an older run)."""
    f = locate(path).parent / "summary.json"
    return json.loads(f.read_text()) if f.exists() else {}


def default_title(path, summary):
    src = locate(path)
    return summary.get("experiment") or f"{src.stem} (no summary.json)"


def point_targets(run, features):
    """Targets s* of the markers whose pixels are features: y - dy at the last tick, in the
    rows named u(i), v(i); without names, the row pairs equal to a marker's pixels."""
    y_star = run.y[-1] - run.dy[-1]
    if named(features):
        rows = {}
        for j, f in enumerate(features):
            m = _NAME.match(f.name)
            if m and m.group(1) in ("u", "v") and (m.group(2) or "").isdigit():
                rows.setdefault(int(m.group(2)), {})[m.group(1)] = j
        return {i: y_star[[r["u"], r["v"]]] for i, r in rows.items()
                if len(r) == 2 and i < run.k}
    targets = {}
    for j in range(run.h // 2):
        yj = run.y[0, 2 * j:2 * j + 2]
        for i in range(run.k):
            if np.allclose(yj, run.s[0, 2 * i:2 * i + 2], atol=1e-9):
                targets[i] = y_star[2 * j:2 * j + 2]
    return targets


def finish(ax, title, legend_size=None, grid_which="major"):
    ax.set_title(title)
    ax.legend(fontsize=legend_size)
    ax.grid(alpha=0.3, which=grid_which)


def fig_error(run, title, features):
    fig, ax = plt.subplots(figsize=SIZE)
    for j, f in enumerate(features):
        ax.plot(run.t, run.dy[:, j], label=legend_label(f, "Delta"))
    ax.axhline(0, color="k", lw=0.5)
    mark_servo_start(ax, [run])
    ax.set(xlabel=TIME_LABEL, ylabel=axis_label("error", features))
    finish(ax, f"{title}: error coordinates")
    return fig


def fig_error_norm(run, title, features, threshold):
    fig, ax = plt.subplots(figsize=SIZE)
    norm = np.linalg.norm(run.dy, axis=1)
    ax.semilogy(run.t, np.maximum(norm, 1e-12), label=r"$\|\Delta y\|$")
    if threshold:
        ax.axhline(threshold, color="r", ls="--", label=f"threshold {threshold:g}")
    mark_servo_start(ax, [run])
    ax.set(xlabel=TIME_LABEL, ylabel=norm_label(features))
    finish(ax, f"{title}: error norm", grid_which="both")
    return fig


def fig_image(run, title, features):
    fig, ax = plt.subplots(figsize=SIZE)
    targets = point_targets(run, features)
    for i in range(run.k):
        mu, nu = run.s[:, 2 * i], run.s[:, 2 * i + 1]
        line, = ax.plot(mu, nu, label=f"marker {i}")
        ax.plot(mu[0], nu[0], "o", color=line.get_color())
        ax.plot(mu[-1], nu[-1], "s", color=line.get_color())
    for n, (i, target) in enumerate(sorted(targets.items())):
        ax.plot(*target, "x", color="g", ms=12, mew=2, label="target" if n == 0 else None)
    ax.invert_yaxis()  # nu points down in the image
    ax.set_aspect("equal", adjustable="datalim")
    # Only point features give a marker's target pixels (the trace has no s*).
    drawn = "o start, square end" + (", x target" if targets else "")
    ax.set(xlabel=r"$\mu$ (px)", ylabel=r"$\nu$ (px)")
    finish(ax, f"{title}: image plane ({drawn})", legend_size="small")
    return fig


def fig_position(run, title):
    fig, ax = plt.subplots(figsize=SIZE)
    for i, name in enumerate(AXES):
        ax.plot(run.t, run.x[:, i], label=name)
    mark_servo_start(ax, [run])
    ax.set(xlabel=TIME_LABEL, ylabel="end-effector position (m, base frame)")
    finish(ax, f"{title}: end-effector position")
    return fig


def fig_velocity(run, title, limits):
    fig, ax = plt.subplots(figsize=SIZE)
    draw_velocity(ax, run, limits)
    ax.set(xlabel=TIME_LABEL, ylabel="velocity input (m/s)")
    finish(ax, f"{title}: velocity inputs")
    return fig


def fig_flow(run, title, features):
    fig, axes = plt.subplots(run.h, 1, figsize=(SIZE[0], max(SIZE[1], 2.2 * run.h)),
                             sharex=True, squeeze=False)
    for j, f in enumerate(features):
        ax = axes[j, 0]
        draw_flow(ax, run, j, f)
        ax.legend(fontsize="small", loc="upper right")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(f"{title}: measured flow against m(t)")
    axes[-1, 0].set_xlabel(TIME_LABEL)
    fig.tight_layout()
    return fig


def figures(run, title, threshold=None, features=None, limits=None):
    """The six plots as {file name: Figure}, unsaved. features: a Feature per coordinate of y
    (default y0..y{h-1}); limits: c_i of eq 2 per axis (m/s, None where unknown) or None."""
    features = features or generic_features(run.h)
    return {"error.png": fig_error(run, title, features),
            "error_norm.png": fig_error_norm(run, title, features, threshold),
            "image_trajectory.png": fig_image(run, title, features),
            "ee_position.png": fig_position(run, title),
            "velocity.png": fig_velocity(run, title, limits),
            "flow.png": fig_flow(run, title, features)}


def save_all(figs, out):
    os.makedirs(out, exist_ok=True)
    paths = []
    for name, fig in figs.items():
        paths.append(Path(out) / name)
        fig.savefig(paths[-1], dpi=DPI)
        plt.close(fig)
    return paths


def plot_run(run, out, title, threshold=None, features=None, limits=None):
    return save_all(figures(run, title, threshold, features, limits), out)


def make_figures(argv=None):
    """What main() draws for ARGV, unsaved: ({file name: Figure}, output directory)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="trace.csv, an LCM log, or a run directory")
    ap.add_argument("--out", help="output directory (default: the run's directory)")
    ap.add_argument("--title", help="plot title prefix (default: summary.json's experiment, "
                    "else the data file's stem)")
    ap.add_argument("--threshold", type=float,
                    help="stop threshold drawn on error_norm.png (default: summary.json's)")
    ap.add_argument("--phase", choices=["servo", "init", "all"], default="servo")
    ap.add_argument("--lcmtypes", help="directory of the generated Python LCM types")
    a = ap.parse_args(argv)
    summary = read_summary(a.run)
    threshold = a.threshold if a.threshold is not None else summary.get("threshold")
    run = read_run(a.run, a.lcmtypes).select(a.phase)
    figs = figures(run, a.title or default_title(a.run, summary), threshold,
                   features_of(summary, run.h), velocity_limits(summary))
    return figs, a.out or locate(a.run).parent


def main(argv=None):
    for p in save_all(*make_figures(argv)):
        print(p)


if __name__ == "__main__":
    main()
