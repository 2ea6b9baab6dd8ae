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
  multiprocess_test.py BIN_DIR PORT kill-NAME-MODE   NAME (track, estimate, command) killed in
                                                     MODE (lockstep, realtime): the arm held
                                                     within 2 ticks of the last OK command
  multiprocess_test.py BIN_DIR PORT term-NAME-MODE   NAME sent SIGTERM: as kill, and the command
                                                     process's last COMMAND is zero velocity
  multiprocess_test.py BIN_DIR PORT stop-NAME-MODE   NAME stopped (SIGSTOP) for 1 s in MODE: the
                                                     arm held within 2 ticks of the last OK
                                                     command, then the run resumes (SIGCONT)
  multiprocess_test.py BIN_DIR PORT stall            SIGSTOP of a process: the launcher names it
  multiprocess_test.py BIN_DIR PORT forged           other runs' and a foreign publisher's
                                                     commands and FINAL: dropped, counted

Exit status 77 (ctest: skipped) when this machine has no multicast route (decided from the
routing table, not from LCM: with a route, LCM failing fails the test).

The tests wait for events (so many ticks, heartbeats, the first stale command), each with a
generous ceiling for a loaded machine, and check properties that do not depend on its speed.
"""

import bisect
import os
import shutil
import signal
import socket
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
    "STATUS": ds.status_t, "ORACLE": ds.jacobian_t,
}
EXPERIMENT = ["--scene", "point", "--arm", "tx60", "--duration", "2", "--stop-on-convergence", "0"]


def fail(what):
    print("FAIL:", what)
    sys.exit(1)


GROUP = "239.255.76.67"  # the multicast group of url()


def url(port):
    return f"udpm://{GROUP}:{port}?ttl=0&recv_buf_size=4194304"


def multicast_route():
    """Whether this machine has a route that can carry GROUP, decided without LCM (the code
    under test): an up route in /proc/net/route whose destination covers GROUP (a default
    route 00000000, 224.0.0.0/4, ...), or else `ip route get GROUP` succeeding."""
    # /proc/net/route prints each address as the host-order hex of its network-order bytes
    # (little-endian here: 224.0.0.0/4 is 000000E0 mask 000000F0); GROUP is read the same way.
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


def lcm_or_skip(port):
    """An LCM on url(port); exit 77 (skipped) only when the machine has no multicast route. With
    a route, lcm.LCM failing is a failure of the test (a regression must not show as a skip)."""
    if not multicast_route():
        print(f"SKIPPED: LCM udpm unavailable (no route for multicast to {GROUP}); add a route: "
              "ip route add 224.0.0.0/4 dev lo")
        sys.exit(77)
    try:
        return lcm.LCM(url(port))
    except Exception as e:
        fail(f"lcm.LCM({url(port)}) failed although a multicast route exists: "
             f"{type(e).__name__}: {e}")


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
        embedded = subprocess.run([f"{bin_dir}/deformservo-embedded", *EXPERIMENT, "--log", emb],
                                  check=False, timeout=120)
        r = subprocess.run([f"{bin_dir}/deformservo-launch", *EXPERIMENT, "--lcm-url", url(port),
                            "--sim-log", mp, "--log", logger], timeout=300)
        # 0 converged, 3 not: the same run, the same verdict as deformservo-embedded's.
        if r.returncode != embedded.returncode:
            fail(f"launcher exited with {r.returncode}, deformservo-embedded {embedded.returncode}")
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

    def signal(self, name, sig):
        self.procs[name].send_signal(sig)

    def stop(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.terminate()
        for p in self.procs.values():
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()


def wait_for(lc, done, ceiling):
    """Handles lc until done() or for at most `ceiling` seconds: a ceiling for a loaded machine,
    not a window (an idle machine returns as soon as the event has come). Returns done()."""
    end = time.monotonic() + ceiling
    while not done() and time.monotonic() < end:
        lc.handle_timeout(20)
    return done()


def median(values):
    return sorted(values)[len(values) // 2] if values else float("nan")


def kill_command(bin_dir, port):
    lc = lcm_or_skip(port)
    hold = 5
    p = Processes(bin_dir, port, ["--hold-ticks", str(hold), "--command-timeout-ms", "20"])
    try:
        states, commands = [], []  # ROBOT_STATE messages, COMMAND ticks: all, kill or not
        lc.subscribe("ROBOT_STATE", lambda c, d: states.append(TYPES[c].decode(d)))
        lc.subscribe("COMMAND", lambda c, d: commands.append(TYPES[c].decode(d).tick))
        # Kill during the exploratory motion (1500 ticks), when the arm surely moves. Catches
        # processes that do not tick (a lockstep loop that never gets going).
        if not wait_for(lc, lambda: len(states) >= 300, 120.0):
            fail(f"only {len(states)} ticks in 120 s before the kill")
        moving = [s.x for s in states[-50:]]
        if len(set(tuple(x) for x in moving)) < 2:
            fail("the arm was not moving before the kill")
        n0 = len(states)
        t0 = time.monotonic()
        p.kill("command")

        # The sim steps tick t with the command of tick t or, held, with the last command if
        # it is at most hold ticks older; later ticks do not move. So every state from tick
        # (last command's tick) + hold + 1 on has the same x, whatever the machine's speed.
        # Messages come in the order sent: once 20 states past it have come, no command sent
        # before the kill is still to come.
        def held():
            first = max(commands, default=-1) + hold + 1
            return [s for s in states[n0:] if s.tick >= first]

        # Catches a sim that stops ticking when its commands stop (it must time out and go on).
        if not wait_for(lc, lambda: len(held()) >= 20, 60.0):
            fail(f"sim stopped ticking after the command process died ({len(states) - n0} "
                 f"ticks in 60 s, {len(held())} of them past the hold)")
        after, tail = states[n0:], held()
        # Catches a sim that goes on applying the last command (no hold limit, or a longer one).
        if any(tuple(s.x) != tuple(tail[0].x) for s in tail):
            fail(f"x kept changing after commands stopped (from tick {tail[0].tick}, last "
                 f"command tick {max(commands)} + hold {hold} + 1)")
        print(f"kill command: x constant over the {len(tail)} ticks from tick {tail[0].tick} "
              f"(last command tick {max(commands)} + hold {hold} + 1) of {len(after)} after "
              f"the kill, {time.monotonic() - t0:.2f} s")
    finally:
        p.stop()


def kill_sim(bin_dir, port):
    lc = lcm_or_skip(port)
    timeout = 0.2  # --command-timeout-ms: in lockstep the watchdog waits as long as the sim
    p = Processes(bin_dir, port, ["--stale-ticks", "5", "--command-timeout-ms",
                                  str(round(timeout * 1000))])
    try:
        ticks, cmds = [], []  # ROBOT_STATE ticks, COMMAND messages
        lc.subscribe("ROBOT_STATE", lambda c, d: ticks.append(TYPES[c].decode(d).tick))
        lc.subscribe("COMMAND", lambda c, d: cmds.append(TYPES[c].decode(d)))
        # Kill well into the run (100 ticks). Catches a loop that never commands motion (then
        # zero commands would prove nothing).
        def moving():
            return len(ticks) >= 100 and any(any(v != 0 for v in c.v) for c in cmds)

        if not wait_for(lc, moving, 60.0):
            fail(f"no moving command in 60 s before the kill ({len(ticks)} ticks, {len(cmds)} "
                 "commands)")
        killed = time.time()  # the clock of the commands' header.utime (wall clock)
        p.kill("sim")
        n0 = len(cmds)

        def stale():  # sent after the kill, by the command process's own clock
            return [c for c in cmds[n0:]
                    if c.status == ds.command_t.STALE_INPUT and c.header.utime * 1e-6 >= killed]

        # Catches a command process without the watchdog (or one that stops after one zero).
        if not wait_for(lc, lambda: len(stale()) >= 5, 30.0):
            fail(f"{len(stale())} STALE_INPUT commands in 30 s after the sim's death "
                 f"({len(cmds) - n0} commands)")
        after = stale()
        every = [c for c in cmds if c.status == ds.command_t.STALE_INPUT]
        # Catches a stale command that moves the arm.
        if any(any(v != 0 for v in c.v) or any(w != 0 for w in c.omega) for c in every):
            fail("a stale command carried a non-zero velocity")
        # The watchdog answers the newest tick seen: a sim still alive applies it there (a
        # command for another tick it would not take). Catches e.g. tick 0 or newest + 1.
        if any(c.tick != ticks[-1] for c in after):
            fail(f"stale commands answer ticks {sorted(set(c.tick for c in after))}, the newest "
                 f"ROBOT_STATE was tick {ticks[-1]}")
        # In lockstep it waits for --command-timeout-ms (longer than --stale-ticks periods,
        # 20 ms), else a zero command could pre-empt the sim's slow tick. Measured on the
        # command process's clock from the kill: a loaded machine only makes this longer (the
        # inputs stopped within a tick before the kill, hence half the timeout). Catches a
        # watchdog on the stale ticks alone in lockstep; the upper bound, 10 timeouts on that
        # clock (our receipt may lag, its timestamps do not), one much slower than its setting.
        delay = after[0].header.utime * 1e-6 - killed
        if not timeout / 2 <= delay <= 10 * timeout:
            fail(f"the first STALE_INPUT came {delay * 1e3:.0f} ms after the sim's death (its "
                 f"clock), expected after the {timeout * 1e3:.0f} ms command timeout")
        print(f"kill sim: {len(after)} zero commands (STALE_INPUT) for tick {ticks[-1]}, the "
              f"first {delay * 1e3:.0f} ms after the kill (command timeout "
              f"{timeout * 1e3:.0f} ms, its clock)")
    finally:
        p.stop()


def launcher(bin_dir, port, extra):
    """deformservo-launch on this test's port, its stderr piped."""
    return subprocess.Popen([f"{bin_dir}/deformservo-launch", "--lcm-url", url(port), *extra],
                            stderr=subprocess.PIPE, text=True)


def children_alive(launch):
    """Reads the launcher's stderr until "all four processes alive"; name -> pid of each."""
    pids, lines = {}, []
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
    return pids


def launcher_reports_failure(bin_dir, port):
    lcm_or_skip(port)
    launch = launcher(bin_dir, port, ["--scene", "point", "--duration", "60"])
    pids = {}
    try:
        pids = children_alive(launch)
        time.sleep(0.5)
        os.kill(pids["estimate"], signal.SIGKILL)
        rest = launch.stderr.read()
        code = launch.wait(timeout=60)  # a ceiling: returns when the launcher exits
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


def processes_on(port):
    """pid -> command line of every deformservo-* process that was given this test's port."""
    found = {}
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                argv = f.read().split(b"\0")
        except OSError:
            continue
        line = b" ".join(argv).decode(errors="replace")
        if "deformservo" in line and f":{port}" in line:
            found[int(pid)] = line
    return found


def interrupt_run(bin_dir, port):
    """SIGINT to `deformservo run --multiprocess` stops the launcher and its four processes
    within seconds, leaves the sim's log readable, and exits 130."""
    lcm_or_skip(port)
    with tempfile.TemporaryDirectory() as d:
        run = subprocess.Popen([f"{bin_dir}/deformservo", "run", "--multiprocess", "--lcm-url",
                                url(port), "--out", d, "--quiet", "--set", "duration=60",
                                "--set", "outputs.video=false", "--set", "outputs.plots=false"],
                               stderr=subprocess.PIPE, text=True)
        lines = []
        try:
            for line in run.stderr:
                lines.append(line)
                if "all four processes alive" in line:
                    break
            if not processes_on(port):
                fail(f"no processes on port {port}: {lines}")
            time.sleep(1.0)
            t0 = time.time()
            run.send_signal(signal.SIGINT)
            rest = run.stderr.read()
            code = run.wait(timeout=30)  # a ceiling: returns when deformservo exits
            stopped = time.time() - t0
        finally:
            if run.poll() is None:
                run.kill()
        left = processes_on(port)
        for pid in left:
            os.kill(pid, signal.SIGKILL)
        if code != 130:
            fail(f"deformservo exited {code} after SIGINT: {rest}")
        if left:
            fail(f"still running after deformservo exited: {left}")
        if stopped > 5.0:
            fail(f"the run took {stopped:.1f} s to stop")
        states = read_log(os.path.join(d, "run.lcmlog")).get("ROBOT_STATE", [])
        if len(states) < 10:
            fail(f"the sim's log has {len(states)} ROBOT_STATE messages")
        print(f"interrupt: exit 130 after {stopped:.2f} s, no process left, log of "
              f"{len(states)} ticks readable")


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
        # A second of servoing does not reach the target: the launcher says so, exit 1.
        if r.returncode != 1 or "deadline misses" not in r.stderr or "NOT converged" not in r.stderr:
            fail(f"launcher exit {r.returncode}: {r.stderr}")
        states = read_log(log)["ROBOT_STATE"]
        ticks = len(states)
        if wall < 0.9 * ticks * 0.004:
            fail(f"{ticks} ticks in {wall:.2f} s: faster than the 4 ms clock")
        status = [m for m in read_log(log)["STATUS"] if m.process == "sim"]
        misses = status[-1].deadline_misses
        print(f"realtime: {ticks} ticks in {wall:.2f} s, {misses} deadline misses reported")


def heartbeat(bin_dir, port):
    """deformservo-estimate's STATUS: idle, on a 250 Hz tick pattern and under a flood. Each
    phase lasts until so many heartbeats have come (with a ceiling for a loaded machine); the
    heartbeats are timed by their own header.utime (the estimate's wall clock when it sent
    them), so that a receiver slowed by load does not move them."""
    lcm_or_skip(port)
    state = ds.robot_state_t()
    state.header = ds.header_t()
    state.num_joints, state.q, state.qdot = 0, [], []
    state.num_dof, state.x, state.xdot = 3, [0.0] * 3, [0.0] * 3
    state.ee_position, state.ee_orientation = [0.0] * 3, [1.0, 0.0, 0.0, 0.0]
    beats, stop = [], threading.Event()  # (header.seq, header.utime in s) of each STATUS

    def receive():  # our deformservo-estimate's STATUS, on an LCM instance of its own
        lc = lcm.LCM(url(port))

        def on_status(channel, data):
            m = ds.status_t.decode(data)
            if m.process == "estimate" and m.pid == proc.pid:  # not another test's on the port
                beats.append((m.header.seq, m.header.utime * 1e-6))
        lc.subscribe("STATUS", on_status)
        while not stop.is_set():
            lc.handle_timeout(5)

    pub = lcm.LCM(url(port))

    def publish(n, period, ceiling):
        """ROBOT_STATE every `period` s (none if None) until n heartbeats sent since the start
        have come, for at most `ceiling` s. Returns the send times (wall clock, before and after
        each publish), those heartbeats and the one before them."""
        n0 = len(beats)  # before t0: any beat sent after t0 comes after beats[n0 - 1]
        sent, t0 = [], time.time()
        end = time.monotonic() + ceiling

        def new():
            return [b for b in beats[n0:] if b[1] >= t0]

        while len(new()) < n and time.monotonic() < end:
            if period is None:
                time.sleep(0.01)
                continue
            state.tick = len(sent)
            before = time.time()
            pub.publish("ROBOT_STATE", state.encode())
            sent.append((before, time.time()))
            time.sleep(max(0.0, before + period - time.time()))
        got = new()
        return sent, got, [b for b in beats if b[1] < t0][-1:]

    def gaps(bs):
        """Intervals between heartbeats of consecutive seq (one that this receiver lost does not
        make a gap of the sender's)."""
        return [b[1] - a[1] for a, b in zip(bs, bs[1:]) if b[0] == a[0] + 1]

    proc = subprocess.Popen([f"{bin_dir}/deformservo-estimate", "--lcm-url", url(port)])
    rx = threading.Thread(target=receive)
    rx.start()
    try:
        end = time.monotonic() + 30.0
        while not beats and time.monotonic() < end:
            time.sleep(0.01)
        if not beats:
            fail("no STATUS from deformservo-estimate within 30 s")
        # 10 Hz idle: the median interval of 10 heartbeats, between 0.08 and 0.3 s. Catches no
        # idle heartbeat (the ceiling), one on every handle (no 100 ms limit) and 2 Hz (the
        # 500 ms fallback alone, the quiet rule broken).
        _, idle, _ = publish(10, None, 30.0)
        if len(idle) < 10:
            fail(f"{len(idle)} heartbeats in 30 s idle (expected 10 a second)")
        idle_interval = median(gaps(idle))
        if not 0.08 <= idle_interval <= 0.3:
            fail(f"idle heartbeats every {idle_interval:.3f} s (median; expected 0.1 s)")

        # 250 Hz: the heartbeat waits for 1 ms without input. One can still cross an input in
        # flight; sent right after each input, as without the rule, they all would. Their own
        # send times against our inputs' (one clock): load can only make them later. Catches
        # the 1 ms rule missing (most within 1 ms), and (the interval, as idle) a quiet wait
        # that never fits between ticks, leaving the 500 ms fallback.
        sent, ticking, _ = publish(20, 0.004, 30.0)
        if len(ticking) < 20:
            fail(f"{len(ticking)} heartbeats in 30 s of 250 Hz ticks (expected 10 a second)")
        starts = [a for a, _ in sent]
        after = [b - starts[bisect.bisect_right(starts, b) - 1] for _, b in ticking
                 if starts[0] <= b]
        close = [d for d in after if d < 0.001]
        if len(close) > len(ticking) // 4:
            fail(f"{len(close)} of {len(ticking)} heartbeats within 1 ms of an input "
                 f"({sorted(round(d * 1e6) for d in close)} us after it)")
        tick_interval = median(gaps(ticking))
        if not 0.08 <= tick_interval <= 0.3:
            fail(f"heartbeats every {tick_interval:.3f} s (median) on 250 Hz ticks (expected "
                 "0.1 s)")

        # A bus that is never quiet for 1 ms still gets a heartbeat every 0.5 s: the largest
        # interval over 5 heartbeats (and the one before the flood), 1 s at most on the
        # estimate's clock (load delays our receipt, not that). Catches the 500 ms fallback
        # missing: then a beat needs the estimate to see 1 ms without input, at a pause of the
        # flood (counted here: sends >= 1 ms apart) or when load delays its reading, so none
        # comes (the ceiling) or the largest interval grows (seconds on an idle machine).
        sent, flooded, before = publish(5, 0.0002, 30.0)
        pauses = sum(1 for (a, _), (_, b) in zip(sent, sent[1:]) if b - a >= 0.001)
        largest = max(gaps(before + flooded), default=float("inf"))
        if len(flooded) < 5 or largest > 1.0:
            fail(f"{len(flooded)} heartbeats in a flood of {len(sent)} messages "
                 f"({sent[-1][1] - sent[0][0]:.1f} s, {pauses} pauses >= 1 ms), largest "
                 f"interval {largest:.2f} s (expected one at least every 0.5 s)")
        lost = sum(b[0] - a[0] - 1 for a, b in zip(beats, beats[1:]) if b[0] > a[0] + 1)
        print(f"heartbeat: every {idle_interval:.3f} s idle (median of {len(idle)}); every "
              f"{tick_interval:.3f} s on 250 Hz ticks, {len(close)} of {len(ticking)} within "
              f"1 ms of an input (median {median(after) * 1e3:.2f} ms after one); under a "
              f"flood of {len(sent)} messages in {sent[-1][1] - sent[0][0]:.1f} s ({pauses} "
              f"pauses >= 1 ms) {len(flooded)} with intervals up to {largest:.3f} s; {lost} "
              "lost by this receiver")
    finally:
        stop.set()
        rx.join()
        proc.terminate()
        proc.wait(timeout=10)


def processes_commanding(lc, bin_dir, port, mode, hold):
    """The four processes in MODE (stale and hold ticks 2), once 300 OK commands have come,
    and the lists this listener fills: ROBOT_STATE messages, ticks of OK commands, and every
    COMMAND (p.commands)."""
    p = Processes(bin_dir, port, ["--mode", mode, "--hold-ticks", str(hold),
                                  "--stale-ticks", "2", "--command-timeout-ms", "50"])
    states, ok = [], []
    p.commands = []
    lc.subscribe("ROBOT_STATE", lambda c, d: states.append(TYPES[c].decode(d)))

    def on_command(c, d):
        m = TYPES[c].decode(d)
        p.commands.append(m)
        if m.status == ds.command_t.OK:
            ok.append(m.tick)
    lc.subscribe("COMMAND", on_command)
    if not wait_for(lc, lambda: len(ok) >= 300, 120.0):
        p.stop()
        fail(f"only {len(ok)} commands in 120 s (300 before a process is killed or stopped)")
    return p, states, ok


def kill_any(bin_dir, port, name, mode, sig=signal.SIGKILL):
    """Any process killed (SIGKILL) or told to stop (SIGTERM), in either mode: the arm is held
    within the hold ticks (2) of the last command computed from fresh inputs (status OK). The
    command process's watchdog on each input sends zero velocity; the sim stops applying a
    command older than the hold. Every state from tick (last OK command) + hold + 1 on has the
    same x, whatever the load. A command process stopped by SIGTERM sends zero velocity last."""
    lc = lcm_or_skip(port)
    hold = 2
    p, states, ok = processes_commanding(lc, bin_dir, port, mode, hold)
    what = "killed" if sig == signal.SIGKILL else "told to stop"
    try:
        n0 = len(states)
        p.signal(name, sig)
        if p.procs[name].wait(timeout=5) not in (0, -signal.SIGKILL):
            fail(f"{name} {what}: exit {p.procs[name].returncode}")
        if name == "command" and sig == signal.SIGTERM:
            wait_for(lc, lambda: False, 0.2)  # its last message, on its way
            last = p.commands[-1]
            if any(v != 0 for v in last.v) or any(w != 0 for w in last.omega):
                fail(f"the command process's last COMMAND (tick {last.tick}) is not zero: "
                     f"v {list(last.v)}")

        def held():
            first = max(ok) + hold + 1
            return [s for s in states[n0:] if s.tick >= first]
        if not wait_for(lc, lambda: len(held()) >= 20, 60.0):
            fail(f"{name} {what} ({mode}): {len(states) - n0} ticks in 60 s, {len(held())} of "
                 "them past the hold (the sim must go on ticking)")
        tail = held()
        if any(tuple(s.x) != tuple(tail[0].x) for s in tail):
            fail(f"{name} {what} ({mode}): x kept changing from tick {tail[0].tick} (last OK "
                 f"command tick {max(ok)} + hold {hold} + 1)")
        print(f"{name} {what} ({mode}): x constant from tick {tail[0].tick} = last OK command "
              f"{max(ok)} + {hold} + 1, over {len(tail)} ticks")
    finally:
        p.stop()


def stop_any(bin_dir, port, name, mode):
    """SIGSTOP of one process for a second, then SIGCONT: while it is stopped the others hold
    the arm (every state from tick (last OK command) + hold + 1 until the first OK command after
    it has the same x), and then the run resumes (OK commands again, x moving again)."""
    lc = lcm_or_skip(port)
    hold = 2
    p, states, ok = processes_commanding(lc, bin_dir, port, mode, hold)
    try:
        p.signal(name, signal.SIGSTOP)
        wait_for(lc, lambda: False, 1.0)
        a = max(ok)  # the last OK command before the stop (and of ticks in flight at it)
        resumed_at = states[-1].tick  # the sim goes on ticking meanwhile
        p.signal(name, signal.SIGCONT)

        # After SIGCONT the stopped process works off its backlog: commands for ticks the sim
        # has passed, which it must not apply. The run resumes with commands of new ticks.
        def fresh():
            return [t for t in ok if t >= resumed_at]
        if not wait_for(lc, lambda: len(fresh()) >= 100, 60.0):
            fail(f"{name} stopped and continued ({mode}): {len(fresh())} OK commands of new "
                 "ticks in 60 s after SIGCONT (the run must resume)")
        b = min(fresh())
        if b - a < 100:
            fail(f"{name} stopped ({mode}) for 1 s: OK commands from tick {a} to {b}")
        held = [s for s in states if a + hold + 1 <= s.tick <= b]
        if len(held) < 20 or any(tuple(s.x) != tuple(held[0].x) for s in held):
            fail(f"{name} stopped ({mode}): x changed between tick {a} + {hold} + 1 and the "
                 f"first OK command after, {b} ({len(held)} states)")
        after = [tuple(s.x) for s in states if s.tick > b + 1]
        if len(set(after)) < 2:
            fail(f"{name} continued ({mode}): the arm did not move again")
        print(f"stop {name} ({mode}): x held over {len(held)} ticks ({a} + {hold} + 1 .. {b}), "
              f"then {len(fresh())} OK commands and the arm moving again")
    finally:
        p.stop()


def stall(bin_dir, port):
    """SIGSTOP of one process for 1.5 s: the launcher names it, and again when it is back; the
    run then goes on to its end (lockstep: the sim holds the arm while it waits)."""
    lcm_or_skip(port)
    # Long enough to outlast the stall and the heartbeat timeout: a 3 s run of this scene is
    # over in about a second, before the stall could be seen.
    run = launcher(bin_dir, port, ["--scene", "point", "--duration", "30",
                                   "--stop-on-convergence", "0"])
    try:
        pids = children_alive(run)
        time.sleep(0.5)
        os.kill(pids["estimate"], signal.SIGSTOP)
        time.sleep(1.5)
        os.kill(pids["estimate"], signal.SIGCONT)
        rest = run.stderr.read()
        code = run.wait(timeout=120)
    finally:
        if run.poll() is None:
            run.kill()
    if code not in (0, 1) or "FAILED:" in rest:  # 1 without FAILED: not converged
        fail(f"launcher exit {code} after a stall: {rest}")
    if "estimate has sent no heartbeat" not in rest or "estimate is back" not in rest:
        fail(f"the launcher did not name the stalled process: {rest}")
    print("stall: the launcher named the stopped process and its return; the run finished "
          f"(exit {code})")


def forged(bin_dir, port):
    """Messages of another run, a foreign publisher's commands of 100 m/s and its DEFORMATION
    FINAL, sent all through a run of the right run id: the run ends at the command process's
    own FINAL, the arm never moves faster than eq 2 allows, and the drops are counted and
    named."""
    lc = lcm_or_skip(port)
    run_id = 987654321
    with tempfile.TemporaryDirectory() as d:
        log = os.path.join(d, "sim.lcmlog")
        experiment = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                  "config", "beam_curvature_angle_analytic.yaml")
        run = launcher(bin_dir, port, ["--experiment", experiment, "--set", "duration=2",
                                     "--run-id", str(run_id), "--sim-log", log])
        stop = threading.Event()
        sent = {"n": 0}

        def forge():
            cmd = ds.command_t()
            cmd.header = ds.header_t()
            cmd.num_dof, cmd.v, cmd.v_saturated = 3, [100.0, 0.0, 0.0], [0, 0, 0]
            cmd.num_joints, cmd.omega, cmd.omega_saturated = 6, [100.0] * 6, [0] * 6
            fin = ds.deformation_t()
            fin.header = ds.header_t()
            fin.num_features = 2
            fin.y = fin.y_desired = fin.dy = fin.m = fin.ydot = [0.0, 0.0]
            fin.phase = ds.deformation_t.FINAL
            latest = {"tick": 0}
            lc.subscribe("TICK", lambda c, data: latest.update(tick=ds.tick_t.decode(data).tick))
            while not stop.is_set():
                lc.handle_timeout(2)
                for rid, src in ((run_id, 424242), (run_id + 1, 0)):
                    for m, ch in ((cmd, "COMMAND"), (fin, "DEFORMATION")):
                        m.header.run_id, m.header.source = rid, src
                        m.tick = latest["tick"]
                        lc.publish(ch, m.encode())
                        sent["n"] += 1
        t = threading.Thread(target=forge)
        t.start()
        try:
            rest = run.stderr.read()
            code = run.wait(timeout=300)
        finally:
            stop.set()
            t.join()
            if run.poll() is None:
                run.kill()
        if code not in (0, 1) or "FAILED:" in rest:  # 1 without FAILED: not converged
            fail(f"launcher exit {code}: {rest}")
        logged = read_log(log)
        states = [m for m in logged["ROBOT_STATE"] if m.header.run_id == run_id]
        real = [m for m in logged.get("DEFORMATION", [])
                if m.header.run_id == run_id and m.header.source != 424242]
        # Forged FINALs came from the first ticks on: had one been obeyed, the run would have
        # ended before the command process's own FINAL, at the sim's last tick.
        if "ended at the law's final tick" not in rest or not real or \
                real[-1].phase != ds.deformation_t.FINAL or real[-1].tick != states[-1].tick:
            fail(f"the run did not end at the command process's own FINAL (last tick "
                 f"{states[-1].tick}, last real DEFORMATION {real[-1].tick if real else None}, "
                 f"phase {real[-1].phase if real else None}): {rest}")
        ticks = states[-1].tick + 1
        # The experiment's ideal arm: eq 2 is its velocity_limits, 0.05 m/s per axis.
        fastest = max(abs(v) for m in states for v in m.xdot)
        if fastest > 0.05 * (1 + 1e-9):
            fail(f"the arm moved at {fastest} m/s, beyond eq 2's 0.05 m/s")
        if "foreign publisher" not in rest and "not from the command process" not in rest:
            fail(f"no process named the foreign publisher: {rest}")
        if "other run" not in rest:
            fail(f"no process counted the other run's messages: {rest}")
        print(f"forged: {sent['n']} forged messages, the run went its {ticks} ticks to its own "
              f"FINAL, max |xdot| {fastest:.4f} m/s, exit {code}")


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
    elif what == "interrupt-run":
        interrupt_run(bin_dir, port)
    elif what == "decode":
        decode(sys.argv[4])
    elif what.startswith("kill-") and what.count("-") == 2:
        _, name, mode = what.split("-")
        kill_any(bin_dir, port, name, mode)
    elif what.startswith("term-") and what.count("-") == 2:
        _, name, mode = what.split("-")
        kill_any(bin_dir, port, name, mode, signal.SIGTERM)
    elif what.startswith("stop-") and what.count("-") == 2:
        _, name, mode = what.split("-")
        stop_any(bin_dir, port, name, mode)
    elif what == "stall":
        stall(bin_dir, port)
    elif what == "forged":
        forged(bin_dir, port)
    else:
        fail(f"unknown test {what}")


if __name__ == "__main__":
    main()
