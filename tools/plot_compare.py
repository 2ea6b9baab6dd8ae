#!/usr/bin/env python3
"""Plots several deformservo runs against each other (docs/outputs.md):

  error_norm_compare.png  ||dy|| of every run on one plot          (Fig 20)
  velocity_compare.png    velocity inputs, one panel per run        (Figs 22-24)
  flow_compare.png        measured ydot_j against m_j, one row per run (Figs 27-29)

Each RUN is a run directory (trace.csv or run.lcmlog, optional summary.json), a trace.csv or
an LCM log, optionally prefixed by LABEL= . Without a label, summary.json's controller (or
estimator, with --by estimator) names the run, else the directory.

usage: python3 tools/plot_compare.py [--out DIR] [--by controller|estimator] [--title T]
                                     [--phase servo|init|all] RUN [RUN ...]
"""

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plot_run as pr  # noqa: E402

plt = pr.plt
np = pr.np


def load(spec, by, phase, lcmtypes):
    label, _, path = spec.rpartition("=") if "=" in spec else ("", "", spec)
    p = Path(path)
    run_dir = p if p.is_dir() else p.parent
    summary = {}
    if (run_dir / "summary.json").exists():
        summary = json.loads((run_dir / "summary.json").read_text())
    label = label or summary.get(by) or run_dir.name
    return label, pr.read_run(path, lcmtypes).select(phase), summary


def plot_error_norms(runs, out, title):
    fig, ax = plt.subplots(figsize=pr.SIZE)
    thresholds = set()
    for label, run, summary in runs:
        norm = np.linalg.norm(run.dy, axis=1)
        ax.semilogy(run.t, np.maximum(norm, 1e-12), label=label)
        if summary.get("threshold"):
            thresholds.add(summary["threshold"])
    for th in sorted(thresholds):
        ax.axhline(th, color="r", ls="--", lw=0.8, label=f"threshold {th:g}")
    ax.set(xlabel="time (s)", ylabel=r"$\|\Delta y\|$", title=f"{title}: error norm")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    return pr.save(fig, out, "error_norm_compare.png")


def plot_velocities(runs, out, title):
    fig, axes = plt.subplots(len(runs), 1, figsize=(pr.SIZE[0], max(pr.SIZE[1], 2.5 * len(runs))),
                             sharex=True, squeeze=False)
    for row, (label, run, _) in enumerate(runs):
        ax = axes[row, 0]
        for i, name in enumerate("xyz"):
            ax.plot(run.t, run.v[:, i], label=f"$v_{name}$")
        ax.set_ylabel(f"{label}\n(m/s)")
        ax.legend(fontsize="small", loc="upper right")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(f"{title}: velocity inputs")
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    return pr.save(fig, out, "velocity_compare.png")


def plot_flows(runs, out, title):
    h = max(run.h for _, run, _ in runs)
    fig, axes = plt.subplots(len(runs), h, figsize=(4 * h + 2, max(pr.SIZE[1], 2.5 * len(runs))),
                             sharex=True, squeeze=False)
    for row, (label, run, _) in enumerate(runs):
        for j in range(h):
            ax = axes[row, j]
            if j >= run.h:
                ax.axis("off")
                continue
            ax.plot(run.t, run.ydot[:, j], label=r"measured $\dot y_{%d}$" % (j + 1))
            ax.plot(run.t, run.m[:, j], "--", label=r"$m_{%d}$" % (j + 1))
            rms = np.sqrt(np.nanmean((run.m[:, j] - run.ydot[:, j]) ** 2))
            ax.set_title(f"{label}: feature {j + 1} (RMS {rms:.3g})", fontsize="small")
            ax.legend(fontsize="x-small", loc="upper right")
            ax.grid(alpha=0.3)
        axes[row, 0].set_ylabel("flow (units/s)")
    for j in range(h):
        axes[-1, j].set_xlabel("time (s)")
    fig.suptitle(f"{title}: measured flow against m(t)")
    fig.tight_layout()
    return pr.save(fig, out, "flow_compare.png")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", metavar="RUN")
    ap.add_argument("--out", default=".", help="output directory (default: .)")
    ap.add_argument("--by", choices=["controller", "estimator"], default="controller")
    ap.add_argument("--title", default="comparison")
    ap.add_argument("--phase", choices=["servo", "init", "all"], default="servo")
    ap.add_argument("--lcmtypes", help="directory of the generated Python LCM types")
    a = ap.parse_args(argv)
    runs = [load(spec, a.by, a.phase, a.lcmtypes) for spec in a.runs]
    labels = [label for label, _, _ in runs]
    if len(set(labels)) < len(labels):  # e.g. an estimator comparison labelled by controller
        runs = [(f"{label} ({Path(spec.rpartition('=')[2]).resolve().name})", run, summary)
                for spec, (label, run, summary) in zip(a.runs, runs)]
    os.makedirs(a.out, exist_ok=True)
    for p in (plot_error_norms(runs, a.out, a.title), plot_velocities(runs, a.out, a.title),
              plot_flows(runs, a.out, a.title)):
        print(p)


if __name__ == "__main__":
    main()
