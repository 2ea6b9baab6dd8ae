#!/usr/bin/env python3
"""Publishes made-up values on every deformservo channel at a few Hz, to try lcm-spy or
lcm-logger without a running system.

usage: PYTHONPATH=build/lcmtypes/python /opt/deformservo/venv/bin/python3 \\
           tools/publish-samples.py [--lcm-url URL] [--seconds S] [--hz HZ]
"""

import argparse
import math
import os
import time

import lcm
import deformservo as ds

K, H, G = 6, 3, 6  # markers, features, joints


def header(msg, seq):
    msg.header.utime = int(time.time() * 1e6)
    msg.header.seq = seq


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lcm-url", default="udpm://239.255.76.67:7667?ttl=0")
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--hz", type=float, default=20.0)
    a = p.parse_args()
    bus = lcm.LCM(a.lcm_url)
    t0 = time.time()
    seq = 0
    while time.time() - t0 < a.seconds:
        t = seq / a.hz
        w = 0.02 * math.sin(t)

        tick = ds.tick_t()
        header(tick, seq)
        tick.tick, tick.sim_utime, tick.period_us = seq, int(t * 1e6), 4000
        tick.mode = ds.tick_t.LOCKSTEP
        bus.publish("TICK", tick.encode())

        rs = ds.robot_state_t()
        header(rs, seq)
        rs.tick, rs.num_joints, rs.num_dof = seq, G, 3
        rs.q = [0.1 * j + w for j in range(G)]
        rs.qdot = [0.02 * math.cos(t)] * G
        rs.x = [0.4 + w, 0.0, 0.3]
        rs.xdot = [0.02 * math.cos(t), 0.0, 0.0]
        rs.ee_position = [0.4 + w, 0.0, 0.3]
        rs.ee_orientation = [1.0, 0.0, 0.0, 0.0]
        bus.publish("ROBOT_STATE", rs.encode())

        img = ds.camera_image_t()
        header(img, seq)
        img.tick, img.capture_utime, img.width, img.height = seq, rs.header.utime, 64, 48
        img.encoding = ds.camera_image_t.GRAY8
        img.data = bytes((x + y + seq) % 256 for y in range(48) for x in range(64))
        img.size = len(img.data)
        bus.publish("CAMERA_IMAGE", img.encode())

        s = [[300.0 + 20 * i + 100 * w, 240.0 + 5 * i] for i in range(K)]
        mt = ds.markers_truth_t()
        header(mt, seq)
        mt.tick, mt.num_markers = seq, K
        mt.r = [[0.4 + 0.02 * i + w, 0.0, 0.1] for i in range(K)]
        mt.s, mt.visible = s, [1] * K
        bus.publish("MARKERS_TRUTH", mt.encode())

        fp = ds.feature_points_t()
        header(fp, seq)
        fp.tick, fp.capture_utime, fp.num_markers = seq, img.capture_utime, K
        fp.s, fp.valid = s, [1] * (K - 1) + [seq % 2]
        bus.publish("FEATURE_POINTS", fp.encode())

        j = ds.jacobian_t()
        header(j, seq)
        j.tick, j.capture_utime, j.estimator, j.num_dof = seq, img.capture_utime, "perspective", 3
        j.point_rows, j.deformation_rows = 2 * K, H
        j.point_jacobian = [[900.0 + r, 10.0 * r, 100.0 * w] for r in range(2 * K)]
        j.deformation_jacobian = [[1.0 + w, 0.1, 0.0], [0.0, 2.0, 0.1], [0.0, 0.0, 3.0]]
        bus.publish("JACOBIAN", j.encode())

        c = ds.command_t()
        header(c, seq)
        c.tick, c.num_dof, c.num_joints = seq, 3, G
        c.v = [0.02 * math.cos(t), 0.0, -0.01]
        c.v_saturated = [0, 0, 1]
        c.omega = [0.05 * math.cos(t + j) for j in range(G)]
        c.omega_saturated = [0] * G
        c.status = ds.command_t.OK
        bus.publish("COMMAND", c.encode())

        d = ds.deformation_t()
        header(d, seq)
        d.tick, d.num_features = seq, H
        d.y = [0.7 * math.exp(-0.1 * t), 0.4 * math.exp(-0.1 * t), 0.1]
        d.y_desired = [0.0, 0.0, 0.1]
        d.dy = [y - yd for y, yd in zip(d.y, d.y_desired)]
        d.m = [-0.1 * v for v in d.dy]
        d.ydot = [-0.1 * v for v in d.dy]
        bus.publish("DEFORMATION", d.encode())

        if seq % int(max(a.hz, 1)) == 0:
            st = ds.status_t()
            header(st, seq)
            st.process, st.pid, st.state = "publish-samples", os.getpid(), ds.status_t.RUNNING
            st.tick, st.deadline_misses, st.messages_dropped, st.detail = seq, 0, 0, ""
            bus.publish("STATUS", st.encode())

        seq += 1
        time.sleep(max(0.0, t0 + seq / a.hz - time.time()))


if __name__ == "__main__":
    main()
