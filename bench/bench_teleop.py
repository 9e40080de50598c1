#!/usr/bin/env python3
"""Benchmark of the teleop bridge: processing per sample, and device sample → PA10 command latency.

1. Processing per device sample (ROS-free, in this process): the bridge core's validation, filter,
   mapping, step cap and state machine for an engaged stylus drawing the E2 circle (position mode;
   rate and hybrid modes too), against the thesis's per-sample work, the analytic IK of the sample
   (``pa10_kinematics.ik``, FIXED arm angle, seeded with the previous solution) and the limit-aware
   ``solve_ik`` that ``ik_service`` runs per request; in turns of 200 samples so that load falls on
   all alike.
2. Through DDS (``--no-ros`` skips it), the simulated Omni (CRTK profile, 500 Hz, sample-time
   stamps) drawing the circle into the bridge, each path in turns (``--rounds`` rounds of
   ``--seconds`` s each):
   * ``servo_pose`` (the default): bridge → ``servo/pose`` → servo → ``command/velocity`` → driver;
   * ``ik_position`` (the thesis's method): bridge → ``solve_ik`` (``ik_service``) → ``command/position``
     → driver.
   The latency from the device sample's stamp to the PA10 command is measured at a DDS reader (the
   middleware's reception time): for ``ik_position`` the ``command/position`` that carries the
   sample's stamp; for ``servo_pose`` the bridge's ``servo/pose`` (stamped with its sample), and the
   first servo ``command/velocity`` received after it (the PA10 command that includes the sample).

Prints the tables and writes ``bench/results/bench_teleop.json``; exits 0.
Usage: ``scripts/with_env.sh python -P bench/bench_teleop.py [--samples N] [--rounds N] [--seconds S] [--no-ros]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from pa10_kinematics import fk, ik, load_model, solve_ik
from pa10_kinematics.paths import FORWARD_ROTATION, WORKSPACE_CENTRE
from pa10_teleop.bridge import Bridge, BridgeParams, DeviceSample
from pa10_teleop.scripted import CircleScript

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, 'bench', 'results')
DT = 0.002  # device period [s]
#: The bridge's stale-stream timeout in the DDS rounds: at the default 50 ms, stalls of this shared
#: machine under load (50-350 ms measured) disengage a round after a few hundred samples.
STALE_TIMEOUT = 1.0


def robot_start(model) -> tuple[np.ndarray, np.ndarray]:
    """The E2 start: flange forward at c + (0, 0.2, 0), ψ = 30°."""
    T = np.eye(4)
    T[:3, :3] = FORWARD_ROTATION
    T[:3, 3] = np.array(WORKSPACE_CENTRE) + [0.0, 0.2, 0.0]
    q = ik(T, math.radians(30.0), model=model)
    return fk(q, model), q


def engaged_core(mode: str, T0: np.ndarray) -> tuple[Bridge, float]:
    b = Bridge(BridgeParams(mode=mode, scale=(4.0, 4.0, 4.0)))
    b.robot_status(True, '', '')
    t = 100.0
    b.robot(T0, 0.5, t)
    b.sample(DeviceSample(t, np.array([0.0, 0.05, 0.0]), np.eye(3)), t)
    b.step(t)
    b.request(engage=True)
    for _ in range(2):
        t += DT
        b.robot(T0, 0.5, t)
        b.sample(DeviceSample(t, np.array([0.0, 0.05, 0.0]), np.eye(3)), t)
        b.step(t)
    return b, t


def stats(samples) -> tuple[float, float]:
    a = np.asarray(samples) * 1e6
    return float(np.median(a)), float(np.percentile(a, 99))


def processing_bench(n: int) -> list[dict]:
    """Per-sample compute of the bridge core against the thesis's per-sample IK [µs]."""
    model = load_model()
    T0, q0 = robot_start(model)
    circle = CircleScript()
    cores = {m: engaged_core(m, T0) for m in ('position', 'rate', 'hybrid')}
    times: dict[str, list[float]] = {f'bridge core, {m} mode': [] for m in cores}
    times['thesis per sample: analytic ik (FIXED psi, seeded)'] = []
    times['thesis per sample: solve_ik as ik_service runs it'] = []
    seed = q0.copy()
    R = np.eye(3)
    for start in range(0, n, 200):
        for mode, (b, t0) in cores.items():
            ts = times[f'bridge core, {mode} mode']
            for i in range(start, min(start + 200, n)):
                t = t0 + (i + 1) * DT
                p = circle.position(i * DT) + [0.0, 0.0, 0.0]
                c0 = time.perf_counter()
                b.sample(DeviceSample(t, p, R), t)
                b.step(t)
                ts.append(time.perf_counter() - c0)
                b.robot(T0, 0.5, t)
        for i in range(start, min(start + 200, n)):
            T = T0.copy()
            T[:3, 3] = T0[:3, 3] + 4.0 * (circle.position(i * DT) - [0.0, 0.05, 0.0])
            c0 = time.perf_counter()
            seed = ik(T, math.radians(30.0), seed=seed, model=model)
            times['thesis per sample: analytic ik (FIXED psi, seeded)'].append(time.perf_counter() - c0)
            c0 = time.perf_counter()
            solve_ik(T, psi=math.radians(30.0), configuration=0, seed=seed, model=model)
            times['thesis per sample: solve_ik as ik_service runs it'].append(time.perf_counter() - c0)
    rows = []
    for name, ts in times.items():
        med, p99 = stats(ts)
        rows.append({'what': name, 'median_us': med, 'p99_us': p99, 'samples': len(ts)})
    return rows


def latency_round(output: str, seconds: float) -> dict:
    """One DDS round of one path; latencies [ms] from the device sample stamp to the PA10 command."""
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool, Trigger

    from pa10_msgs_py import names
    from pa10_msgs_py.conversions import time_to_ns
    from pa10_msgs_py.msg import TeleopStatus
    from pa10_msgs_py.testing import RosHarness

    model = load_model()
    _, q0 = robot_start(model)
    with RosHarness(check_exit_codes=False) as ros:
        ros.run('pa10_driver', 'driver', parameters={'initial_positions': [float(x) for x in q0]})
        if output == 'ik_position':
            ros.run('pa10_kinematics', 'ik_service', parameters={'publish_kinematic_state': False})
        else:
            ros.run('pa10_kinematics', 'servo', parameters={'joint_state_timeout': 2.0})
        ros.run('pa10_teleop', 'omni_sim', parameters={'script': 'pa10_circle', 'autostart': False})
        ros.run('pa10_teleop', 'omni_bridge', parameters={'output': output, 'scale': [4.0, 4.0, 4.0],
                                                          'stale_timeout': STALE_TIMEOUT})
        status = ros.collect(names.TELEOP_STATUS, TeleopStatus, keep=100)
        topic, mtype = (names.COMMAND_POSITION, JointState) if output == 'ik_position' else (names.SERVO_POSE,
                                                                                              PoseStamped)
        cmd = ros.collect(topic, mtype, with_info=True)
        vel = ros.collect(names.COMMAND_VELOCITY, JointState, with_info=True) if output == 'servo_pose' else None
        status.wait_for(lambda m: bool(m) and m[-1].samples_accepted > 100 and m[-1].robot_ready, 60.0,
                        'the bridge reading the device, the PA10 ready')
        ros.call(ros.client(Trigger, names.OMNI_SIM_START), Trigger.Request(), 30.0, attempts=3)
        engage = ros.client(SetBool, names.TELEOP_ENGAGE)
        ros.call(engage, SetBool.Request(data=True), 30.0, attempts=3)
        status.wait_for(lambda m: bool(m) and m[-1].state == TeleopStatus.ENGAGED, 30.0, 'engaged')
        cmd.clear()
        if vel is not None:
            vel.clear()
        time.sleep(seconds)  # the measurement window: the stream runs for this long
        msgs, infos = cmd.snapshot(), list(cmd.infos)
        vinfos = list(vel.infos) if vel is not None else []
        last = status.last
    stamps = np.array([time_to_ns(m.header.stamp) for m in msgs])
    recv = np.array([int(i['received_timestamp']) for i in infos[:len(stamps)]])
    out = {'output': output, 'commands': int(len(stamps)), 'rejected_samples': int(last.samples_rejected),
           'state': int(last.state), 'reason': last.reason}
    out['to_bridge_command_ms'] = ((recv - stamps) * 1e-6).tolist()
    if vinfos:
        vrecv = np.sort(np.array([int(i['received_timestamp']) for i in vinfos]))
        k = np.searchsorted(vrecv, recv)
        ok = k < len(vrecv)
        out['to_pa10_command_ms'] = ((vrecv[k[ok]] - stamps[ok]) * 1e-6).tolist()
    else:
        out['to_pa10_command_ms'] = out['to_bridge_command_ms']
    return out


def summary(ms: list[float]) -> str:
    a = np.asarray(ms)
    if a.size == 0:
        return 'no samples'
    return f'median {np.median(a):6.2f} ms, p99 {np.percentile(a, 99):6.2f} ms, max {a.max():7.2f} ms ({a.size})'


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--samples', type=int, default=4000)
    ap.add_argument('--rounds', type=int, default=2)
    ap.add_argument('--seconds', type=float, default=8.0)
    ap.add_argument('--no-ros', action='store_true')
    args = ap.parse_args(argv)
    result: dict = {'processing': processing_bench(args.samples)}
    print('\n| per device sample | median | p99 |\n|---|---|---|')
    for r in result['processing']:
        print(f'| {r["what"]} | {r["median_us"]:.0f} µs | {r["p99_us"]:.0f} µs |')
    if not args.no_ros:
        rounds: dict[str, list[dict]] = {'servo_pose': [], 'ik_position': []}
        for _ in range(args.rounds):
            for output in rounds:  # in turns: both paths see the machine's load alike
                try:
                    rounds[output].append(latency_round(output, args.seconds))
                except Exception as exc:  # noqa: BLE001 - one failed round must not lose the others
                    print(f'{output} round failed: {exc!r}'[:300], flush=True)
        result['latency'] = {}
        print('\n| path (500 Hz device) | device sample → bridge command | device sample → PA10 command |')
        print('|---|---|---|')
        for output, rs in rounds.items():
            a = sum((r['to_bridge_command_ms'] for r in rs), [])
            b = sum((r['to_pa10_command_ms'] for r in rs), [])
            result['latency'][output] = {
                'bridge_median_ms': float(np.median(a)) if a else math.nan,
                'bridge_p99_ms': float(np.percentile(a, 99)) if a else math.nan,
                'pa10_median_ms': float(np.median(b)) if b else math.nan,
                'pa10_p99_ms': float(np.percentile(b, 99)) if b else math.nan,
                'pa10_max_ms': float(np.max(b)) if b else math.nan,
                'commands': [r['commands'] for r in rs], 'rejected': [r['rejected_samples'] for r in rs],
                'final_reason': [r['reason'] for r in rs]}
            print(f'| {output} | {summary(a)} | {summary(b)} |')
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, 'bench_teleop.json'), 'w', encoding='utf-8') as f:
        json.dump(result, f, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
