#!/usr/bin/env python3
"""The suite's main job (``make demo``): a short simulated session with real nodes, end to end.

It starts the nodes as ``ros2 run`` would (launch-free, through :mod:`pa10_msgs_py.testing`), on a
domain id of its own with localhost-only discovery, records the session as a rosbag2-compatible MCAP
bag, and drives the simulated arm through each command path:

1. ``driver`` (sim backend) and ``ik_service`` come up; the recorder starts.
2. ``solve_ik`` places the flange at the E1 circle's start point at ψ = π/6; the solution is sent as a
   ``joint_trajectory`` (jerk-limited by the driver) and the arm's measured flange is compared with
   the target.
3. A quarter of the E1 circle is streamed through ``command/position`` every 10 ms (IK per sample).
4. The ``servo`` node moves the flange 5 cm along +z with a twist stream, then stops.
5. The recorder stops; the bag is read back and summarised.

It prints a summary table and exits 0 when every stage met its check, 1 otherwise.
Usage: ``scripts/with_env.sh python scripts/demo.py [--out DIR]``.
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import sys
import time

import numpy as np
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pa10_kinematics import arm_angle, fk, load_model
from pa10_kinematics.ik import ik
from pa10_msgs_py import names
from pa10_msgs_py.conversions import (
    fill_joint_state,
    joint_state_arrays,
    matrix_to_pose,
    sec_to_duration,
)
from pa10_msgs_py.msg import DriverState, ServoStatus
from pa10_msgs_py.srv import SetMode, SolveIK
from pa10_msgs_py.testing import RosHarness

#: E1 common setting (thesis_experiments.md): flange "forward", circle centre and radius [m].
R_FORWARD = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
CENTRE = np.array([0.60, 0.0, 0.60])
RADIUS = 0.200
PSI = math.pi / 6


def circle_pose(angle: float) -> np.ndarray:
    """Flange pose on the E1 circle (plane x = 0.60, start at +y, counter-clockwise from +x)."""
    T = np.eye(4)
    T[:3, :3] = R_FORWARD
    T[:3, 3] = CENTRE + RADIUS * np.array([0.0, math.cos(angle), math.sin(angle)])
    return T


def circle_path_error(q: np.ndarray, model) -> float:
    """Distance of the flange point FK(q) from the E1 circle [m] (in-plane radial and out-of-plane)."""
    d = fk(q, model)[:3, 3] - CENTRE
    return float(math.hypot(math.hypot(d[1], d[2]) - RADIUS, d[0]))


def flange_error(q: np.ndarray, T: np.ndarray, model) -> float:
    """Position error of FK(q) against T [m]."""
    return float(np.linalg.norm(fk(q, model)[:3, 3] - T[:3, 3]))


def stage(results: list, name: str, ok: bool, detail: str) -> None:
    """Record and print one stage's outcome."""
    results.append((name, ok, detail))
    print(f'[{"ok" if ok else "FAIL"}] {name}: {detail}', flush=True)


def main() -> int:
    """Run the demo; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='out/demo', help='output folder (bag, summary)')
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bag_dir = out / f'session_{time.strftime("%Y%m%d_%H%M%S")}'
    model = load_model()
    results: list[tuple[str, bool, str]] = []
    t_start = time.monotonic()

    with RosHarness() as ros:
        print(f'ROS domain {ros.domain_id}, localhost-only discovery', flush=True)
        ros.run('pa10_driver', 'driver', parameters={'backend': 'sim'})
        ros.run('pa10_kinematics', 'ik_service')
        states = ros.collect(names.JOINT_STATES, JointState, keep=2000)
        driver_state = ros.collect(names.DRIVER_STATE, DriverState, keep=10)
        first = states.wait_for_message(timeout=30.0, what='the driver to publish joint_states')
        q0, _, _ = joint_state_arrays(first)
        stage(results, 'driver up', True, f'joint_states from {first.header.frame_id or "driver"}, '
              f'ready pose {np.round(np.degrees(q0), 1).tolist()} deg')
        recorder = ros.run('pa10_msgs_py', 'record', arguments=['-o', str(bag_dir)])

        set_mode = ros.client(SetMode, names.SET_MODE)
        solve = ros.client(SolveIK, names.SOLVE_IK)

        # --- 2. IK service + jerk-limited trajectory to the circle's start --------------------
        T_start = circle_pose(0.0)
        req = SolveIK.Request(target=matrix_to_pose(T_start), arm_angle=PSI,
                              arm_angle_mode=SolveIK.Request.FIXED, configuration=0, seed=q0.tolist())
        res = ros.call(solve, req, timeout=20.0)
        if not res.success:
            stage(results, 'solve_ik', False, f'error {res.error_code}: {res.message}')
            return 1
        q_goal = np.array(res.positions)
        stage(results, 'solve_ik', True, f'psi={math.degrees(res.arm_angle):.1f} deg, '
              f'configuration {res.configuration}, FK error {flange_error(q_goal, T_start, model) * 1e3:.2e} mm')
        ros.call(set_mode, SetMode.Request(mode=SetMode.Request.TRAJECTORY))
        traj_pub = ros.publisher(names.JOINT_TRAJECTORY, JointTrajectory, names.TRAJECTORY_QOS)
        ros.wait_for_subscribers(traj_pub, 1)
        traj = JointTrajectory(joint_names=list(model.joint_names))
        traj.points = [JointTrajectoryPoint(positions=q_goal.tolist(), time_from_start=sec_to_duration(4.0))]
        traj_pub.publish(traj)
        t0 = time.monotonic()
        msg = states.wait_for_message(
            lambda m: flange_error(joint_state_arrays(m)[0], T_start, model) < 1e-3
            and max(abs(v) for v in m.velocity) < 1e-3, timeout=30.0, what='the arm to reach the circle start')
        err = flange_error(joint_state_arrays(msg)[0], T_start, model)
        stage(results, 'joint_trajectory', err < 1e-3,
              f'reached in {time.monotonic() - t0:.2f} s, flange error {err * 1e3:.3f} mm')

        # --- 3. a quarter of the E1 circle through command/position ---------------------------
        ros.call(set_mode, SetMode.Request(mode=SetMode.Request.POSITION))
        pos_pub = ros.publisher(names.COMMAND_POSITION, JointState, names.COMMAND_PUB_QOS)
        ros.wait_for_subscribers(pos_pub, 1)
        seed = q_goal
        errors, path_errors = [], []
        period = 0.010  # [s] the thesis's sample time
        n = 250  # 2.5 s: a quarter turn of the 10 s circle
        next_t = time.monotonic()
        for k in range(1, n + 1):
            T = circle_pose(2 * math.pi * k / 1000)
            seed = ik(T, PSI, (1, 1, 1), seed=seed, model=model)
            sample = fill_joint_state(JointState(), position=seed)
            sample.header.stamp = ros.node.get_clock().now().to_msg()  # dates the sample for the driver
            pos_pub.publish(sample)
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))  # paces a command stream, not a wait
            last = states.last
            if last is not None:
                q_last = joint_state_arrays(last)[0]
                errors.append(flange_error(q_last, T, model))
                path_errors.append(circle_path_error(q_last, model))
        T_end = circle_pose(2 * math.pi * n / 1000)
        msg = states.wait_for_message(lambda m: flange_error(joint_state_arrays(m)[0], T_end, model) < 1e-4
                                      and max(abs(v) for v in m.velocity) < 1e-3,
                                      timeout=10.0, what='the arm to come to rest at the quarter-circle end')
        lag = max(errors) if errors else float('nan')
        path = max(path_errors) if path_errors else float('nan')
        final = flange_error(joint_state_arrays(msg)[0], T_end, model)
        stage(results, 'command/position circle', final < 1e-4,
              f'{n} samples at 100 Hz, path error max {path * 1e3:.2f} mm (behind the newest sample by at most '
              f'{lag * 1e3:.1f} mm: the start from rest), at rest {final * 1e3:.4f} mm, '
              f'arm angle {math.degrees(arm_angle(joint_state_arrays(msg)[0], model)):.2f} deg')

        # --- 4. servo: 5 cm up along +z ------------------------------------------------------
        ros.run('pa10_kinematics', 'servo')
        status = ros.collect(names.SERVO_STATUS, ServoStatus, keep=50)
        # ready when it has joint states (IDLE), not merely up (NO_JOINT_STATE until the first arrives)
        status.wait_for_message(lambda m: m.code == ServoStatus.IDLE, timeout=30.0, what='the servo node ready (IDLE)')
        ros.call(set_mode, SetMode.Request(mode=SetMode.Request.VELOCITY))
        twist_pub = ros.publisher(names.SERVO_TWIST, TwistStamped, names.COMMAND_PUB_QOS)
        ros.wait_for_subscribers(twist_pub, 1)
        p_before = fk(joint_state_arrays(states.last)[0], model)[:3, 3]
        speed, duration = 0.05, 1.0  # [m/s], [s]
        t0 = time.monotonic()
        next_t = t0
        while time.monotonic() - t0 < duration:
            tw = TwistStamped()
            tw.header.stamp = ros.node.get_clock().now().to_msg()
            tw.header.frame_id = names.BASE_FRAME
            tw.twist.linear.z = speed
            twist_pub.publish(tw)
            next_t += 0.01
            time.sleep(max(0.0, next_t - time.monotonic()))  # paces a 100 Hz command stream
        msg = states.wait_for_message(lambda m: max(abs(v) for v in m.velocity) < 1e-3, timeout=10.0,
                                      what='the arm to stop after the twist stream ended')
        p_after = fk(joint_state_arrays(msg)[0], model)[:3, 3]
        dz = p_after[2] - p_before[2]
        side = float(np.linalg.norm((p_after - p_before)[:2]))
        stage(results, 'servo twist', abs(dz - speed * duration) < 0.01 and side < 1e-3,
              f'moved {dz * 1e3:.1f} mm up (commanded {speed * duration * 1e3:.0f}), {side * 1e3:.3f} mm sideways, '
              f'last status {status.last.code if status.last else "-"}')

        ds = driver_state.last
        if ds is not None:
            # Timing is reported, not judged: on a shared machine running every node of the demo at
            # once it says more about the machine than about the code (bench/ measures it).
            results.append(('driver loop (info)', True,
                            f'{ds.cycles} cycles, {ds.missed_cycles} missed (longest run '
                            f'{ds.max_consecutive_missed}), period p99 {ds.period_p99 * 1e3:.3f} ms, '
                            f'commands rejected {ds.commands_rejected}'))
            print(f'[info] driver loop: {results[-1][2]}', flush=True)

        # --- 5. stop the recorder and read the bag back ---------------------------------------
        recorder.stop()
    try:
        from pa10_msgs_py.bag import BagReader

        with BagReader(bag_dir) as bag:
            topics = bag.topics
            total = bag.message_count
        js = topics.get('/' + names.JOINT_STATES)
        stage(results, 'bag', js is not None and js.message_count > 0,
              f'{bag_dir}: {total} messages on {len(topics)} topics '
              f'({js.message_count if js else 0} joint_states)')
    except Exception as exc:  # noqa: BLE001 - reported as a failed stage
        stage(results, 'bag', False, f'{type(exc).__name__}: {exc}')

    print('\nPA10 suite demo summary')
    print(f'{"stage":<26} {"result":<6} detail')
    for name, ok, detail in results:
        print(f'{name:<26} {"ok" if ok else "FAIL":<6} {detail}')
    print(f'total {time.monotonic() - t_start:.1f} s; outputs in {out}{os.sep}')
    return 0 if all(ok for _, ok, _ in results) else 1


if __name__ == '__main__':
    sys.exit(main())
