#!/usr/bin/env python3
"""Ctrl-C (SIGINT) or SIGTERM to an embedded `deformservo run`: it stops within a second of
the signal, exits 130, and leaves run.lcmlog and trace.csv whole up to the tick it stopped at
(every log event decodes, every trace row has every column, the stopped tick is the summary's
final measurement).

usage: check_interrupt.py DEFORMSERVO EXPERIMENT OUT_DIR SIGINT|SIGTERM [--set K=V]...
"""
import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import lcm_types  # noqa: E402


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def main():
    exe, experiment, out, sig = sys.argv[1:5]
    lcm, ds = lcm_types.import_lcm()
    run = subprocess.Popen([exe, "run", experiment, "--out", out, "--force", *sys.argv[5:]],
                           stderr=subprocess.PIPE, text=True)
    lines = []
    try:
        for line in run.stderr:  # a line per tenth: the servo phase has begun
            lines.append(line)
            if " servo  |dy| = " in line:
                break
        t0 = time.monotonic()
        run.send_signal(getattr(signal, sig))
        rest = run.stderr.read()
        code = run.wait(timeout=30)
        stopped = time.monotonic() - t0
    finally:
        if run.poll() is None:
            run.kill()
    if code != 130 or "stopped by" not in rest:
        fail(f"exit {code} after {sig}: {''.join(lines[-3:])}{rest}")
    if stopped > 1.0:
        fail(f"{stopped:.2f} s from {sig} to the exit")
    types = {t._get_packed_fingerprint(): t for t in
             (getattr(ds, n) for n in dir(ds) if n.endswith("_t") and n != "header_t")}
    events, ticks = 0, set()
    for ev in lcm.EventLog(os.path.join(out, "run.lcmlog"), "r"):
        t = types.get(ev.data[:8])
        if t is None:
            fail(f"an event on {ev.channel} of no known type")
        m = t.decode(ev.data)
        events += 1
        if ev.channel == "DEFORMATION":
            ticks.add(m.tick)
    with open(os.path.join(out, "trace.csv"), newline="") as f:
        rows = list(csv.reader(f))
    if len(rows) < 100 or any(len(r) != len(rows[0]) for r in rows):
        fail(f"trace.csv: {len(rows)} rows, not all of {len(rows[0])} columns")
    # The stopped tick has its command in the log: a trace row, and the final measurement too.
    if len(rows) - 1 != len(ticks):
        fail(f"trace.csv has {len(rows) - 1} ticks, the log {len(ticks)}")
    print(f"{sig}: exit 130 after {stopped:.2f} s; log of {events} events ({len(ticks)} ticks) "
          f"and trace of {len(rows) - 1} rows whole")


if __name__ == "__main__":
    main()
