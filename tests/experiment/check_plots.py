#!/usr/bin/env python3
"""Runs tools/plot_run.py or tools/plot_compare.py and checks that every PNG it names is a
valid PNG of a sensible size whose pixels are not all alike (not blank).

usage: check_plots.py EXPECTED_COUNT TOOL ARGS...
       check_plots.py --self-test PLOT_RUN_PY DIR   (the checks reject bad input)
"""

import os

import struct
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot  # noqa: E402
import numpy as np  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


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
    print("check_plots: ok")


if __name__ == "__main__":
    main(sys.argv)
