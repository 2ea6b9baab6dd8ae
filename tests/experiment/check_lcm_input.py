#!/usr/bin/env python3
"""tools/plot_run.py on an LCM log: writes a trace.csv's servo phase as the run's channels
(TICK, ROBOT_STATE, FEATURE_POINTS at every other tick, COMMAND, DEFORMATION) to a log,
reads it back with plot_run.read_lcm and compares with plot_run.read_csv, then plots it.

usage: check_lcm_input.py PLOT_RUN_DIR TRACE_CSV LCMTYPES_DIR OUT_DIR
"""

import os
import sys

import numpy as np


def fail(what):
    print("FAIL: check_lcm_input:", what)
    sys.exit(1)


def check(ok, what):
    """An explicit check: `assert` is a no-op under python -O."""
    if not ok:
        fail(what)


def main(tools, trace, lcmtypes, out):
    sys.path.insert(0, tools)
    import plot_run as pr

    lcm, ds = pr.import_lcm(lcmtypes)
    run = pr.read_csv(trace).select("servo")
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, "run.lcmlog")
    log = lcm.EventLog(path, "w", overwrite=True)
    for n in range(len(run.t)):
        utime = int(round(run.t[n] * 1e6))

        def header(msg):
            msg.header = ds.header_t()
            msg.header.utime, msg.header.seq = utime, n
            msg.tick = n
            return msg

        tick = header(ds.tick_t())
        tick.sim_utime, tick.period_us, tick.mode = utime, 4000, ds.tick_t.LOCKSTEP
        state = header(ds.robot_state_t())
        state.num_joints, state.q, state.qdot = 0, [], []
        state.num_dof, state.x, state.xdot = 3, list(run.x[n]), [0.0] * 3
        state.ee_position, state.ee_orientation = list(run.x[n]), [1.0, 0.0, 0.0, 0.0]
        cmd = header(ds.command_t())
        cmd.num_dof, cmd.v, cmd.v_saturated = 3, list(run.v[n]), [0] * 3
        cmd.num_joints, cmd.omega, cmd.omega_saturated = 0, [], []
        cmd.status = ds.command_t.OK
        d = header(ds.deformation_t())
        d.num_features = run.h
        d.y, d.dy, d.m, d.ydot = list(run.y[n]), list(run.dy[n]), list(run.m[n]), list(run.ydot[n])
        d.y_desired = list(run.y[n] - run.dy[n])
        msgs = [("TICK", tick), ("ROBOT_STATE", state), ("COMMAND", cmd), ("DEFORMATION", d)]
        if n % 2 == 0:  # the camera is slower than the loop: the reader holds the last frame
            f = header(ds.feature_points_t())
            f.capture_utime, f.num_markers = utime, run.k
            f.s = [list(run.s[n, 2 * i:2 * i + 2]) for i in range(run.k)]
            f.valid = [1] * run.k
            msgs.insert(2, ("FEATURE_POINTS", f))
        for channel, msg in msgs:
            log.write_event(utime, channel, msg.encode())
    log.close()

    back = pr.read_run(path, lcmtypes)
    t0 = run.t[0]
    check(np.allclose(back.t, run.t - t0, atol=1e-6), "time: the log's t differs from the trace's")
    for name in ("x", "v", "y", "dy", "ydot", "m"):
        check(np.array_equal(getattr(back, name), getattr(run, name)),
              f"{name}: the log's values differ from the trace's")
    check(np.array_equal(back.s[0::2], run.s[0::2]), "s at the frames differs from the trace's")
    check(np.array_equal(back.s[1::2], run.s[0::2][:len(back.s[1::2])]),
          "s held between frames is not the last frame's")
    paths = pr.plot_run(back, out, "from LCM log", 1.0)
    check(len(paths) == 6 and all(os.path.getsize(p) > 10000 for p in paths),
          "expected 6 plots of more than 10000 bytes, got "
          f"{[(p, os.path.getsize(p) if os.path.exists(p) else 'missing') for p in paths]}")
    print(f"check_lcm_input: {len(run.t)} ticks read back from {path}; ok")


if __name__ == "__main__":
    if len(sys.argv) != 5:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
