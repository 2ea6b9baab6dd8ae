#!/usr/bin/env python3
"""Decodes the log of write_sample_log with Python's lcm.EventLog and the generated Python
types, and checks every field against the numbers of samples.hpp."""

import sys

import lcm
import deformservo as ds

HEADER_UTIME = 1_700_000_000_000_000


def check(cond, what):
    if not cond:
        raise AssertionError(what)


def close(a, b):
    return len(a) == len(b) and all(abs(x - y) < 1e-12 for x, y in zip(a, b))


def header(msg, base):
    check(msg.header.utime == HEADER_UTIME + base, f"header.utime {msg.header.utime}")
    check(msg.header.seq == 0, f"header.seq {msg.header.seq} (first of its publisher)")
    check(msg.header.run_id == 4242, f"header.run_id {msg.header.run_id} (the bus's identity)")
    check(msg.header.source == 4343, f"header.source {msg.header.source} (the bus's identity)")


def robot_state(m):
    header(m, 1)
    check(m.tick == 11, "tick")
    check(m.num_joints == 6 and close(m.q, [0.11, 0.12, 0.13, 0.14, 0.15, 0.16]), "q")
    check(close(m.qdot, [-0.21, -0.22, -0.23, -0.24, -0.25, -0.26]), "qdot")
    check(m.num_dof == 3 and close(m.x, [0.31, 0.32, 0.33]), "x")
    check(close(m.xdot, [-0.41, -0.42, -0.43]), "xdot")
    check(close(m.ee_position, [0.51, 0.52, 0.53]), "ee_position")
    check(close(m.ee_orientation, [0.5, -0.5, 0.5, 0.5]), "ee_orientation (w, x, y, z)")


def camera_image(m):
    header(m, 2)
    check(m.tick == 12 and m.capture_utime == 1_700_000_000_000_222, "tick, capture_utime")
    check((m.width, m.height, m.encoding) == (5, 3, ds.camera_image_t.GRAY8), "size, encoding")
    check(m.size == 15 and bytes(m.data) == bytes((17 * i + 3) % 256 for i in range(15)), "data")


def markers_truth(m):
    header(m, 3)
    check(m.tick == 13 and m.num_markers == 2, "tick, num_markers")
    check(close(m.r[0], [1.1, 1.2, 1.3]) and close(m.r[1], [2.1, 2.2, 2.3]), "r")
    check(close(m.s[0], [301.5, 202.5]) and close(m.s[1], [303.5, 204.5]), "s")
    check(list(m.visible) == [1, 0], "visible")


def feature_points(m):
    header(m, 4)
    check(m.tick == 14 and m.capture_utime == 1_700_000_000_000_444, "tick, capture_utime")
    check(m.num_markers == 3, "num_markers")
    check([list(p) for p in m.s] == [[10.5, 20.5], [30.5, 40.5], [50.5, 60.5]], "s")
    check(list(m.valid) == [1, 0, 1], "valid")


def jacobian(m):
    header(m, 5)
    check(m.tick == 15 and m.capture_utime == 1_700_000_000_000_555, "tick, capture_utime")
    check(m.estimator == "broyden" and m.num_dof == 3, "estimator, num_dof")
    check(m.point_rows == 4, "point_rows")
    check([list(r) for r in m.point_jacobian] == [[3 * r + c + 1 for c in range(3)]
                                                  for r in range(4)], "point_jacobian")
    check(m.deformation_rows == 2, "deformation_rows")
    check([list(r) for r in m.deformation_jacobian] == [[-1, -2, -3], [-4, -5, -6]],
          "deformation_jacobian")


def command(m):
    header(m, 6)
    check(m.tick == 16 and m.num_dof == 3 and close(m.v, [0.061, -0.062, 0.063]), "v")
    check(list(m.v_saturated) == [1, 0, 1], "v_saturated")
    check(m.num_joints == 6 and close(m.omega, [0.71, 0.72, 0.73, 0.74, 0.75, 0.76]), "omega")
    check(list(m.omega_saturated) == [0, 1, 0, 0, 1, 1], "omega_saturated")
    check(m.status == ds.command_t.STALE_INPUT, "status")


def deformation(m):
    header(m, 7)
    check(m.tick == 17 and m.num_features == 2, "tick, num_features")
    for name, want in (("y", [1.1, 1.2]), ("y_desired", [2.1, 2.2]), ("dy", [-1.0, -1.01]),
                       ("m", [3.1, 3.2]), ("ydot", [4.1, 4.2])):
        check(close(getattr(m, name), want), name)


def tick(m):
    header(m, 8)
    check((m.tick, m.sim_utime, m.period_us) == (18, 72_000, 4000), "tick, sim_utime, period")
    check(m.mode == ds.tick_t.REALTIME, "mode")


def status(m):
    header(m, 9)
    check((m.process, m.pid, m.state) == ("estimate", 4242, ds.status_t.FAILED), "who, state")
    check((m.tick, m.deadline_misses, m.messages_dropped) == (19, 3, 5), "counters")
    check(m.detail == "inputs stale", "detail")


CHANNELS = {
    "TICK": (ds.tick_t, tick),
    "ROBOT_STATE": (ds.robot_state_t, robot_state),
    "CAMERA_IMAGE": (ds.camera_image_t, camera_image),
    "MARKERS_TRUTH": (ds.markers_truth_t, markers_truth),
    "FEATURE_POINTS": (ds.feature_points_t, feature_points),
    "JACOBIAN": (ds.jacobian_t, jacobian),
    "COMMAND": (ds.command_t, command),
    "DEFORMATION": (ds.deformation_t, deformation),
    "STATUS": (ds.status_t, status),
}


def main(path):
    seen = []
    for event in lcm.EventLog(path, "r"):
        lcm_type, checker = CHANNELS[event.channel]
        try:
            checker(lcm_type.decode(event.data))
        except AssertionError as e:
            raise SystemExit(f"read_log: {event.channel}: wrong {e}")
        seen.append(event.channel)
        check(event.timestamp == 4000 * len(seen), f"{event.channel}: timestamp {event.timestamp}")
    missing = set(CHANNELS) - set(seen)
    if missing or len(seen) != len(CHANNELS):
        raise SystemExit(f"read_log: channels missing {sorted(missing)}, read {seen}")
    print(f"read_log: {len(seen)} events decoded and checked: {' '.join(seen)}")


if __name__ == "__main__":
    main(sys.argv[1])
