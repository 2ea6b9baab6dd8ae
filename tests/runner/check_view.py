#!/usr/bin/env python3
"""deformservo run --view under an X server (Xvfb): the screenshots of its windows show the run.

usage: check_view.py DEFORMSERVO EXPERIMENT OUT_DIR [--multiprocess] [--camera-image] [--set K=V]...

Checks the camera window's screenshot (the camera's size; red crosses on the tracked markers,
green circles on the targets; with --camera-image, the camera's frame under them, not a black
one) and the plot's (a curve of log10 ||dy||), and that --view without $DISPLAY is refused
(exit 2).
"""
import os
import subprocess
import sys

from PIL import Image


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def count(img, test):
    return sum(1 for p in img.getdata() if test(p))


def main():
    exe, experiment, out = sys.argv[1], sys.argv[2], sys.argv[3]
    rest = sys.argv[4:]
    camera_image = "--camera-image" in rest
    rest = [a for a in rest if a != "--camera-image"]
    stem = os.path.join(out, "view")
    os.makedirs(out, exist_ok=True)
    r = subprocess.run([exe, "run", experiment, "--out", os.path.join(out, "run"), "--force",
                        "--quiet", "--view-screenshot", stem, *rest], timeout=600)
    if r.returncode not in (0, 1):  # a short run need not converge
        fail(f"deformservo run --view exited with {r.returncode}")
    cam = Image.open(stem + ".png").convert("RGB")
    plot = Image.open(stem + "_plot.png").convert("RGB")
    if cam.size != (640, 480):
        fail(f"the camera window is {cam.size}, the camera's image 640 x 480")
    red = count(cam, lambda p: p[0] > 180 and p[1] < 80 and p[2] < 80)
    green = count(cam, lambda p: p[1] > 180 and p[0] < 80 and p[2] < 80)
    if red < 20 or green < 20:
        fail(f"the camera window has {red} red and {green} green pixels (markers, targets)")
    lit = count(cam, lambda p: 20 < p[0] == p[1] == p[2])
    if camera_image and lit < cam.size[0] * cam.size[1] // 4:
        fail(f"the camera window shows no camera frame ({lit} grey pixels)")
    blue = count(plot, lambda p: p[2] > 150 and p[0] < 100 and p[1] < 100)
    if blue < 50:
        fail(f"the plot window has {blue} pixels of its curve")
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    r = subprocess.run([exe, "run", experiment, "--view", "--out", os.path.join(out, "none")],
                       env=env, capture_output=True, text=True, timeout=60)
    if r.returncode != 2 or "$DISPLAY" not in r.stderr:
        fail(f"--view without $DISPLAY: exit {r.returncode}, {r.stderr!r}")
    print(f"view: camera window {cam.size} with {red} red and {green} green pixels, {lit} grey; "
          f"plot curve {blue} pixels; refused without a display")


if __name__ == "__main__":
    main()
