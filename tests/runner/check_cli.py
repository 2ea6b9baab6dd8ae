#!/usr/bin/env python3
"""Runs `deformservo` and checks its exit status, its output and the files of the run.

usage: check_cli.py DEFORMSERVO EXIT_CODE [--stderr TEXT]... [--stdout TEXT]...
                    [--files DIR NAME...] [--converged DIR] -- ARGS...
"""
import json
import os
import subprocess
import sys


def main(argv):
    exe, want = argv[0], int(argv[1])
    rest = argv[2:]
    sep = rest.index("--")
    checks, args = rest[:sep], rest[sep + 1:]
    proc = subprocess.run([exe] + args, capture_output=True, text=True, timeout=1800)
    print(proc.stdout)
    print(proc.stderr, file=sys.stderr)
    ok = True
    if proc.returncode != want:
        print(f"FAIL: exit status {proc.returncode}, expected {want}")
        ok = False
    i = 0
    while i < len(checks):
        what = checks[i]
        if what in ("--stderr", "--stdout"):
            text = checks[i + 1]
            stream = proc.stderr if what == "--stderr" else proc.stdout
            if text not in stream:
                print(f"FAIL: {what[2:]} does not contain {text!r}")
                ok = False
            i += 2
        elif what == "--files":
            d = checks[i + 1]
            j = i + 2
            while j < len(checks) and not checks[j].startswith("--"):
                p = os.path.join(d, checks[j])
                if not os.path.isfile(p) or os.path.getsize(p) == 0:
                    print(f"FAIL: {p} is missing or empty")
                    ok = False
                j += 1
            i = j
        elif what == "--converged":
            with open(os.path.join(checks[i + 1], "summary.json")) as f:
                s = json.load(f)
            if s["converged"] is not True or s["final_error_norm"] >= s["threshold"]:
                print(f"FAIL: {checks[i + 1]} did not converge: {s['final_error_norm']}")
                ok = False
            i += 2
        else:
            print(f"FAIL: unknown check {what}")
            return 2
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
