#!/usr/bin/env python3
"""Runs tools/log-summary.py on the --faults log of write_sample_log and checks its counts."""

import subprocess
import sys

tool, log = sys.argv[1], sys.argv[2]
out = subprocess.run([sys.executable, tool, log], check=True, capture_output=True,
                     text=True).stdout
rows = {line.split()[0]: line.split() for line in out.splitlines()[1:]}
want = {
    # channel: type, events, sources, seq gaps, undecodable
    "FEATURE_POINTS": ("feature_points_t", "3", "1", "1", "0"),
    "COMMAND": ("?", "2", "0", "0", "2"),
    "STATUS": ("status_t", "4", "2", "0", "0"),  # two processes' seqs interleave: no loss
}
for channel, (typ, events, sources, gaps, bad) in want.items():
    r = rows.get(channel)
    if r is None or (r[1], r[2], r[4], r[5], r[6]) != (typ, events, sources, gaps, bad):
        raise SystemExit(f"check_log_summary: {channel}: got {r}, want {typ} {events} events, "
                         f"{sources} sources, {gaps} gaps, {bad} undecodable\n{out}")
if set(rows) != set(want):
    raise SystemExit(f"check_log_summary: channels {sorted(rows)}\n{out}")
print(out, end="")
