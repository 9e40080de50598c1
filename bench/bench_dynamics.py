#!/usr/bin/env python3
"""Benchmark: the thesis's numpy Lagrange model against pinocchio, and the computed_torque node's cycle.

Prints three tables (and writes JSON to ``bench/results/bench_dynamics.json``). Exits 0; speed targets
(control-cycle compute ≤ 50 µs median) are reported, never asserted.

1. Per-call times of the two :class:`pa10_dynamics.dynamics.Dynamics` implementations side by side
   (public, input-checked calls; and pinocchio's raw call for reference), with the ratio
   thesis / pinocchio, at random states inside the joint limits.
2. The control-cycle compute time of the node's core: :meth:`ComputedTorqueController.step` (reference
   interpolation, computed-torque law, saturation) plus filling the effort message, on the E4 profile.
3. Over DDS (two processes): the node (``loop`` = state, thread and timer) fed by the simulated driver at
   500 Hz if ``pa10_driver driver`` is installed, else by a 500 Hz joint_states publisher in this
   process. Latency = receipt of ``command/effort`` minus its ``header.stamp`` (the stamp of the joint
   state it was computed from, i.e. the measurement); period jitter and compute time as the node
   reports them on ``computed_torque/status``.

Usage: ``scripts/with_env.sh python bench/bench_dynamics.py [--calls 2000] [--seconds 6] [--no-dds]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

import numpy as np

from pa10_dynamics.control import ComputedTorqueController, Reference
from pa10_dynamics.dynamics import load_dynamics
from pa10_dynamics.trajectories import E4_START_CONFIGURATIONS, e4_profile


def per_call(fn, args_list, repeat: int) -> float:
    """Median over 5 rounds of the mean time per call [µs]."""
    rounds = []
    for _ in range(5):
        t0 = time.perf_counter()
        for k in range(repeat):
            fn(*args_list[k % len(args_list)])
        rounds.append((time.perf_counter() - t0) / repeat * 1e6)
    return float(np.median(rounds))


def bench_calls(n_calls: int) -> list[dict]:
    rng = np.random.default_rng(1)
    th, pn = load_dynamics('thesis'), load_dynamics('pinocchio')
    m = pn.model
    states = [(rng.uniform(m.q_min, m.q_max), rng.uniform(-1, 1, 7), rng.uniform(-2, 2, 7)) for _ in range(50)]
    import pinocchio as pin

    pm, pd = pn.pin_model, pn.pin_data
    calls = [
        ('mass_matrix B(q)', lambda d: d.mass_matrix, lambda s: (s[0],), lambda: (pin.crba, (pm, pd))),
        ('coriolis_matrix C(q, qd)', lambda d: d.coriolis_matrix, lambda s: (s[0], s[1]),
         lambda: (pin.computeCoriolisMatrix, (pm, pd))),
        ('coriolis_vector C qd', lambda d: d.coriolis_vector, lambda s: (s[0], s[1]), None),
        ('gravity g(q)', lambda d: d.gravity, lambda s: (s[0],),
         lambda: (pin.computeGeneralizedGravity, (pm, pd))),
        ('inverse_dynamics (RNEA)', lambda d: d.inverse_dynamics, lambda s: s, lambda: (pin.rnea, (pm, pd))),
        ('forward_dynamics (ABA)', lambda d: d.forward_dynamics, lambda s: s, lambda: (pin.aba, (pm, pd))),
    ]
    rows = []
    for name, get, args, raw in calls:
        a = [args(s) for s in states]
        t_th = per_call(get(th), a, max(50, n_calls // 20))
        t_pn = per_call(get(pn), a, n_calls)
        row = {'call': name, 'thesis_us': t_th, 'pinocchio_us': t_pn, 'ratio': t_th / t_pn}
        if raw is not None:
            fn, pre = raw()
            row['pinocchio_raw_us'] = per_call(lambda *x, fn=fn, pre=pre: fn(*pre, *x), a, n_calls)
        rows.append(row)
    return rows


def bench_cycle(n_cycles: int) -> dict:
    from sensor_msgs.msg import JointState

    from pa10_msgs_py import names

    dyn = load_dynamics('pinocchio')
    q0 = np.array(E4_START_CONFIGURATIONS['bent'])
    traj = e4_profile(q0, 500.0)
    ctl = ComputedTorqueController(dyn)
    ctl.update_state(q0, np.zeros(7), 0.0, 0.0)
    ctl.set_reference(Reference(traj.t, traj.q, traj.qd, traj.qdd, start=0.0), 0.0)
    msg = JointState()
    msg.name = list(names.JOINT_NAMES)
    times = np.empty(n_cycles)
    qs = traj.q + 1e-4
    for k in range(n_cycles):
        i = k % len(traj.t)
        ctl.update_state(qs[i], traj.qd[i], traj.t[i], 0.0)
        t0 = time.perf_counter()
        out = ctl.step(0.0)
        msg.effort = out.tau
        times[k] = time.perf_counter() - t0
    return {'n': n_cycles, 'median_us': float(np.median(times) * 1e6), 'p99_us': float(np.percentile(times, 99) * 1e6),
            'mean_us': float(np.mean(times) * 1e6)}


def _driver_available() -> bool:
    from pa10_msgs_py.testing import executable_path

    try:
        executable_path('pa10_driver', 'driver')
        return True
    except FileNotFoundError:
        return False


def bench_dds(loop: str, seconds: float, use_driver: bool) -> dict:
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import JointState

    from pa10_msgs_py import names
    from pa10_msgs_py.conversions import fill_joint_state, time_to_sec
    from pa10_msgs_py.srv import SetMode
    from pa10_msgs_py.testing import RosHarness

    q0 = np.array(E4_START_CONFIGURATIONS['bent'])
    with RosHarness() as ros:
        latencies: list[float] = []
        lock = threading.Lock()

        def on_effort(msg):
            now = time.time()
            with lock:
                latencies.append(now - time_to_sec(msg.header.stamp))

        ros.node.create_subscription(JointState, names.COMMAND_EFFORT, on_effort, names.COMMAND_QOS)
        status = ros.collect(names.COMPUTED_TORQUE_STATUS, DiagnosticStatus, keep=3)
        stop = threading.Event()
        if use_driver:
            ros.run('pa10_driver', 'driver', parameters={'initial_positions': q0.tolist()})
        else:
            pub = ros.publisher(names.JOINT_STATES, JointState, names.STATE_QOS)
            js = fill_joint_state(JointState(), q0, np.zeros(7), np.zeros(7))

            def fake_arm():
                nxt = time.monotonic()
                while not stop.is_set():
                    ns = time.time_ns()
                    js.header.stamp.sec, js.header.stamp.nanosec = divmod(ns, 1_000_000_000)
                    pub.publish(js)
                    nxt += 0.002
                    stop.wait(max(0.0, nxt - time.monotonic()))

            threading.Thread(target=fake_arm, daemon=True).start()
        ros.run('pa10_dynamics', 'computed_torque', parameters={'loop': loop, 'request_driver_hold': False})
        status.wait_for(lambda m: bool(m) and {kv.key: kv.value for kv in m[-1].values}['status'] == 'HOLDING', 30.0)
        if use_driver:
            res = ros.call(ros.client(SetMode, names.SET_MODE), SetMode.Request(mode=SetMode.Request.EFFORT))
            assert res.success, res.message
        with lock:
            latencies.clear()
        t_end = time.monotonic() + seconds
        ros.wait_until(lambda: time.monotonic() > t_end, seconds + 5.0, 'the measurement window')
        stop.set()
        last = {kv.key: kv.value for kv in status.last.values}
        with lock:
            lat = np.array(latencies) * 1e3
    return {
        'loop': loop, 'source': 'driver (sim)' if use_driver else 'fake 500 Hz publisher',
        'commands_received': int(lat.size), 'rate_hz': lat.size / seconds,
        'latency_median_ms': float(np.median(lat)), 'latency_p99_ms': float(np.percentile(lat, 99)),
        'latency_max_ms': float(lat.max()),
        'period_median_ms': float(last['period_median_ms']), 'period_p99_ms': float(last['period_p99_ms']),
        'period_max_ms': float(last['period_max_ms']), 'missed_cycles': int(last['missed_cycles']),
        'max_consecutive_missed': int(last['max_consecutive_missed']),
        'node_compute_median_us': float(last['compute_median_us']),
        'node_compute_p99_us': float(last['compute_p99_us']),
        'node_cycle_busy_median_us': float(last['cycle_busy_median_us']),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--calls', type=int, default=2000)
    ap.add_argument('--cycles', type=int, default=20000)
    ap.add_argument('--seconds', type=float, default=6.0)
    ap.add_argument('--no-dds', action='store_true')
    ap.add_argument('--fake-arm', action='store_true', help='feed the node from this process, not the driver')
    args = ap.parse_args(argv)

    results: dict = {'calls': bench_calls(args.calls), 'cycle': bench_cycle(args.cycles), 'dds': []}
    print('\nPer-call times (public, input-checked calls; µs; ratio = thesis / pinocchio)')
    print(f'{"call":28s} {"thesis":>10s} {"pinocchio":>10s} {"ratio":>8s} {"pin raw":>9s}')
    for r in results['calls']:
        raw = f'{r["pinocchio_raw_us"]:9.2f}' if 'pinocchio_raw_us' in r else f'{"-":>9s}'
        print(f'{r["call"]:28s} {r["thesis_us"]:10.1f} {r["pinocchio_us"]:10.2f} {r["ratio"]:8.1f} {raw}')
    c = results['cycle']
    print(f'\nControl-cycle compute (controller.step + effort message, pinocchio, E4 profile, {c["n"]} cycles): '
          f'median {c["median_us"]:.1f} µs, p99 {c["p99_us"]:.1f} µs (target median <= 50 µs)')
    if not args.no_dds:
        use_driver = _driver_available() and not args.fake_arm
        for loop in ('state', 'thread', 'timer'):
            try:
                results['dds'].append(bench_dds(loop, args.seconds, use_driver))
            except Exception as exc:  # noqa: BLE001 - a benchmark reports, never fails
                print(f'DDS benchmark with loop={loop} failed: {type(exc).__name__}: {exc}')
        if results['dds']:
            print(f'\nNode over DDS at 500 Hz ({results["dds"][0]["source"]}, {args.seconds:g} s each; ms)')
            print(f'{"loop":7s} {"rate Hz":>8s} {"lat med":>8s} {"lat p99":>8s} {"lat max":>8s} {"per med":>8s} '
                  f'{"per p99":>8s} {"per max":>8s} {"missed":>7s} {"run":>4s} {"comp µs":>8s} {"busy µs":>8s}')
            for d in results['dds']:
                print(f'{d["loop"]:7s} {d["rate_hz"]:8.1f} {d["latency_median_ms"]:8.3f} {d["latency_p99_ms"]:8.3f} '
                      f'{d["latency_max_ms"]:8.2f} {d["period_median_ms"]:8.3f} {d["period_p99_ms"]:8.3f} '
                      f'{d["period_max_ms"]:8.2f} {d["missed_cycles"]:7d} {d["max_consecutive_missed"]:4d} '
                      f'{d["node_compute_median_us"]:8.1f} {d["node_cycle_busy_median_us"]:8.1f}')
    out_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'results')
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, 'bench_dynamics.json'), 'w', encoding='utf-8') as f:
        json.dump(results, f, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
