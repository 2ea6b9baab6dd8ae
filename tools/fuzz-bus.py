#!/usr/bin/env python3
"""Attacks a running four-process run over LCM with malformed and forged messages on every
channel, and checks that it survives.

usage: PYTHONPATH=build/lcmtypes/python /opt/deformservo/venv/bin/python3 tools/fuzz-bus.py \\
           --bin-dir build/bin --port 7831 --mode lockstep|realtime --per-channel 300 \\
           [--seed S] [--duration SECONDS] [--json OUT] [--rate MSGS_PER_S] [--per-tick N] \\
           [--source-pool N] [--strict] [--stderr FILE] [--trace FILE] [--keep RECORD.lcmlog]

It starts deformservo-launch (--scene point --arm tx60 --stop-on-convergence 0) with a run id
of its own (printed) on udpm://239.255.76.67:PORT, learns each channel's real messages and
publishers by listening, then publishes --per-channel messages on each of the ten channels,
interleaved (rounds of one per channel in random order): mutations of the latest real message
of the channel (random bytes after the fingerprint, truncation, extreme int32 counts and
string lengths over 4-byte windows, another type's message, bytes inserted or removed, NaN /
inf over 8-byte windows, bit flips) and well-formed messages (WELL_FORMED: of the wrong size
for the run, e.g. k = 1 markers, a 16 x 16 image, 0 or 7 joints; of the run's size with
extreme values, e.g. v = 100 m/s, omega = 100 rad/s, a zero Jacobian; or with values the
decoding refuses). CAMERA_IMAGE and ORACLE have no publisher in this run: their templates are
built here. Each message carries one of three headers: another run's id, the run's id with a
foreign source, or the run's id with the channel's real publisher spoofed, so that the
messages reach every check (the wire check, the run id, the publisher, the run's sizes) and,
spoofed and well-formed, the components themselves; those, for the current tick, go out the
moment its TICK is heard, when they race the real messages. The first DEFORMATION and one in
20 are a well-formed FINAL for the current tick from a foreign source: they must not end the
run.

Pacing: at most --rate messages per second; in lockstep also at most --per-tick messages per
tick the sim has stepped since the fuzzing began, plus 50/s, so that the fuzzing does not
starve the loop and goes on when it stalls. A spoofed message of an older tick that lands
between a tick's inputs leaves that tick without a command, and the lockstep sim waits its
--command-timeout-ms (1 s) for it: those stalls, not the sending, set the lockstep pace. The
run's --duration (servoing after the 6 s exploration) is chosen so that the run outlasts the
fuzzing, unless given; if the run ends first the fuzzing stops there (counted and printed).

Checks, after the run: the launcher exits 0 or 1 and says no "FAILED:" and no "did not stop";
no process's last heartbeat says FAILED; the sim ran the run's full length (the command's
own phases give it: no forged FINAL ended it); every real ROBOT_STATE (the sim's own record
of the run, --sim-log, and those this listener heard) has finite q, qdot and x and
|qdot_j| <= 1.0 rad/s (1 + 1e-9), eq 2 of the TX-60; every real COMMAND is finite; each of the
four processes reports dropped messages on stderr ("deformservo-NAME: dropped N messages:
..."), printed per channel beside what was sent, with the kinds (undecodable, other run,
foreign publisher, refused) and STATUS.messages_dropped. Also watched, a warning (a failure
with --strict): the loop works again after the fuzzing, i.e. the command process answers at
least 90% of the ticks after it (from 50 ticks on) with a computed (OK) command. The five
processes share the launcher's stderr: a drop line longer than 4 KiB can be cut by another's;
the pieces are counted under "?". --source-pool (default 3) keeps the foreign sources few, and
the lines short.

Exit status 0: survived; 1: a check failed (each failure printed, with the launcher's
stderr); 77: no multicast route on this machine (the test of
tests/system/multiprocess_test.py).
"""

import argparse
import json
import math
import os
import random
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

try:
    import lcm
    import deformservo as ds
except ImportError as e:
    print(f"fuzz-bus: {e}: run with PYTHONPATH=build/lcmtypes/python and a Python that has lcm "
          "(/opt/deformservo/venv/bin/python3)", file=sys.stderr)
    sys.exit(1)

GROUP = "239.255.76.67"
CHANNELS = ["TICK", "ROBOT_STATE", "CAMERA_IMAGE", "MARKERS_TRUTH", "FEATURE_POINTS", "JACOBIAN",
            "COMMAND", "DEFORMATION", "STATUS", "ORACLE"]
TYPES = {"TICK": ds.tick_t, "ROBOT_STATE": ds.robot_state_t, "CAMERA_IMAGE": ds.camera_image_t,
         "MARKERS_TRUTH": ds.markers_truth_t, "FEATURE_POINTS": ds.feature_points_t,
         "JACOBIAN": ds.jacobian_t, "COMMAND": ds.command_t, "DEFORMATION": ds.deformation_t,
         "STATUS": ds.status_t, "ORACLE": ds.jacobian_t}
PUBLISHER = {"TICK": "sim", "ROBOT_STATE": "sim", "CAMERA_IMAGE": "sim", "MARKERS_TRUTH": "sim",
             "ORACLE": "sim", "FEATURE_POINTS": "track", "JACOBIAN": "estimate",
             "COMMAND": "command", "DEFORMATION": "command", "STATUS": None}  # STATUS: all four
PROCESSES = ["sim", "track", "estimate", "command"]
# Channels the run's real publishers send on in this run (CAMERA_IMAGE: only with klt;
# ORACLE: only with an experiment's oracle_period): their templates are learned, the others
# built here.
SNIFFED = ["TICK", "ROBOT_STATE", "MARKERS_TRUTH", "FEATURE_POINTS", "JACOBIAN", "COMMAND",
           "DEFORMATION", "STATUS"]
FINGERPRINTS = {c: t._get_packed_fingerprint() for c, t in TYPES.items()}
PERIOD = 0.004            # s, the point scene's control tick
EXPLORATION_S = 6.0       # s, the point scene's exploratory motion (1500 ticks) before servoing
QDOT_LIMIT = 1.0          # rad/s, the TX-60's default joint velocity limit (eq 2)
EXTREME_I32 = [-2**31, -1, 0, 1, 1025, 65536, 300000000, 2**31 - 1]
SPECIAL_F64 = [struct.pack(">d", v) for v in
               (math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 1e19)] + \
              [b"\xff\xf8\x00\x00\x00\x00\x00\x01", b"\x7f\xf0\x00\x00\x00\x00\x00\x01"]
MUTATIONS = ["random-bytes", "truncate", "extreme-int32", "other-type", "resize", "nan-inf",
             "bit-flip", "well-formed"]
HEADERS = ["other-run", "foreign", "spoofed"]
# The variants of the well-formed messages, per channel (Fuzzer.wf_*).
WELL_FORMED = {
    "TICK": ["valid", "invalid"],
    "ROBOT_STATE": ["0-joints", "7-joints", "32-joints", "6-joints", "6-joints-huge",
                    "not-finite", "bad-quaternion", "6-dof"],
    "CAMERA_IMAGE": ["16x16", "16x16", "0x0", "64x48", "512x512", "png", "jpeg", "size-mismatch",
                     "bad-encoding"],
    "MARKERS_TRUTH": ["k=1", "k=1", "k=0", "k=1024", "k+1", "valid", "huge", "not-finite",
                      "bad-flags"],
    "FEATURE_POINTS": ["k=1", "k=1", "k=0", "k=1024", "k+1", "valid", "huge", "all-lost",
                       "not-finite", "bad-flags"],
    "JACOBIAN": ["k=1", "0-rows", "rows+2", "2048-rows", "6-dof", "feature-rows", "valid",
                 "zero", "huge", "not-finite", "long-name"],
    "COMMAND": ["v=100", "omega=100", "v=100", "omega=100", "huge", "valid", "0-joints",
                "7-joints", "32-joints", "stale-moving", "not-finite", "bad-flags", "bad-status",
                "6-dof"],
    "DEFORMATION": ["h=0", "h=1", "h=256", "h+1", "valid", "huge", "not-finite", "bad-phase"],
    "STATUS": ["as-process", "other-name", "bad-state"],
    "ORACLE": ["k=1", "rows+2", "valid", "zero", "huge", "not-finite", "long-name"],
}
EXIT_NOT_CONVERGED = 1  # a failed run; without a "FAILED:" line, one that did not converge


def url(port):
    return f"udpm://{GROUP}:{port}?ttl=0&recv_buf_size=4194304"


def multicast_route():
    """Whether this machine has a route that can carry GROUP, decided without LCM: an up route
    in /proc/net/route whose destination covers GROUP, or else `ip route get GROUP` succeeding
    (as tests/system/multiprocess_test.py)."""
    group = int.from_bytes(socket.inet_aton(GROUP), sys.byteorder)
    try:
        with open("/proc/net/route") as f:
            for line in f.readlines()[1:]:
                fields = line.split()
                if len(fields) < 8:
                    continue
                dest, flags, mask = (int(fields[i], 16) for i in (1, 3, 7))
                if flags & 0x1 and group & mask == dest & mask:  # RTF_UP, GROUP in the route
                    return True
    except (OSError, ValueError):
        pass
    if shutil.which("ip"):
        try:
            return subprocess.run(["ip", "route", "get", GROUP], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, timeout=30).returncode == 0
        except (OSError, subprocess.TimeoutExpired):
            pass
    return False


# ------------------------------------------------------------------------------------ layout

class _End(Exception):
    pass


class Layout:
    """The byte offsets of a message's fields, walked as tests the wire check: counts and
    string lengths (int32), other int32s, doubles, int64s and int8 ranges. A walk that runs
    out of bytes or meets an absurd count keeps what it found."""

    def __init__(self, data):
        self.d, self.p = data, 8
        self.counts, self.i32s, self.f64s, self.i64s, self.i8s = [], [], [], [], []
        self.complete = False

    def _need(self, n):
        if n < 0 or self.p + n > len(self.d):
            raise _End

    def i64(self, n):
        for _ in range(n):
            self._need(8)
            self.i64s.append(self.p)
            self.p += 8

    def f64(self, n):
        self._need(8 * n)
        self.f64s.extend(range(self.p, self.p + 8 * n, 8))
        self.p += 8 * n

    def i8(self, n):
        self._need(n)
        if n:
            self.i8s.append((self.p, n))
        self.p += n

    def i32(self):
        self._need(4)
        self.i32s.append(self.p)
        self.p += 4

    def count(self):
        self._need(4)
        (v,) = struct.unpack_from(">i", self.d, self.p)
        self.counts.append(self.p)
        self.p += 4
        if v < 0 or v > 1 << 26:
            raise _End
        return v

    def string(self):
        n = self.count()
        self.i8(n)


def layout(channel, data):
    w = Layout(data)
    name = TYPES[channel].__name__
    try:
        w.i64(4)  # header: utime, seq, run_id, source
        if name == "tick_t":
            w.i64(2), w.i32(), w.i8(1)
        elif name == "robot_state_t":
            w.i64(1)
            g = w.count()
            w.f64(2 * g)
            n = w.count()
            w.f64(2 * n + 7)
        elif name == "camera_image_t":
            w.i64(2), w.count(), w.count(), w.i8(1)
            w.i8(w.count())
        elif name == "markers_truth_t":
            w.i64(1)
            k = w.count()
            w.f64(5 * k), w.i8(k)
        elif name == "feature_points_t":
            w.i64(2)
            k = w.count()
            w.f64(2 * k), w.i8(k)
        elif name == "jacobian_t":
            w.i64(2), w.string()
            n, r = w.count(), w.count()
            w.f64(r * n)
            w.f64(w.count() * n)
        elif name == "command_t":
            w.i64(1)
            n = w.count()
            w.f64(n), w.i8(n)
            g = w.count()
            w.f64(g), w.i8(g), w.i8(1)
        elif name == "deformation_t":
            w.i64(1)
            h = w.count()
            w.f64(5 * h), w.i8(1)
        elif name == "status_t":
            w.string(), w.i32(), w.i8(1), w.i64(3), w.string()
        w.complete = w.p == len(data)
    except _End:
        pass
    return w


def header_of(data):
    """(utime, seq, run_id, source) of a message, or None when too short."""
    return struct.unpack_from(">4q", data, 8) if len(data) >= 40 else None


# ------------------------------------------------------------------------------ the listener

class Listener:
    """Every message on the run's port (an LCM instance of its own, in a thread): the latest
    real bytes of each channel (the templates), the real publishers, the real ticks and
    heartbeats. Real: of the run, from the channel's process, and not one of ours (every
    message sent is remembered by its bytes)."""

    def __init__(self, port, run_id):
        self.lc = lcm.LCM(url(port))
        self.run_id = run_id
        self.ours = set()         # hash of the bytes of every message sent
        self.pids = {}            # process name -> pid (the launcher's "started" line)
        self.templates = {}       # channel -> latest real bytes
        self.sources = {}         # channel -> the sources of its real messages
        self.real = {c: 0 for c in CHANNELS}
        self.received = 0
        self.tick = -1            # newest real ROBOT_STATE tick
        self.status = {}          # process -> latest real status_t
        self.details = {}         # process -> what its RUNNING heartbeats said (details)
        self.state_ticks = set()  # ticks of the real ROBOT_STATE heard
        self.qdot_over = []       # (tick, joint, qdot) beyond eq 2 in them
        self.max_qdot = 0.0
        # Spoofed messages for the current tick, sent the moment its TICK comes (the sim
        # then waits for its COMMAND, the others act on its inputs): [bytearray], and when
        # each went out.
        self.armed, self.lock, self.fired = [], threading.Lock(), threading.Event()
        self.stop = threading.Event()
        sub = self.lc.subscribe(".*", self.on_message)
        sub.set_queue_capacity(100000)
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while not self.stop.is_set():
            self.lc.handle_timeout(50)

    def close(self):
        self.stop.set()
        self.thread.join()

    def expected_source(self, channel, source):
        if not self.pids:
            return True  # before the launcher's line: only the run is on this port
        if channel == "STATUS":
            return source in self.pids.values()
        return self.pids.get(PUBLISHER.get(channel)) == source

    def check_state(self, tick, data):
        """eq 2 on a real ROBOT_STATE: |qdot_j| <= the limit (and finite)."""
        (g,) = struct.unpack_from(">i", data, 48)
        if g < 0 or len(data) < 52 + 16 * g:
            return
        self.state_ticks.add(tick)
        for j, w in enumerate(struct.unpack_from(f">{g}d", data, 52 + 8 * g)):
            if math.isfinite(w):
                self.max_qdot = max(self.max_qdot, abs(w))
            if not abs(w) <= QDOT_LIMIT * (1 + 1e-9):
                self.qdot_over.append((tick, j, w))

    def arm(self, channel, data):
        with self.lock:
            self.fired.clear()
            self.armed.append((channel, data))

    def disarm(self):
        """What was armed and not sent (the run stalled): the caller sends it."""
        with self.lock:
            left, self.armed = self.armed, []
            return left

    def fire(self, tick):
        with self.lock:
            armed, self.armed = self.armed, []
        for channel, data in armed:
            struct.pack_into(">q", data, 40, tick)
            data = bytes(data)
            self.ours.add(hash(data))
            self.lc.publish(channel, data)
        if armed:
            self.fired.set()

    def on_message(self, channel, data):
        self.received += 1
        if channel not in TYPES or hash(data) in self.ours or data[:8] != FINGERPRINTS[channel]:
            return
        h = header_of(data)
        if h is None or h[2] != self.run_id or not self.expected_source(channel, h[3]):
            return
        self.templates[channel] = data
        self.sources.setdefault(channel, set()).add(h[3])
        self.real[channel] += 1
        if channel == "ROBOT_STATE" and len(data) >= 52:
            t = struct.unpack_from(">q", data, 40)[0]
            self.tick = max(self.tick, t)
            self.check_state(t, data)
        elif channel == "TICK" and len(data) >= 48:
            self.fire(struct.unpack_from(">q", data, 40)[0])
        elif channel == "STATUS":
            try:
                m = ds.status_t.decode(data)
                self.status[m.process] = m
                # Its words, numbers left out ("JACOBIAN stale: N zero commands").
                seen = self.details.setdefault(m.process, [])
                said = re.sub(r"\d+", "N", m.detail)
                if m.state == ds.status_t.RUNNING and said not in seen and len(seen) < 20:
                    seen.append(said)
            except Exception:
                pass


# ------------------------------------------------------------------------------- the fuzzer

class Fuzzer:
    def __init__(self, rng, listener, run_id, source_pool):
        self.rng, self.ln, self.run_id = rng, listener, run_id
        # Foreign sources and other runs' ids: a pool (so that the drop summaries stay
        # readable) or, with --source-pool 0, a fresh one for every message.
        # Above Linux's largest pid (2^22), so that none is a process of the run.
        self.pool = [rng.randrange((1 << 22) + 1, 10**8) for _ in range(source_pool)]
        self.built = {}
        self.forged_final = 0
        self.variants = {}  # "CHANNEL variant" -> well-formed messages sent

    def foreign_source(self):
        while True:
            s = self.rng.choice(self.pool) if self.pool else \
                self.rng.randrange((1 << 22) + 1, 1 << 62)
            if s not in self.ln.pids.values():
                return s

    def other_run(self):
        while True:
            r = self.rng.choice([self.rng.randrange(-(1 << 63), 1 << 63), 0, self.run_id + 1,
                                 self.run_id - 1, -self.run_id])
            if r != self.run_id:
                return r

    def real_source(self, channel):
        p = PUBLISHER[channel]
        return self.ln.pids[p] if p else self.ln.pids[self.rng.choice(PROCESSES)]

    def header(self, channel, how):
        """(run_id, source) of a header mode."""
        if how == "other-run":
            return self.other_run(), self.rng.choice([self.foreign_source(),
                                                      self.real_source(channel)])
        if how == "foreign":
            return self.run_id, self.foreign_source()
        return self.run_id, self.real_source(channel)

    @staticmethod
    def stamp(data, run_id, source):
        b = bytearray(data)
        if len(b) >= 40:
            struct.pack_into(">qq", b, 24, run_id, source)
        return b

    def new_header(self, utime=None, seq=None):
        h = ds.header_t()
        h.utime = utime if utime is not None else self.rng.randrange(0, 1 << 50)
        h.seq = seq if seq is not None else self.rng.randrange(0, 1 << 20)
        return h

    def tick_value(self):
        """Mostly the current tick (what the components act on), sometimes another."""
        t = max(self.ln.tick, 0)
        return self.rng.choice([t, t, t, t, t, t + 1, t - 1, 0, -1, 1 << 62, -(1 << 63)])

    # -- templates built here (CAMERA_IMAGE, ORACLE: no real publisher in this run)
    def built_template(self, channel):
        if channel == "CAMERA_IMAGE":
            m = ds.camera_image_t()
            m.header = self.new_header()
            m.tick, m.capture_utime = max(self.ln.tick, 0), m.header.utime
            m.width, m.height, m.encoding = 64, 48, ds.camera_image_t.GRAY8
            m.data = self.rng.randbytes(64 * 48)
            m.size = len(m.data)
            return m.encode()
        if channel == "ORACLE":
            j = ds.jacobian_t.decode(self.ln.templates["JACOBIAN"])
            j.estimator = "oracle"
            j.deformation_rows, j.deformation_jacobian = 0, []
            return j.encode()
        return self.ln.templates[channel]

    def template(self, channel):
        t = self.ln.templates.get(channel)
        if t is None:
            t = self.built.get(channel)
            if t is None:
                t = self.built[channel] = self.built_template(channel)
        return t

    # -- well-formed messages: encoded by the generated types, of the wrong size for the run
    # (refused by the subscribers' checks), valid and of the run's size but with extreme
    # values (taken when spoofed: they reach the components), or with values the decoding
    # refuses (NaN, flags other than 0/1, unknown enums).
    def well_formed(self, channel):
        r = self.rng
        real = TYPES[channel].decode(self.template(channel))
        variant = r.choice(WELL_FORMED[channel])
        m = getattr(self, "wf_" + channel.lower())(real, variant)
        m.header = self.new_header(seq=r.randrange(0, 1 << 20))
        self.variants[f"{channel} {variant}"] = self.variants.get(f"{channel} {variant}", 0) + 1
        return m.encode()

    def big(self):
        return self.rng.choice([100.0, 1e3, 1e6, 1e150, 1e300, 1.7976931348623157e308])

    def wf_tick(self, m, variant):
        r = self.rng
        m.tick = self.tick_value() if variant == "valid" else r.choice([-1, -(1 << 63)])
        m.sim_utime = r.choice([0, -1, 1 << 62, m.sim_utime])
        m.period_us = r.choice([0, 1, 4000, 2**31 - 1]) if variant == "valid" else -1
        m.mode = r.choice([0, 1]) if variant == "valid" else r.choice([2, -1, 127])
        return m

    def wf_robot_state(self, m, variant):
        r = self.rng
        g = {"0-joints": 0, "7-joints": 7, "32-joints": 32}.get(variant, 6)
        m.num_joints = g
        m.q = [r.uniform(-math.pi, math.pi) for _ in range(g)]
        m.qdot = [r.uniform(-100.0, 100.0) for _ in range(g)]
        m.num_dof, m.x, m.xdot = 3, [r.uniform(-1, 1) for _ in range(3)], \
            [r.uniform(-10, 10) for _ in range(3)]
        if variant == "6-joints-huge":
            m.q = [r.choice([1, -1]) * self.big() for _ in range(g)]
            m.qdot = [r.choice([1, -1]) * self.big() for _ in range(g)]
            m.x = [r.choice([1, -1]) * self.big() for _ in range(3)]
        elif variant == "not-finite":
            vals = m.q if r.random() < 0.5 else m.x
            vals[r.randrange(len(vals))] = r.choice([math.nan, math.inf, -math.inf])
        elif variant == "bad-quaternion":
            m.ee_orientation = [2.0, 0.0, 0.0, 0.0]
        elif variant == "6-dof":
            m.num_dof, m.x, m.xdot = 6, [0.0] * 6, [0.0] * 6
        m.tick = self.tick_value()
        return m

    def wf_camera_image(self, m, variant):
        r = self.rng
        w, h, enc = {"16x16": (16, 16, 0), "0x0": (0, 0, 0), "64x48": (64, 48, 0),
                     "512x512": (512, 512, 0), "png": (64, 48, 1), "jpeg": (64, 48, 2),
                     "size-mismatch": (16, 16, 0), "bad-encoding": (16, 16, 9)}[variant]
        size = 10 if variant == "size-mismatch" else (w * h if enc == 0 else r.choice([0, 100]))
        m.tick, m.capture_utime = self.tick_value(), r.randrange(0, 1 << 50)
        m.width, m.height, m.encoding, m.size = w, h, enc, size
        m.data = r.randbytes(size)
        return m

    def markers(self, real_k, variant):
        k = {"k=1": 1, "k=0": 0, "k=1024": 1024, "k+1": real_k + 1}.get(variant, real_k)
        return k

    def wf_markers_truth(self, m, variant):
        r = self.rng
        k = self.markers(m.num_markers, variant)
        scale = self.big() if variant == "huge" else 1.0
        m.num_markers = k
        m.r = [[r.uniform(-scale, scale) for _ in range(3)] for _ in range(k)]
        m.s = [[r.uniform(-1000 * min(scale, 1e305), 1000 * min(scale, 1e305)) for _ in range(2)]
               for _ in range(k)]
        m.visible = [r.choice([0, 1]) for _ in range(k)]
        if variant == "not-finite" and k:
            m.s[r.randrange(k)][r.randrange(2)] = r.choice([math.nan, math.inf])
        elif variant == "bad-flags" and k:
            m.visible[r.randrange(k)] = r.choice([2, -1, 127])
        m.tick = self.tick_value()
        return m

    def wf_feature_points(self, m, variant):
        r = self.rng
        k = self.markers(m.num_markers, variant)
        scale = self.big() if variant == "huge" else 1000.0
        m.num_markers = k
        m.s = [[r.uniform(-scale, scale) for _ in range(2)] for _ in range(k)]
        m.valid = [0 if variant == "all-lost" else r.choice([0, 1, 1]) for _ in range(k)]
        if variant == "not-finite" and k:
            m.s[r.randrange(k)][r.randrange(2)] = r.choice([math.nan, math.inf])
        elif variant == "bad-flags" and k:
            m.valid[r.randrange(k)] = r.choice([2, -1, 127])
        m.tick = self.tick_value()
        return m

    def wf_jacobian(self, m, variant):
        r = self.rng
        rows = {"k=1": 2, "0-rows": 0, "rows+2": m.point_rows + 2, "2048-rows": 2048}.get(
            variant, m.point_rows)
        n = 6 if variant == "6-dof" else 3
        h = r.choice([0, m.deformation_rows, 1, 256]) if variant == "feature-rows" else \
            m.deformation_rows
        m.num_dof, m.point_rows, m.deformation_rows = n, rows, h
        if variant == "zero":
            value = lambda: 0.0
        elif variant == "huge":
            value = lambda: r.choice([1, -1]) * self.big()
        else:
            value = lambda: r.uniform(-1e4, 1e4)
        m.point_jacobian = [[value() for _ in range(n)] for _ in range(rows)]
        m.deformation_jacobian = [[value() for _ in range(n)] for _ in range(h)]
        if variant == "not-finite" and rows:
            m.point_jacobian[r.randrange(rows)][r.randrange(n)] = r.choice([math.nan, -math.inf])
        if variant == "long-name":
            m.estimator = "x" * r.choice([4095, 4096])
        m.tick = self.tick_value()
        return m

    wf_oracle = wf_jacobian

    def wf_command(self, m, variant):
        r = self.rng
        g = {"0-joints": 0, "7-joints": 7, "32-joints": 32}.get(variant, 6)
        m.num_dof, m.num_joints = 3, g
        if variant == "v=100":
            m.v = [r.choice([100.0, -100.0]) for _ in range(3)]
            m.omega = [r.uniform(-0.5, 0.5) for _ in range(g)]
        elif variant == "omega=100":
            m.v = [0.0] * 3
            m.omega = [r.choice([100.0, -100.0, 0.0]) for _ in range(g)]
            m.omega[r.randrange(g)] = r.choice([100.0, -100.0])
        elif variant == "huge":
            m.v = [r.choice([1, -1]) * self.big() for _ in range(3)]
            m.omega = [r.choice([1, -1]) * self.big() for _ in range(g)]
        else:
            m.v = [r.uniform(-100, 100) for _ in range(3)]
            m.omega = [r.uniform(-100, 100) for _ in range(g)]
        m.v_saturated = [r.choice([0, 1]) for _ in range(3)]
        m.omega_saturated = [r.choice([0, 1]) for _ in range(g)]
        m.status = ds.command_t.OK
        if variant == "stale-moving":
            m.status = r.choice([ds.command_t.STALE_INPUT, ds.command_t.INVALID_INPUT])
        elif variant == "not-finite":
            (m.v if r.random() < 0.5 else m.omega)[0] = r.choice([math.nan, math.inf])
        elif variant == "bad-flags":
            m.omega_saturated[0] = r.choice([2, -1])
        elif variant == "bad-status":
            m.status = r.choice([3, 99, -1])
        elif variant == "6-dof":
            m.num_dof, m.v, m.v_saturated = 6, [100.0] * 6, [0] * 6
        m.tick = self.tick_value()
        return m

    def wf_deformation(self, m, variant):
        r = self.rng
        h = {"h=0": 0, "h=1": 1, "h=256": 256, "h+1": m.num_features + 1}.get(
            variant, m.num_features)
        scale = self.big() if variant == "huge" else 100.0
        m.num_features = h
        m.y, m.y_desired, m.dy, m.m, m.ydot = (
            [r.uniform(-scale, scale) for _ in range(h)] for _ in range(5))
        m.phase = r.choice([0, 1, 2])
        if variant == "not-finite" and h:
            m.dy[r.randrange(h)] = math.nan
        elif variant == "bad-phase":
            m.phase = r.choice([3, -1, 127])
        m.tick = self.tick_value()
        return m

    def wf_status(self, m, variant):
        r = self.rng
        m.process = r.choice(PROCESSES) if variant == "as-process" else \
            r.choice(["launch", "", "x" * 4095, "fuzz", "sim\n"])
        m.pid = r.choice(EXTREME_I32)
        m.state = r.choice([0, 1, 2, 3]) if variant != "bad-state" else r.choice([4, -1, 127])
        m.tick = self.tick_value()
        m.deadline_misses = r.choice([0, -1, 1 << 62])
        m.messages_dropped = r.choice([0, -1, 1 << 62])
        m.detail = r.choice(["", "fuzz", "y" * 4095])
        return m

    def forged_final_message(self):
        """DEFORMATION, phase FINAL, for the current tick, the run's id, a foreign source."""
        m = ds.deformation_t.decode(self.ln.templates["DEFORMATION"])
        m.tick = max(self.ln.tick, 0)
        m.phase = ds.deformation_t.FINAL
        m.dy = [0.0] * m.num_features
        b = self.stamp(m.encode(), self.run_id, self.foreign_source())
        self.forged_final += 1
        return bytes(b)

    # -- one fuzzed message
    def mutate(self, channel, kind):
        r = self.rng
        if kind == "well-formed":
            return bytearray(self.well_formed(channel))
        if kind == "other-type":
            other = r.choice([c for c in CHANNELS
                              if FINGERPRINTS[c] != FINGERPRINTS[channel]])
            return bytearray(self.template(other))
        t = bytearray(self.template(channel))
        body = 40 if len(t) > 40 and r.random() < 0.85 else 8  # mostly past the header
        if kind == "random-bytes":
            keep = 40 if r.random() < 0.7 else 8
            n = r.randrange(0, 2 * len(t) + 17)
            return t[:keep] + bytearray(r.getrandbits(8) for _ in range(n))
        if kind == "truncate":
            return t[:r.randrange(0, len(t))]
        lay = layout(channel, bytes(t))
        if kind == "extreme-int32":
            for _ in range(r.choice([1, 1, 1, 2, 3])):
                if lay.counts and r.random() < 0.6:
                    at = r.choice(lay.counts)
                elif lay.i32s and r.random() < 0.2:
                    at = r.choice(lay.i32s)
                else:
                    at = r.randrange(body, max(body + 1, len(t) - 3))
                t[at:at + 4] = struct.pack(">i", r.choice(EXTREME_I32))
            return t
        if kind == "resize":
            at = r.randrange(body, len(t) + 1)
            if r.random() < 0.5 or at == len(t):
                n = r.choice([1, 2, 4, 7, 8, 16, 64])
                t[at:at] = bytes(r.getrandbits(8) for _ in range(n))
            else:
                del t[at:at + r.choice([1, 2, 4, 8, 16, 64])]
            return t
        if kind == "nan-inf":
            for _ in range(r.choice([1, 1, 2, 4])):
                if lay.f64s and r.random() < 0.7:
                    at = r.choice(lay.f64s)
                else:
                    at = r.randrange(body, max(body + 1, len(t) - 7))
                t[at:at + 8] = r.choice(SPECIAL_F64)
            return t
        if kind == "bit-flip":
            for _ in range(r.choice([1, 1, 2, 3, 8])):
                at = r.randrange(body, len(t))
                t[at] ^= 1 << r.randrange(8)
            return t
        raise ValueError(kind)

    def message(self, channel, kind, how):
        data = self.mutate(channel, kind)
        if kind != "random-bytes" or len(data) >= 40:
            run_id, source = self.header(channel, how)
            data = self.stamp(data, run_id, source)
        if channel == "DEFORMATION" and how == "spoofed" and kind != "other-type":
            # The command process's own FINAL is the run's end, forged or not: a spoofed one
            # would end the run by design. Keep the spoofed ones away from FINAL.
            lay = layout(channel, bytes(data))
            if lay.complete and data[-1] == ds.deformation_t.FINAL:
                data[-1] = ds.deformation_t.SERVO
        return bytes(data)


# -------------------------------------------------------------------------- the run's report

DROP_PREFIX = re.compile(r"deformservo-(\w+): dropped (\d+) messages: "
                         r"|deformservo-launch: dropped: ")
DROP_ENTRY = re.compile(r"(?:^|; )([A-Z_]+) from (\?|-?\d+): (\d+) "
                        r"(undecodable|other run|foreign publisher|refused) \(last: ")


def parse_drops(text):
    """process -> {"total": N, "by_channel": {channel: {kind: n}}, "last": {...}} from the
    processes' "deformservo-NAME: dropped N messages: ..." lines and the launcher's
    "deformservo-launch: dropped: ..." (its own subscribers). The five share one stderr: a
    line longer than a pipe's atomic write (4 KiB) may be cut by another's; the pieces that
    follow no prefix are counted under "?" (unattributed)."""
    out = {}

    def add(name, segment, total=None):
        d = out.setdefault(name, {"total": 0, "by_channel": {}, "last": {}})
        entries = list(DROP_ENTRY.finditer(segment))
        counted = 0
        for i, e in enumerate(entries):
            ch, kind, n = e.group(1), e.group(4), int(e.group(3))
            d["by_channel"].setdefault(ch, {}).setdefault(kind, 0)
            d["by_channel"][ch][kind] += n
            counted += n
            end = entries[i + 1].start() if i + 1 < len(entries) else len(segment)
            d["last"][f"{ch} {kind}"] = segment[e.end():end].rstrip(")")
        d["total"] += total if total is not None else counted

    for line in text.splitlines():
        found = list(DROP_PREFIX.finditer(line))
        if not found:
            if DROP_ENTRY.search(line) and not line.startswith("deformservo-"):
                add("?", line)
            continue
        if found[0].start() > 0 and not line.startswith("deformservo-"):
            add("?", line[:found[0].start()])
        for i, m in enumerate(found):
            end = found[i + 1].start() if i + 1 < len(found) else len(line)
            seg = line[m.end():end]
            if m.group(1):
                add(m.group(1), seg, int(m.group(2)))
            else:
                add("launch", seg)
    return out


def read_record(path, run_id, pids, ours):
    """The real messages of the sim's record (every message of the port, as the sim received
    them): the checks of eq 2 and of finite commands, and the run's phases."""
    r = {"states": 0, "max_qdot": 0.0, "qdot_over": [], "state_not_finite": [],
         "commands": 0, "command_not_finite": [], "command_ticks": [], "command_status": {},
         "ticks": [],
         "final_ticks": [], "last_init": None, "first_servo": None, "events": 0}
    for ev in lcm.EventLog(path, "r"):
        r["events"] += 1
        c, data = ev.channel, ev.data
        if c not in ("ROBOT_STATE", "COMMAND", "DEFORMATION") or hash(data) in ours:
            continue
        h = header_of(data)
        if h is None or h[2] != run_id or h[3] != pids[PUBLISHER[c]]:
            continue
        try:
            m = TYPES[c].decode(data)
        except Exception as e:
            raise RuntimeError(f"a real {c} message of the record does not decode: {e}")
        if c == "ROBOT_STATE":
            r["states"] += 1
            r["ticks"].append(m.tick)
            values = list(m.q) + list(m.qdot) + list(m.x) + list(m.xdot)
            if not all(math.isfinite(v) for v in values):
                r["state_not_finite"].append(m.tick)
            for j, w in enumerate(m.qdot):
                if math.isfinite(w):
                    r["max_qdot"] = max(r["max_qdot"], abs(w))
                if not abs(w) <= QDOT_LIMIT * (1 + 1e-9):
                    r["qdot_over"].append((m.tick, j, w))
        elif c == "COMMAND":
            r["commands"] += 1
            r["command_ticks"].append((m.tick, m.status))
            r["command_status"][m.status] = r["command_status"].get(m.status, 0) + 1
            if not all(math.isfinite(v) for v in list(m.v) + list(m.omega)):
                r["command_not_finite"].append((m.tick, list(m.v), list(m.omega)))
        else:
            if m.phase == ds.deformation_t.FINAL:
                r["final_ticks"].append(m.tick)
            elif m.phase == ds.deformation_t.INIT:
                r["last_init"] = m.tick if r["last_init"] is None else max(r["last_init"], m.tick)
            elif m.phase == ds.deformation_t.SERVO and r["first_servo"] is None:
                r["first_servo"] = m.tick
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin-dir", required=True, help="where deformservo-launch is")
    ap.add_argument("--port", type=int, required=True, help="udpm port of this run")
    ap.add_argument("--mode", choices=["lockstep", "realtime"], default="lockstep")
    ap.add_argument("--per-channel", type=int, required=True, help="messages on each channel")
    ap.add_argument("--seed", type=int, default=None, help="of the fuzzing (default: random)")
    ap.add_argument("--duration", type=float, default=None,
                    help="the run's --duration, s (default: long enough for the fuzzing)")
    ap.add_argument("--rate", type=float, default=2000.0, help="messages per second, at most")
    ap.add_argument("--per-tick", type=float, default=2.0,
                    help="lockstep: messages per tick of the sim, at most")
    ap.add_argument("--source-pool", type=int, default=3,
                    help="foreign sources to draw from (0: a fresh one for every message)")
    ap.add_argument("--json", help="write the counts here")
    ap.add_argument("--strict", action="store_true",
                    help="fail, not only warn, when the loop does not recover after the fuzzing")
    ap.add_argument("--keep", help="keep the sim's record of the run here")
    ap.add_argument("--stderr", help="write the launcher's stderr (all five processes') here")
    ap.add_argument("--trace", help="write one line per message sent here: wall time, "
                    "channel, mutation, header, the newest tick, the bytes in hex")
    a = ap.parse_args()

    if not multicast_route():
        print(f"SKIPPED: LCM udpm unavailable (no route for multicast to {GROUP}); add a route: "
              "ip route add 224.0.0.0/4 dev lo")
        return 77
    seed = a.seed if a.seed is not None else random.randrange(1 << 32)
    rng = random.Random(seed)
    run_id = random.SystemRandom().randrange(1, 1 << 62)
    total = a.per_channel * len(CHANNELS)
    if a.duration is not None:
        duration = a.duration
    elif a.mode == "lockstep":
        # Ticks needed at --per-tick messages a tick, a quarter more and 1000 ticks to spare.
        need = total / a.per_tick * 1.25 + 1000
        duration = max(1.0, round(need * PERIOD - EXPLORATION_S, 1))
    else:
        # Wall clock: the fuzzing starts about 1 s in and takes total / rate s.
        duration = max(1.0, round(total / a.rate + 3.0 - EXPLORATION_S, 1))
    print(f"fuzz-bus: run id {run_id} on {url(a.port)}, {a.mode}, {a.per_channel} messages per "
          f"channel ({total} in all), seed {seed}, --duration {duration}", flush=True)

    try:
        listener = Listener(a.port, run_id)
        tx = lcm.LCM(url(a.port))
    except Exception as e:
        print(f"FAIL: lcm.LCM({url(a.port)}) failed although a multicast route exists: "
              f"{type(e).__name__}: {e}")
        return 1

    failures, warnings = [], []
    tmp = tempfile.mkdtemp(prefix="fuzz-bus-")
    record = a.keep or os.path.join(tmp, "sim.lcmlog")
    cmd = [os.path.join(a.bin_dir, "deformservo-launch"), "--scene", "point", "--arm", "tx60",
           "--stop-on-convergence", "0", "--duration", str(duration), "--mode", a.mode,
           "--run-id", str(run_id), "--lcm-url", url(a.port), "--bin-dir", a.bin_dir,
           "--sim-log", record]
    t_start = time.monotonic()
    launch = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, errors="replace")
    lines = []

    def read_stderr():
        for line in launch.stderr:
            lines.append(line)
            if line.startswith("deformservo-launch: started"):
                pids = dict(re.findall(r" (sim|track|estimate|command) \((\d+)\)", line))
                listener.pids.update({k: int(v) for k, v in pids.items()})
    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()

    fz = Fuzzer(rng, listener, run_id, a.source_pool)
    trace = open(a.trace, "w") if a.trace else None
    sent = {c: 0 for c in CHANNELS}
    sent_kind = {k: 0 for k in MUTATIONS + ["forged-final"]}
    sent_header = {h: 0 for h in HEADERS}
    sent_in_run = 0
    fuzz_time = 0.0
    ticks_fuzzed = 0
    timed = 0
    tick_fuzz_end = None
    try:
        # The real templates: every channel the run publishes, and the four heartbeats.
        ceiling = time.monotonic() + 60.0
        while time.monotonic() < ceiling and launch.poll() is None and not (
                len(listener.pids) == 4 and all(c in listener.templates for c in SNIFFED)
                and set(listener.status) >= set(PROCESSES) and listener.tick >= 5):
            time.sleep(0.01)
        missing = [c for c in SNIFFED if c not in listener.templates]
        if launch.poll() is not None or missing or len(listener.pids) != 4:
            state = "running" if launch.poll() is None else f"exited {launch.poll()}"
            failures.append(f"the run did not get going: launcher {state}, pids {listener.pids}, "
                            f"no real {missing}")
        else:
            for c in SNIFFED:
                if listener.sources.get(c) - set(listener.pids.values()):
                    failures.append(f"{c}: sources {listener.sources[c]} before the fuzzing, "
                                    f"the processes are {listener.pids}")
            # The schedule: rounds of one message per channel, in random order; kinds and
            # headers drawn per message; the first DEFORMATION and one in 20 are the forged
            # FINAL.
            schedule = []
            for _ in range(a.per_channel):
                rnd = CHANNELS[:]
                rng.shuffle(rnd)
                schedule.extend(rnd)
            t0 = time.monotonic()
            tick0 = listener.tick
            defs = timed = 0
            i = 0
            while i < len(schedule):
                if launch.poll() is not None:
                    break
                elapsed = time.monotonic() - t0
                allowed = a.rate * elapsed
                if a.mode == "lockstep":
                    allowed = min(allowed, a.per_tick * (listener.tick - tick0) + 50 * elapsed)
                if i >= allowed:
                    time.sleep(0.0005)
                    continue
                c = schedule[i]
                if c == "DEFORMATION" and defs % 20 == 0:
                    data, kind, how = fz.forged_final_message(), "forged-final", "foreign"
                else:
                    kind, how = rng.choice(MUTATIONS), rng.choice(HEADERS)
                    data = fz.message(c, kind, how)
                if trace:
                    trace.write(f"{time.time():.6f} {c} {kind} {how} {listener.tick} "
                                f"{data.hex()}\n")
                if c == "DEFORMATION":
                    defs += 1
                # Spoofed well-formed messages and the forged FINAL for the current tick go
                # out the moment its TICK comes, when they race the real ones (the sim waits
                # for the tick's COMMAND, the others for its inputs).
                if (kind == "forged-final" or kind == "well-formed" and how == "spoofed"
                        and c != "STATUS") and len(data) >= 48 and \
                        struct.unpack_from(">q", data, 40)[0] == listener.tick:
                    listener.arm(c, bytearray(data))
                    timed += 1
                    if not listener.fired.wait(0.2):
                        for ch, d in listener.disarm():  # no tick within 0.2 s: now
                            struct.pack_into(">q", d, 40, listener.tick)
                            listener.ours.add(hash(bytes(d)))
                            tx.publish(ch, bytes(d))
                else:
                    listener.ours.add(hash(data))
                    tx.publish(c, data)
                sent[c] += 1
                sent_kind[kind] += 1
                sent_header[how] += 1
                i += 1
            fuzz_time = time.monotonic() - t0
            ticks_fuzzed = listener.tick - tick0
            tick_fuzz_end = listener.tick
            sent_in_run = i  # the loop stops when the launcher exits
            if i < len(schedule):
                print(f"fuzz-bus: the run ended after {i} of {len(schedule)} messages")
        # The run's end: the sim's full length after the fuzzing (a hang is a failure).
        left = duration + EXPLORATION_S
        ceiling = max(120.0, 20.0 * left if a.mode == "lockstep" else 3.0 * left + 60.0)
        try:
            code = launch.wait(timeout=ceiling)
        except subprocess.TimeoutExpired:
            failures.append(f"the launcher did not exit within {ceiling:.0f} s after the fuzzing "
                            f"(a hang); newest tick {listener.tick}")
            launch.send_signal(signal.SIGINT)
            try:
                code = launch.wait(timeout=15)
            except subprocess.TimeoutExpired:
                launch.kill()
                code = launch.wait()
    finally:
        if launch.poll() is None:
            launch.kill()
            launch.wait()
        reader.join(timeout=10)
        time.sleep(0.2)
        listener.close()
    wall = time.monotonic() - t_start
    if trace:
        trace.close()

    # ------------------------------------------------------------------------- the checks
    text = "".join(lines)
    if code not in (0, EXIT_NOT_CONVERGED):
        failures.append(f"the launcher exited with {code} (expected 0 or 1)")
    # The launcher's own words on a process that died, or that did not stop when told to (a
    # forged STATUS's process name is printed too, but never at the start of a line here).
    for line in lines:
        if re.match(r"deformservo-launch: (FAILED: |(sim|track|estimate|command) did not stop)",
                    line):
            failures.append(f"the launcher says: {line.strip()}")
    for p in PROCESSES:
        st = listener.status.get(p)
        if st is not None and st.state == ds.status_t.FAILED:
            failures.append(f"{p}'s last heartbeat says FAILED: {st.detail}")
    if listener.qdot_over:
        failures.append(f"eq 2: {len(listener.qdot_over)} joint velocities beyond {QDOT_LIMIT} "
                        f"rad/s in real ROBOT_STATE heard (tick, joint, qdot): "
                        f"{listener.qdot_over[:5]}")
    sim_line = next((l for l in lines if re.match(r"deformservo-sim: \d+ ticks", l)), None)
    sim_ticks = int(re.match(r"deformservo-sim: (\d+) ticks", sim_line).group(1)) if sim_line \
        else None
    if sim_line is None:
        failures.append("the sim did not report its end (\"deformservo-sim: N ticks ...\")")
    beyond = re.search(r"(\d+) commands beyond eq 2", sim_line or "")
    rec = None
    if len(listener.pids) == 4 and os.path.exists(record):
        try:
            rec = read_record(record, run_id, listener.pids, listener.ours)
        except Exception as e:
            failures.append(f"the sim's record {record}: {e}")
    if rec is not None:
        if rec["states"] == 0:
            failures.append("no real ROBOT_STATE in the sim's record")
        if rec["qdot_over"]:
            failures.append(f"eq 2: {len(rec['qdot_over'])} joint velocities beyond "
                            f"{QDOT_LIMIT} rad/s in real ROBOT_STATE (tick, joint, qdot): "
                            f"{rec['qdot_over'][:5]}")
        if rec["state_not_finite"]:
            failures.append(f"real ROBOT_STATE not finite at ticks {rec['state_not_finite'][:10]}")
        if rec["command_not_finite"]:
            failures.append(f"{len(rec['command_not_finite'])} real COMMAND not finite, first "
                            f"(tick, v, omega): {rec['command_not_finite'][0]}")
        # The run's full length: the run's ticks, from the command's own phases.
        servo = round(duration / PERIOD) + 1
        if sim_ticks is not None:
            lo = (rec["last_init"] + 1 + servo) if rec["last_init"] is not None else None
            hi = (rec["first_servo"] + servo) if rec["first_servo"] is not None else None
            if "ended at the law's final tick" in (sim_line or "") and \
                    sim_ticks - 1 not in rec["final_ticks"]:
                failures.append(f"the sim ended at the law's final tick {sim_ticks - 1}, but the "
                                f"command's real FINAL was at {rec['final_ticks']} (a forged "
                                f"FINAL ended the run)")
            if lo is not None and sim_ticks < lo or hi is not None and sim_ticks > hi:
                failures.append(f"the sim ran {sim_ticks} ticks, the run has {lo}..{hi} "
                                f"(exploration, then {servo} servo ticks)")
            elif lo is None and hi is None:
                failures.append("no real DEFORMATION phases in the record: the run's length "
                                "is not known")
    # The loop works again once the fuzzing has stopped: the command process answers the
    # ticks after it with computed commands (OK), not zeros (its inputs stale or invalid).
    after = []
    if rec is not None and tick_fuzz_end is not None:
        first = {}
        for t, st in rec["command_ticks"]:
            first.setdefault(t, st)
        # 50 ticks for the messages still in flight, then the rest of the run.
        after = [st for t, st in first.items() if t > tick_fuzz_end + 50]
        ok = sum(1 for st in after if st == ds.command_t.OK)
        if len(after) >= 100 and ok < 0.9 * len(after):
            (failures if a.strict else warnings).append(
                f"the loop did not recover after the fuzzing: of the {len(after)} ticks after "
                f"tick {tick_fuzz_end + 50}, {ok} have a computed (OK) command, the others "
                f"zero (STALE / INVALID); the processes said while running: " + "; ".join(
                    f"{p}: {listener.details.get(p, [])}" for p in PROCESSES))
    drops = parse_drops(text)
    procs_reported = {p: drops.get(p, {}).get("total", 0) for p in PROCESSES}
    if sent_in_run > 0 and not any(procs_reported.values()):
        failures.append("no process reported dropped messages")
    for p in PROCESSES:
        if sent_in_run >= 10 * len(CHANNELS) and not procs_reported[p]:
            failures.append(f"{p} reported no dropped messages")

    # ------------------------------------------------------------------------- the report
    names = PROCESSES + ["launch"] + (["?"] if "?" in drops else [])
    print(f"fuzz-bus: launcher exit {code}, wall {wall:.1f} s, fuzzing {fuzz_time:.1f} s "
          f"({sent_in_run / fuzz_time if fuzz_time else 0:.0f} messages/s, "
          f"{ticks_fuzzed} ticks), {sum(sent.values())} sent, {sent_in_run} during the run")
    print("  sent by mutation: " + ", ".join(f"{k} {v}" for k, v in sent_kind.items()))
    print("  sent by header:   " + ", ".join(f"{k} {v}" for k, v in sent_header.items()))
    print(f"  {'channel':<15}{'sent':>8}" + "".join(f"{n:>10}" for n in names)
          + "   (dropped, per process's stderr)")
    for c in CHANNELS:
        print(f"  {c:<15}{sent[c]:>8}" + "".join(
            f"{sum(drops.get(n, {}).get('by_channel', {}).get(c, {}).values()):>10}"
            for n in names))
    print(f"  {'total':<15}{sum(sent.values()):>8}" + "".join(
        f"{drops.get(n, {}).get('total', 0):>10}" for n in names))
    print("  STATUS.messages_dropped (last real heartbeat): " + ", ".join(
        f"{p} {listener.status[p].messages_dropped}" for p in PROCESSES if p in listener.status))
    for n in names:
        if n in drops:
            kinds = {}
            for ch, ks in drops[n]["by_channel"].items():
                for k, v in ks.items():
                    kinds[k] = kinds.get(k, 0) + v
            print(f"  {n}: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
    checked = set(listener.state_ticks) | set(rec["ticks"] if rec else [])
    max_qdot = max(listener.max_qdot, rec["max_qdot"] if rec else 0.0)
    print(f"  eq 2: real ROBOT_STATE of {len(checked)} ticks of the sim's {sim_ticks} checked "
          f"(record {rec['states'] if rec else 0}, heard {len(listener.state_ticks)}), max "
          f"|qdot| {max_qdot:.9f} rad/s; the sim scaled {beyond.group(1) if beyond else '?'} "
          f"commands into eq 2")
    if after:
        print(f"  after the fuzzing (from tick {tick_fuzz_end + 50}): {len(after)} ticks, "
              f"{sum(1 for st in after if st == ds.command_t.OK)} with a computed command")
    print("  heartbeat details while running: " + "; ".join(
        f"{p} {listener.details.get(p, [])}" for p in PROCESSES))
    if rec is not None:
        print(f"  real COMMAND {rec['commands']} (status {rec['command_status']}: 0 OK, 1 STALE, "
              f"2 INVALID), none with NaN: {not rec['command_not_finite']}; {timed} spoofed "
              f"well-formed sent on the TICK; {fz.forged_final} forged FINAL, real FINAL at "
              f"{len(rec['final_ticks'])} ticks {rec['final_ticks'][:3]}"
              f"{' ...' if len(rec['final_ticks']) > 3 else ''}; sim's record {rec['events']} "
              f"events")
    if a.stderr:
        with open(a.stderr, "w") as f:
            f.write(text)
    for w in warnings:
        print("WARNING:", w)
    if failures:
        print("fuzz-bus: launcher's stderr:\n" + "".join(
            l if len(l) < 2000 else l[:2000] + " ...\n" for l in lines))
        for f in failures:
            print("FAIL:", f)
    else:
        print("fuzz-bus: PASS")

    if a.json:
        out = {"run_id": run_id, "mode": a.mode, "seed": seed, "duration": duration,
               "per_channel": a.per_channel, "rate": a.rate, "per_tick": a.per_tick,
               "exit_code": code, "wall_s": round(wall, 3), "fuzz_s": round(fuzz_time, 3),
               "ticks_during_fuzzing": ticks_fuzzed, "sent": sent, "sent_during_run": sent_in_run,
               "sent_by_mutation": sent_kind, "sent_by_header": sent_header,
               "forged_final": fz.forged_final, "sim_ticks": sim_ticks,
               "sent_on_tick": timed, "tick_fuzzing_ended": tick_fuzz_end,
               "ticks_after_fuzzing": len(after),
               "ok_commands_after_fuzzing": sum(1 for st in after if st == ds.command_t.OK),
               "well_formed_variants": fz.variants,
               "robot_state_ticks_checked": len(checked), "max_abs_qdot": max_qdot,
               "commands_beyond_eq2": int(beyond.group(1)) if beyond else None,
               "drops": {n: {"total": d["total"], "by_channel": d["by_channel"]}
                         for n, d in drops.items()},
               "status_details": listener.details,
               "status_messages_dropped": {p: m.messages_dropped
                                           for p, m in listener.status.items()
                                           if p in PROCESSES},
               "record": None if rec is None else {
                   k: rec[k] for k in ("states", "max_qdot", "commands", "command_status",
                                       "events")},
               "failures": failures, "warnings": warnings}
        if out["record"]:
            f = rec["final_ticks"]
            out["record"]["final_ticks"] = {"count": len(f), "first": f[:1], "last": f[-1:]}
            out["record"]["command_status"] = {str(k): v for k, v in
                                               out["record"]["command_status"].items()}
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)
    if not a.keep:
        shutil.rmtree(tmp, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
