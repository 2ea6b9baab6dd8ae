#!/usr/bin/env python3
"""Summarises an LCM log of a deformservo run: per channel the type (by fingerprint), the
number of events, the rate, the publishers (header.source), the gaps in header.seq (lost
messages, counted per publisher: STATUS has one per process) and the events that do not
decode. LCM's own LCM_SELF_TEST is left out.

usage: tools/log-summary.py run.lcmlog    (lcm and the types: tools/lcm_types.py)
"""

import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import lcm_types  # noqa: E402

try:
    lcm, ds = lcm_types.import_lcm()
except ImportError as e:
    sys.exit(f"log-summary: {e}")

TYPES = [getattr(ds, name) for name in dir(ds) if name.endswith("_t") and name != "header_t"]
BY_FINGERPRINT = {t._get_packed_fingerprint(): t for t in TYPES}


def summarise(path):
    stats = defaultdict(lambda: {"type": "?", "n": 0, "bad": 0, "lost": 0, "t0": None,
                                 "t1": None, "seq": {}})
    for ev in lcm.EventLog(path, "r"):
        if ev.channel == "LCM_SELF_TEST":  # LCM's udpm self-test, not a deformservo message
            continue
        s = stats[ev.channel]
        s["n"] += 1
        s["t0"] = ev.timestamp if s["t0"] is None else s["t0"]
        s["t1"] = ev.timestamp
        t = BY_FINGERPRINT.get(ev.data[:8])
        if t is None:
            s["bad"] += 1
            continue
        try:
            msg = t.decode(ev.data)
        except Exception:  # truncated or inconsistent: counted, as the C++ bus does
            s["bad"] += 1
            continue
        s["type"] = t.__name__
        last = s["seq"].get(msg.header.source)
        if last is not None and msg.header.seq > last + 1:
            s["lost"] += msg.header.seq - last - 1
        s["seq"][msg.header.source] = msg.header.seq
    return stats


def main(argv):
    if len(argv) != 2:
        raise SystemExit(__doc__)
    stats = summarise(argv[1])
    print(f"{'channel':<16} {'type':<18} {'events':>7} {'rate_hz':>8} {'sources':>7} "
          f"{'seq_gaps':>8} {'undecodable':>11}")
    for channel in sorted(stats):
        s = stats[channel]
        span = (s["t1"] - s["t0"]) / 1e6
        rate = (s["n"] - 1) / span if span > 0 else 0.0
        print(f"{channel:<16} {s['type']:<18} {s['n']:>7} {rate:>8.1f} {len(s['seq']):>7} "
              f"{s['lost']:>8} {s['bad']:>11}")


if __name__ == "__main__":
    main(sys.argv)
