#!/usr/bin/env python3
"""Plots several deformservo runs against each other (docs/outputs.md):

  error_norm_compare.png  ||dy|| of every run on one plot          (Fig 20)
  velocity_compare.png    velocity inputs, one panel per run        (Figs 22-24)
  flow_compare.png        measured ydot_j against m_j, one row per run (Figs 27-29)

Each RUN is a run directory (trace.csv or run.lcmlog, optional summary.json), a trace.csv or
an LCM log, optionally prefixed by LABEL= . Without a label, summary.json's controller (or
estimator, with --by estimator) names the run, else the directory. Times, feature names and
units, and the eq 2 limits follow tools/plot_run.py; names and units are the runs' common ones.

usage: python3 tools/plot_compare.py [--out DIR] [--by controller|estimator] [--title T]
                                     [--phase servo|init|all] RUN [RUN ...]
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plot_run as pr  # noqa: E402

plt = pr.plt
np = pr.np


def load(spec, by, phase, lcmtypes):
    label, _, path = spec.rpartition("=") if "=" in spec else ("", "", spec)
    summary = pr.read_summary(path)
    label = label or summary.get(by) or pr.locate(path).parent.name
    return label, pr.read_run(path, lcmtypes).select(phase), summary


def common_features(runs):
    """The runs' feature names and units: those of the first run that has them, when every
    run has the same h and no run names its features otherwise; else y0..y{h-1}."""
    hs = {run.h for _, run, _ in runs}
    h = max(hs)
    if len(hs) > 1:
        print(f"plot_compare: the runs have different numbers of features {sorted(hs)}; "
              f"using y0..y{h - 1}", file=sys.stderr)
        return pr.generic_features(h)
    known = [fs for fs in (pr.features_of(s, run.h) for _, run, s in runs) if pr.named(fs)]
    if any(fs != known[0] for fs in known):
        print(f"plot_compare: the runs name their features differently; using y0..y{h - 1}",
              file=sys.stderr)
        return pr.generic_features(h)
    return known[0] if known else pr.generic_features(h)


def plot_error_norms(runs, title, features):
    fig, ax = plt.subplots(figsize=pr.SIZE)
    thresholds = set()
    for label, run, summary in runs:
        norm = np.linalg.norm(run.dy, axis=1)
        ax.semilogy(run.t, np.maximum(norm, 1e-12), label=label)
        if summary.get("threshold"):
            thresholds.add(summary["threshold"])
    for th in sorted(thresholds):
        ax.axhline(th, color="r", ls="--", lw=0.8, label=f"threshold {th:g}")
    pr.mark_servo_start(ax, [run for _, run, _ in runs])
    ax.set(xlabel=pr.TIME_LABEL, ylabel=pr.norm_label(features))
    pr.finish(ax, f"{title}: error norm", grid_which="both")
    return fig


def plot_velocities(runs, title):
    fig, axes = plt.subplots(len(runs), 1, figsize=(pr.SIZE[0], max(pr.SIZE[1], 2.5 * len(runs))),
                             sharex=True, squeeze=False)
    for row, (label, run, summary) in enumerate(runs):
        ax = axes[row, 0]
        pr.draw_velocity(ax, run, pr.velocity_limits(summary))
        ax.set_ylabel(f"{label}\n(m/s)")
        ax.legend(fontsize="small", loc="upper right")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(f"{title}: velocity inputs")
    axes[-1, 0].set_xlabel(pr.TIME_LABEL)
    fig.tight_layout()
    return fig


def plot_flows(runs, title, features):
    h = len(features)
    fig, axes = plt.subplots(len(runs), h, figsize=(4 * h + 2, max(pr.SIZE[1], 2.5 * len(runs))),
                             sharex=True, squeeze=False)
    for row, (label, run, _) in enumerate(runs):
        for j, f in enumerate(features):
            ax = axes[row, j]
            if j >= run.h:
                ax.axis("off")
                continue
            pr.draw_flow(ax, run, j, f)
            rms = np.sqrt(np.nanmean((run.m[:, j] - run.ydot[:, j]) ** 2))
            ax.set_title(f"{label}: {pr.tex(f)} (RMS {rms:.3g} {pr.rate_text(f.unit)})",
                         fontsize="small")
            ax.legend(fontsize="x-small", loc="upper right")
            ax.grid(alpha=0.3)
    for j in range(h):
        axes[-1, j].set_xlabel(pr.TIME_LABEL)
    fig.suptitle(f"{title}: measured flow against m(t)")
    fig.tight_layout()
    return fig


def make_figures(argv=None):
    """What main() draws for ARGV, unsaved: ({file name: Figure}, output directory)."""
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
    features = common_features(runs)
    return {"error_norm_compare.png": plot_error_norms(runs, a.title, features),
            "velocity_compare.png": plot_velocities(runs, a.title),
            "flow_compare.png": plot_flows(runs, a.title, features)}, a.out


def main(argv=None):
    for p in pr.save_all(*make_figures(argv)):
        print(p)


if __name__ == "__main__":
    main()
