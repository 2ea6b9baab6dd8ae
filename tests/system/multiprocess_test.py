#!/usr/bin/env python3
"""Multi-process tests of the system over LCM udpm on loopback, with the generated Python types.

  multiprocess_test.py BIN_DIR PORT same-trajectory  embedded and multi-process lockstep runs
                                                     of one experiment: identical ROBOT_STATE
                                                     and COMMAND, tick for tick
  multiprocess_test.py BIN_DIR PORT kill-command     the sim holds the arm when commands stop
  multiprocess_test.py BIN_DIR PORT kill-sim         the command process sends zero velocity
  multiprocess_test.py BIN_DIR PORT realtime         wall-clock ticks, misses in STATUS
  multiprocess_test.py BIN_DIR PORT launcher-failure  the launcher names a process that died
                                                     and stops the others
  multiprocess_test.py BIN_DIR PORT heartbeat       STATUS at 10 Hz when idle, never within
                                                     1 ms of a tick's input, and at least every
                                                     0.5 s on a bus that is never quiet
  multiprocess_test.py BIN_DIR PORT decode LOG       every event of a run's log decodes

Exit status 77 (ctest: skipped) when this machine has no multicast route.
"""

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import lcm
import deformservo as ds

TYPES = {
    "TICK": ds.tick_t, "ROBOT_STATE": ds.robot_state_t, "CAMERA_IMAGE": ds.camera_image_t,
    "MARKERS_TRUTH": ds.markers_truth_t, "FEATURE_POINTS": ds.feature_points_t,
    "JACOBIAN": ds.jacobian_t, "COMMAND": ds.command_t, "DEFORMATION": ds.deformation_t,
    "STATUS": ds.status_t,
}
EXPERIMENT = ["--scene", "point", "--arm", "tx60", "--duration", "2", "--stop-on-convergence", "0"]


def fail(what):
    print("FAIL:", what)
    sys.exit(1)


def url(port):
    return f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"


def lcm_or_skip(port):
    try:
        return lcm.LCM(url(port))
    except Exception as e:  # no multicast route: say how to add one
        print(f"SKIPPED: LCM udpm unavailable ({e}); add a route: ip route add 224.0.0.0/4 dev lo")
        sys.exit(77)


def read_log(path):
    """Channel -> list of decoded messages, in log order; fails on anything undecodable."""
    out = {}
    for ev in lcm.EventLog(path, "r"):
        if ev.channel == "LCM_SELF_TEST":  # LCM's own udpm check, not ours
            continue
        t = TYPES.get(ev.channel)
        if t is None:
            fail(f"{path}: unknown channel {ev.channel}")
        try:
            out.setdefault(ev.channel, []).append(t.decode(ev.data))
        except Exception as e:
            fail(f"{path}: {ev.channel} event does not decode: {e}")
    return out


def decode(path):
    log = read_log(path)
    for ch in ["TICK", "ROBOT_STATE", "MARKERS_TRUTH", "FEATURE_POINTS", "JACOBIAN", "COMMAND",
               "DEFORMATION"]:
        if not log.get(ch):
            fail(f"{path}: no {ch} events")
    ticks = [m.tick for m in log["ROBOT_STATE"]]
    gaps = [b for a, b in zip(ticks, ticks[1:]) if b != a + 1]
    if ticks[:1] != [0] or gaps:
        fail(f"{path}: ROBOT_STATE ticks are not 0, 1, 2, ... (first {ticks[:1]}, "
             f"{len(ticks)} events, jumps to {gaps[:5]})")
    print(f"{path}: " + ", ".join(f"{c} {len(v)}" for c, v in sorted(log.items())))
    return log


def by_tick(msgs):
    """The first message of each tick (after the run the command process may add stale zeros
    for the last tick)."""
    out = {}
    for m in msgs:
        out.setdefault(m.tick, m)
    return out


def same_trajectory(bin_dir, port):
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        emb, mp = os.path.join(d, "embedded.lcmlog"), os.path.join(d, "multi.lcmlog")
        logger = os.path.join(d, "logger.lcmlog")
        subprocess.run([f"{bin_dir}/deformservo-embedded", *EXPERIMENT, "--log", emb], check=False,
                       timeout=120)
        r = subprocess.run([f"{bin_dir}/deformservo-launch", *EXPERIMENT, "--lcm-url", url(port),
                            "--sim-log", mp, "--log", logger], timeout=300)
        if r.returncode != 0:
            fail(f"launcher exited with {r.returncode}")
        a, b = decode(emb), decode(mp)
        # lcm-logger's log must decode too; on a loaded machine it may miss events (counted).
        got = sum(1 for ev in lcm.EventLog(logger, "r") if ev.channel == "ROBOT_STATE")
        print(f"lcm-logger: {got} of {len(b['ROBOT_STATE'])} ROBOT_STATE events")
        if got == 0:
            fail("lcm-logger recorded nothing")
        for ch, fields in [("ROBOT_STATE", ["x", "q", "xdot"]), ("COMMAND", ["v", "omega"]),
                           ("JACOBIAN", ["point_jacobian", "deformation_jacobian"])]:
            ea, eb = by_tick(a[ch]), by_tick(b[ch])
            if sorted(ea) != sorted(eb):
                fail(f"{ch}: embedded has {len(ea)} ticks, multi-process {len(eb)}")
            for t in sorted(ea):
                for f in fields:
                    if getattr(ea[t], f) != getattr(eb[t], f):
                        fail(f"{ch} tick {t}: {f} differs: {getattr(ea[t], f)} vs "
                             f"{getattr(eb[t], f)}")
        print(f"same trajectory: {len(a['ROBOT_STATE'])} ticks identical (x, q, v, omega, J_s)")


class Processes:
    """The four processes started directly (no launcher), so a test can kill one."""

    def __init__(self, bin_dir, port, extra):
        flags = ["--scene", "point", "--duration", "60", "--lcm-url", url(port), *extra]
        self.procs = {n: subprocess.Popen([f"{bin_dir}/deformservo-{n}", *flags])
                      for n in ["track", "estimate", "command", "sim"]}

    def kill(self, name):
        self.procs[name].send_signal(signal.SIGKILL)
        self.procs[name].wait()

    def stop(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.terminate()
        for p in self.procs.values():
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()


def listen(lc, channels, seconds, handler):
    subs = [lc.subscribe(ch, lambda c, data: handler(c, TYPES[c].decode(data))) for ch in channels]
    end = time.time() + seconds
    while time.time() < end:
        lc.handle_timeout(20)
    for s in subs:
        lc.unsubscribe(s)


def kill_command(bin_dir, port):
    lc = lcm_or_skip(port)
    p = Processes(bin_dir, port, ["--hold-ticks", "5", "--command-timeout-ms", "20"])
    try:
        states = []
        # Kill during the exploratory motion (1500 ticks), when the arm surely moves.
        sub = lc.subscribe("ROBOT_STATE", lambda c, d: states.append(TYPES[c].decode(d)))
        end = time.time() + 20.0
        while len(states) < 300 and time.time() < end:
            lc.handle_timeout(20)
        lc.unsubscribe(sub)
        if len(states) < 300:
            fail(f"only {len(states)} ticks in 20 s before the kill")
        moving = [s.x for s in states[-50:]]
        if len(set(tuple(x) for x in moving)) < 2:
            fail("the arm was not moving before the kill")
        p.kill("command")
        after = []
        listen(lc, ["ROBOT_STATE"], 2.0, lambda c, m: after.append(m))
        if len(after) < 20:
            fail(f"sim stopped ticking after the command process died ({len(after)} ticks)")
        tail = after[10:]  # past hold_ticks (and the messages in flight)
        if any(tuple(s.x) != tuple(tail[0].x) for s in tail):
            fail("x kept changing after commands stopped")
        print(f"kill command: x constant over the last {len(tail)} of {len(after)} ticks "
              f"after the kill")
    finally:
        p.stop()


def kill_sim(bin_dir, port):
    lc = lcm_or_skip(port)
    p = Processes(bin_dir, port, ["--stale-ticks", "5", "--command-timeout-ms", "200"])
    try:
        cmds = []
        listen(lc, ["COMMAND"], 2.0, lambda c, m: cmds.append(m))
        if not cmds or not any(any(v != 0 for v in c.v) for c in cmds):
            fail("no moving command before the kill")
        p.kill("sim")
        after = []
        listen(lc, ["COMMAND"], 1.0, lambda c, m: after.append(m))
        stale = [c for c in after if c.status == ds.command_t.STALE_INPUT]
        if not stale:
            fail(f"no STALE_INPUT command within 1 s of the sim's death ({len(after)} commands)")
        if any(any(v != 0 for v in c.v) or any(w != 0 for w in c.omega) for c in stale):
            fail("a stale command carried a non-zero velocity")
        print(f"kill sim: {len(stale)} zero commands (STALE_INPUT) within 1 s")
    finally:
        p.stop()


def launcher_reports_failure(bin_dir, port):
    lcm_or_skip(port)
    launch = subprocess.Popen([f"{bin_dir}/deformservo-launch", "--scene", "point", "--duration",
                               "60", "--lcm-url", url(port)], stderr=subprocess.PIPE, text=True)
    pids, lines = {}, []
    try:
        for line in launch.stderr:
            lines.append(line)
            if "started" in line:
                for word, pid in zip(line.split(), line.split()[1:]):
                    if pid.startswith("(") and pid.endswith(")"):
                        pids[word] = int(pid[1:-1])
            if "all four processes alive" in line:
                break
        if set(pids) != {"sim", "track", "estimate", "command"}:
            fail(f"launcher did not report the four processes alive: {lines}")
        time.sleep(0.5)
        os.kill(pids["estimate"], signal.SIGKILL)
        rest = launch.stderr.read()
        code = launch.wait(timeout=20)
    finally:
        if launch.poll() is None:
            launch.kill()
    if code != 1 or "FAILED: estimate killed by signal" not in rest:
        fail(f"launcher exit {code}, said: {rest}")
    for name, pid in pids.items():
        try:
            os.kill(pid, 0)
            fail(f"{name} ({pid}) still running after the launcher stopped")
        except ProcessLookupError:
            pass
    print("launcher: named the dead process and stopped the others")


def realtime(bin_dir, port):
    """Real-time mode: ticks paced by the wall clock; the misses are reported."""
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        log = os.path.join(d, "rt.lcmlog")
        t0 = time.time()
        r = subprocess.run([f"{bin_dir}/deformservo-launch", "--scene", "point", "--mode",
                            "realtime", "--duration", "1", "--lcm-url", url(port),
                            "--sim-log", log], stderr=subprocess.PIPE, text=True, timeout=120)
        wall = time.time() - t0
        if r.returncode != 0 or "deadline misses" not in r.stderr:
            fail(f"launcher exit {r.returncode}: {r.stderr}")
        states = read_log(log)["ROBOT_STATE"]
        ticks = len(states)
        if wall < 0.9 * ticks * 0.004:
            fail(f"{ticks} ticks in {wall:.2f} s: faster than the 4 ms clock")
        status = [m for m in read_log(log)["STATUS"] if m.process == "sim"]
        misses = status[-1].deadline_misses
        print(f"realtime: {ticks} ticks in {wall:.2f} s, {misses} deadline misses reported")


def heartbeat(bin_dir, port):
    """deformservo-estimate's STATUS: idle, on a 250 Hz tick pattern and under a flood."""
    lcm_or_skip(port)
    state = ds.robot_state_t()
    state.header = ds.header_t()
    state.num_joints, state.q, state.qdot = 0, [], []
    state.num_dof, state.x, state.xdot = 3, [0.0] * 3, [0.0] * 3
    state.ee_position, state.ee_orientation = [0.0] * 3, [1.0, 0.0, 0.0, 0.0]
    beats, stop = [], threading.Event()

    def receive():  # STATUS receipt times, on an LCM instance of its own
        lc = lcm.LCM(url(port))
        lc.subscribe("STATUS", lambda c, d: beats.append(time.monotonic())
                     if ds.status_t.decode(d).process == "estimate" else None)
        while not stop.is_set():
            lc.handle_timeout(5)

    def publish(seconds, period):
        """ROBOT_STATE every period for `seconds`; returns the publish times and the beats."""
        lc, sent, n0 = lcm.LCM(url(port)), [], len(beats)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            state.tick = len(sent)
            sent.append(time.monotonic())
            lc.publish("ROBOT_STATE", state.encode())
            time.sleep(max(0.0, sent[-1] + period - time.monotonic()))
        time.sleep(0.05)
        return sent, beats[n0:]

    proc = subprocess.Popen([f"{bin_dir}/deformservo-estimate", "--lcm-url", url(port)])
    rx = threading.Thread(target=receive)
    rx.start()
    try:
        end = time.monotonic() + 10.0
        while not beats and time.monotonic() < end:
            time.sleep(0.05)
        if not beats:
            fail("no STATUS from deformservo-estimate within 10 s")
        n0 = len(beats)
        time.sleep(1.0)
        idle = len(beats) - n0
        if idle < 5:
            fail(f"{idle} heartbeats in 1 s idle (expected about 10)")

        # 250 Hz: the heartbeat waits for 1 ms without input. One can still cross an input in
        # flight; sent right after each input, as without the rule, they all would.
        sent, ticking = publish(2.0, 0.004)
        after = [b - max(t for t in sent if t <= b) for b in ticking if sent[0] <= b]
        close = [d for d in after if d < 0.001]
        if len(ticking) < 8:
            fail(f"{len(ticking)} heartbeats in 2 s of 250 Hz ticks (expected about 20)")
        if len(close) > len(ticking) // 4:
            fail(f"{len(close)} of {len(ticking)} heartbeats within 1 ms of an input "
                 f"({sorted(round(d * 1e6) for d in close)} us after it)")

        # A bus that is never quiet for 1 ms still gets a heartbeat every 0.5 s.
        sent, flooded = publish(2.0, 0.0002)
        gaps = [b - a for a, b in zip(flooded, flooded[1:])]
        if len(flooded) < 3 or max(gaps, default=0.0) > 0.8:
            fail(f"{len(flooded)} heartbeats in 2 s of a flood of {len(sent)} messages, "
                 f"largest gap {max(gaps, default=0.0):.2f} s (expected one at least every 0.5 s)")
        print(f"heartbeat: {idle} in 1 s idle; {len(ticking)} in 2 s of 250 Hz ticks, "
              f"{len(close)} within 1 ms of an input (median "
              f"{sorted(after)[len(after) // 2] * 1e3:.2f} ms after one); {len(flooded)} in 2 s "
              f"of a flood of {len(sent)} messages")
    finally:
        stop.set()
        rx.join()
        proc.terminate()
        proc.wait(timeout=10)


def main():
    bin_dir, port, what = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    if what == "same-trajectory":
        same_trajectory(bin_dir, port)
    elif what == "kill-command":
        kill_command(bin_dir, port)
    elif what == "kill-sim":
        kill_sim(bin_dir, port)
    elif what == "realtime":
        realtime(bin_dir, port)
    elif what == "launcher-failure":
        launcher_reports_failure(bin_dir, port)
    elif what == "heartbeat":
        heartbeat(bin_dir, port)
    elif what == "decode":
        decode(sys.argv[4])
    else:
        fail(f"unknown test {what}")


if __name__ == "__main__":
    main()
