#!/usr/bin/env python3
"""Benchmark of the servo: compute time per cycle, loop period, and twist → driver-command latency.

1. Compute per cycle (ROS-free, in this process), median and p99 over ``--cycles`` cycles of a
   twist command from a bent pose, side by side (the two servo modes in turns of 100 cycles):
   * the servo core, ``normal`` mode (``Servo.step``: kinematics, DLS with the arm-angle null space,
     condition number, limits, smoothing, anti-drift);
   * the servo core, ``thesis`` mode;
   * the thesis's plain cycle written directly: ``jacobian(q)`` then ``Jᵀ (J Jᵀ)⁻¹ v`` and an Euler
     step (numpy solve), and the same with ``numpy.linalg.pinv``;
   * parts: ``servo_kinematics`` (pose, J, ψ, J_ψ in one pass) vs ``frames()``; ``dls_velocity``.
2. Through DDS (``--no-ros`` skips it), the ``servo`` executable with the simulated driver: the
   latency from a twist's header stamp to the first ``command/velocity`` it causes (the servo idle
   before each twist): when the command reached a DDS reader (the middleware's reception
   timestamp: where the driver's subscription receives it, before any executor), when a Python
   callback in this process ran, and the part up to the start of the servo cycle that answers (the
   command's stamp minus one period); ``--rounds`` rounds per mode; and the servo loop's period
   and compute statistics as the node logs them.

Timing on a shared machine is pessimistic. Prints a table; exits 0.
Usage: ``scripts/with_env.sh python bench/bench_servo.py [--cycles N] [--rounds N] [--no-ros]``.
"""

from __future__ import annotations

import argparse
import re
import sys
import time

import numpy as np

from pa10_kinematics import frames, jacobian, load_model
from pa10_kinematics.servo import CommandKind, Servo, ServoCommand, ServoParams, dls_velocity
from pa10_kinematics.servo_kinematics import servo_kinematics

#: The servo's period at its default rate (500 Hz) [s].
SERVO_PERIOD = 0.002


def stats(samples: list[float]) -> tuple[float, float]:
    a = np.asarray(samples) * 1e6
    return float(np.median(a)), float(np.percentile(a, 99))


def compute_bench(cycles: int) -> list[tuple[str, float, float]]:
    m = load_model()
    q0 = np.radians([10.0, 40.0, 20.0, 70.0, -30.0, 60.0, 15.0])
    v = np.array([0.0, 0.02, 0.01, 0.0, 0.0, 0.0])
    rows = []
    # Both modes in turns of 100 cycles, so that the load of a shared machine falls on both alike.
    modes = ('normal', 'thesis')
    servos = {mode: Servo(ServoParams(mode=mode), m) for mode in modes}
    times: dict[str, list[float]] = {mode: [] for mode in modes}
    for s in servos.values():
        s.reset(q0)
    for start in range(0, cycles, 100):
        for mode, s in servos.items():
            ts = times[mode]
            for i in range(start, min(start + 100, cycles)):
                cmd = ServoCommand(kind=CommandKind.TWIST, stamp=i * 0.002, twist=v)
                t0 = time.perf_counter()
                s.step(cmd, i * 0.002)
                ts.append(time.perf_counter() - t0)
    for mode in modes:
        rows.append((f'servo core, {mode} mode (Servo.step)', *stats(times[mode])))
    for name, inv in (('thesis cycle: jacobian + J^T solve(J J^T, v) + Euler', 'solve'),
                      ('thesis cycle: jacobian + pinv(J) v + Euler', 'pinv')):
        q = q0.copy()
        ts = []
        for _ in range(cycles):
            t0 = time.perf_counter()
            J = jacobian(q, m)
            qd = J.T @ np.linalg.solve(J @ J.T, v) if inv == 'solve' else np.linalg.pinv(J) @ v
            q = q + 0.002 * qd
            ts.append(time.perf_counter() - t0)
        rows.append((name, *stats(ts)))
    for name, fn in (('part: servo_kinematics (pose, J, psi, J_psi)', lambda: servo_kinematics(q0, m)),
                     ('part: kinematics.frames (pose chain only)', lambda: frames(q0, m))):
        ts = []
        for _ in range(cycles):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        rows.append((name, *stats(ts)))
    k = servo_kinematics(q0, m)
    ts = []
    for _ in range(cycles):
        t0 = time.perf_counter()
        dls_velocity(k.J, v, 0.02, 0.02, k.J_psi, 0.0)
        ts.append(time.perf_counter() - t0)
    rows.append(('part: dls_velocity with the arm-angle null space', *stats(ts)))
    return rows


def latency_bench(rounds: int, mode: str) -> tuple[list[float], list[float], list[float], str]:
    """Twist stamp -> first command: at a DDS reader (its reception timestamp), at a Python
    callback, and up to the start of the servo cycle that answers (from the command's stamp)."""
    import threading

    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import JointState

    from pa10_msgs_py import names
    from pa10_msgs_py.conversions import time_to_ns
    from pa10_msgs_py.msg import ServoStatus
    from pa10_msgs_py.testing import RosHarness

    lat, at_reader, to_cycle = [], [], []
    with RosHarness() as ros:
        ros.run('pa10_driver', 'driver')
        servo = ros.run('pa10_kinematics', 'servo', parameters={'mode': mode})
        status = ros.collect(names.SERVO_STATUS, ServoStatus, keep=5)
        cmds = ros.collect(names.COMMAND_VELOCITY, JointState, qos=names.COMMAND_QOS, keep=5)
        # The reception timestamp the middleware puts on each sample (system clock, as the stamps):
        # when the command reached a reader such as the driver's, before any executor ran.
        received: list[int] = []
        lock = threading.Lock()

        def on_command(_msg, info) -> None:
            with lock:
                received.append(int(info['received_timestamp']))
        ros.node.create_subscription(JointState, names.COMMAND_VELOCITY, on_command, names.COMMAND_QOS)
        status.wait_for(lambda ms: bool(ms) and ms[-1].code == ServoStatus.IDLE, 60.0, 'servo idle')
        pub = ros.publisher(names.SERVO_TWIST, TwistStamped, names.COMMAND_PUB_QOS)
        ros.wait_for_subscribers(pub, 1, 30.0)
        clock = ros.node.get_clock()
        for _ in range(rounds):
            # Idle: no command/velocity for 0.3 s (the servo stopped publishing after the halt).
            ros.wait_until(lambda: cmds.last is None or time.monotonic() - cmds.receive_times[-1] > 0.3, 10.0,
                           'servo idle')
            cmds.clear()
            with lock:
                received.clear()
            # Stream twists as a client would (every 2 ms, each stamped when sent) until the first
            # command arrives; the latency counts from the first twist's stamp (a dropped first
            # twist counts against the servo).
            first_ns = None
            deadline = time.monotonic() + 5.0
            while cmds.last is None and time.monotonic() < deadline:
                m = TwistStamped()
                m.header.frame_id = names.BASE_FRAME
                m.twist.linear.z = 0.001
                m.header.stamp = clock.now().to_msg()
                first_ns = time_to_ns(m.header.stamp) if first_ns is None else first_ns
                pub.publish(m)
                time.sleep(0.002)  # the client's publishing period
            if cmds.last is None:
                continue
            arrival = cmds.receive_times[0]
            arrival_ns = clock.now().nanoseconds - int((time.monotonic() - arrival) * 1e9)
            lat.append((arrival_ns - first_ns) * 1e-9)
            with lock:
                if received:
                    at_reader.append((received[0] - first_ns) * 1e-9)
            # The command's stamp is the time its position is for, one servo period after its cycle.
            to_cycle.append((time_to_ns(cmds.snapshot()[0].header.stamp) - first_ns) * 1e-9 - SERVO_PERIOD)
        log = servo.output()
    servo_log = log
    stat_lines = re.findall(r'loop: .*', servo_log)
    loop = stat_lines[-1] if stat_lines else 'no loop statistics logged (run shorter than 10 s)'
    return lat, at_reader, to_cycle, loop


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--cycles', type=int, default=3000)
    ap.add_argument('--rounds', type=int, default=30)
    ap.add_argument('--no-ros', action='store_true')
    args = ap.parse_args(argv)
    print(f'compute per cycle ({args.cycles} cycles):')
    print(f'  {"":58s} {"median [us]":>12s} {"p99 [us]":>10s}')
    for name, med, p99 in compute_bench(args.cycles):
        print(f'  {name:58s} {med:12.1f} {p99:10.1f}')
    if not args.no_ros:
        for mode in ('normal', 'thesis'):
            lat, at_reader, to_cycle, loop = latency_bench(args.rounds, mode)
            a, r, c = (np.asarray(x) * 1e3 for x in (lat, at_reader, to_cycle))
            print(f'twist stamp -> command/velocity, servo {mode} mode ({len(a)} rounds): at a DDS reader median '
                  f'{np.median(r):.2f} ms, p90 {np.percentile(r, 90):.2f} ms, max {r.max():.2f} ms; at a Python '
                  f'callback median {np.median(a):.2f} ms, p90 {np.percentile(a, 90):.2f} ms; up to the start of '
                  f'the cycle that answers: median {np.median(c):.2f} ms')
            print(f'  servo {loop}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
