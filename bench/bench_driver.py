#!/usr/bin/env python3
"""Benchmark: the driver's 2 ms servo loop with the sim backend, and joint_states latency.

Measures, in one run:

* **servo-loop period jitter of the driver**: the ``driver`` executable (sim backend, joint_states
  at 500 Hz) started as ``ros2 run`` would, moving in VELOCITY mode on a 100 Hz command stream from
  this process, three times: the loop in its own process (``loop_process`` true) under SCHED_FIFO
  (``--realtime-priority``, the driver's default 50) and at normal priority, and, as the peer, the
  loop on a thread of the driver process (``loop_process`` false) under SCHED_FIFO; the figures are the
  loop's own statistics from ``driver_state`` at the end (median is not in the message: mean, p99,
  max, missed cycles, longest run of consecutive misses, compute time);
* **joint_states latency** to a subscriber in this (another) process: receive time − header stamp
  (both the system clock), median / p99 / max, and the received rate;
* the peer, **the bare loop without ROS** (:class:`ServoLoop` + :class:`SimBackend` in this process, HOLD
  with brakes released), with and without ``gc.freeze()``: median, p99, max, missed, longest run.

Prints one table, writes ``bench/results/bench_driver.json``, exits 0 (targets are reported, never
asserted; issue 4: no missed cycle over 60 s on an idle machine, p99 period error ≤ 0.5 ms, never 3
missed in a row).

Usage: ``scripts/with_env.sh python -P bench/bench_driver.py [--seconds 60] [--bare-seconds 20]
[--realtime-priority 50]`` (needs CAP_SYS_NICE; refused, the loop runs at normal priority)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

import numpy as np

CYCLE = 0.002  # [s] the PA10 controller cycle


def steal_seconds() -> float:
    """CPU time the hypervisor took from this virtual machine so far [s] (``steal`` in /proc/stat; 0 elsewhere).

    A loop thread under SCHED_FIFO can still lose its CPU to the host: the benchmark reports the
    steal during each run beside its missed cycles.
    """
    try:
        with open('/proc/stat', encoding='ascii') as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return 0.0


def bare_loop(seconds: float, freeze_gc: bool, priority: int = 0) -> dict:
    """Run ServoLoop + SimBackend in this process for ``seconds``; return its statistics."""
    from pa10_driver.controller import Controller, ControllerConfig
    from pa10_driver.servo_loop import ServoLoop
    from pa10_driver.sim import SimBackend
    from pa10_kinematics import load_model

    model = load_model()
    loop = ServoLoop(SimBackend(model, integration_dt=0.001), Controller(model, ControllerConfig(), enabled=True),
                     CYCLE, freeze_gc=freeze_gc)
    loop.realtime_priority = priority
    st0 = steal_seconds()
    loop.start()
    time.sleep(seconds)  # a benchmark runs for a duration by definition
    s = loop.stats()
    loop.stop()
    steal = steal_seconds() - st0
    return {'cycles': s.cycles, 'period_median_ms': s.period_median * 1e3, 'period_p99_ms': s.period_p99 * 1e3,
            'period_max_ms': s.period_max * 1e3, 'missed_cycles': s.missed_cycles,
            'late_cycles': s.late_cycles, 'max_consecutive_missed': s.max_consecutive_missed,
            'compute_mean_ms': s.compute_mean * 1e3, 'steal_ms': steal * 1e3}


def driver_process(seconds: float, priority: int = 0, loop_process: bool = True) -> tuple[dict, dict]:
    """Run the driver executable; return (loop statistics from driver_state, joint_states latency)."""
    from sensor_msgs.msg import JointState

    from pa10_msgs_py import names
    from pa10_msgs_py.msg import DriverState
    from pa10_msgs_py.srv import SetMode
    from pa10_msgs_py.testing import RosHarness

    lat: list[float] = []
    lock = threading.Lock()
    with RosHarness() as ros:
        def on_js(msg: JointState) -> None:
            now = time.time_ns()
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            with lock:
                lat.append((now - stamp) * 1e-9)

        ros.node.create_subscription(JointState, names.JOINT_STATES, on_js, names.STATE_RECORD_QOS)
        states = ros.collect(names.DRIVER_STATE, DriverState, keep=5)
        ros.run('pa10_driver', 'driver', parameters={'realtime_priority': priority, 'loop_process': loop_process})
        states.wait_for_count(1, 60.0)
        ros.call(ros.client(SetMode, names.SET_MODE), SetMode.Request(mode=SetMode.Request.VELOCITY), 30.0)
        pub = ros.publisher(names.COMMAND_VELOCITY, JointState, names.COMMAND_PUB_QOS)
        t_start = time.monotonic()

        def stream() -> None:
            # a slow back-and-forth on W2 (wide range), 100 Hz like a teleoperation client
            v = 0.3 * np.sign(np.sin(2 * np.pi * (time.monotonic() - t_start) / 4.0))  # [rad/s]
            pub.publish(JointState(name=['pa10_w2'], velocity=[float(v)]))

        ros.node.create_timer(0.01, stream)
        with lock:
            lat.clear()
        c0 = states.last.cycles
        t0 = time.monotonic()
        st0 = steal_seconds()
        time.sleep(seconds)
        elapsed = time.monotonic() - t0
        steal = steal_seconds() - st0
        with lock:
            got = np.array(lat)
        s = states.wait_for_message(lambda m: m.cycles > c0, 30.0)
        loop = {'cycles': s.cycles, 'cycles_per_s': (s.cycles - c0) / elapsed, 'period_mean_ms': s.period_mean * 1e3,
                'period_p99_ms': s.period_p99 * 1e3, 'period_max_ms': s.period_max * 1e3,
                'missed_cycles': s.missed_cycles, 'max_consecutive_missed': s.max_consecutive_missed,
                'compute_mean_ms': s.compute_mean * 1e3, 'steal_ms': steal * 1e3,
                'commands_accepted': s.commands_accepted,
                'command_timeouts': s.command_timeouts}
    latency = {'messages': int(got.size), 'rate_hz': got.size / elapsed,
               'median_ms': float(np.median(got) * 1e3) if got.size else float('nan'),
               'p99_ms': float(np.percentile(got, 99) * 1e3) if got.size else float('nan'),
               'max_ms': float(got.max() * 1e3) if got.size else float('nan')}
    return loop, latency


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=60.0, help='duration of the driver-process run [s]')
    ap.add_argument('--bare-seconds', type=float, default=20.0, help='duration of each bare-loop run [s]')
    ap.add_argument('--realtime-priority', type=int, default=50,
                    help='SCHED_FIFO priority of the loop (the driver default; 0: normal; needs CAP_SYS_NICE)')
    args = ap.parse_args(argv)
    load = os.getloadavg()
    print(f'load average at start: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores')
    prio = args.realtime_priority
    variants = {f'loop process, SCHED_FIFO {prio}': (prio, True), 'loop process, normal': (0, True),
                f'driver thread, SCHED_FIFO {prio}': (prio, False)}
    runs = {where: driver_process(args.seconds, p, in_process) for where, (p, in_process) in variants.items()}
    bare = {f'gc_freeze={fz}': bare_loop(args.bare_seconds, fz, args.realtime_priority) for fz in (True, False)}
    print(f'\nservo loop, 2 ms, sim backend, driver executable ({args.seconds:.0f} s each, VELOCITY stream):')
    print('  loop in                        cycles/s  mean ms  p99 ms   max ms  missed  longest run  compute ms'
          '  steal ms')
    for where, (loop, _) in runs.items():
        print(f'  {where:<29} {loop["cycles_per_s"]:8.1f} {loop["period_mean_ms"]:8.3f} {loop["period_p99_ms"]:7.3f} '
              f'{loop["period_max_ms"]:8.2f} {loop["missed_cycles"]:7d} {loop["max_consecutive_missed"]:12d} '
              f'{loop["compute_mean_ms"]:11.3f} {loop["steal_ms"]:9.0f}')
    print('joint_states to another process:')
    for where, (_, lat) in runs.items():
        print(f'  loop in {where:<29} {lat["messages"]} messages, {lat["rate_hz"]:.1f} Hz, latency '
              f'median {lat["median_ms"]:.3f} ms  p99 {lat["p99_ms"]:.3f} ms  max {lat["max_ms"]:.2f} ms')
    print(f'\npeer: the bare loop without ROS ({args.bare_seconds:.0f} s each, HOLD, brakes released, '
          f'SCHED_FIFO {prio}):')
    print('  variant            median ms  p99 ms   max ms   missed  longest run  compute ms  steal ms')
    for k, b in bare.items():
        print(f'  {k:<18} {b["period_median_ms"]:9.3f} {b["period_p99_ms"]:7.3f} {b["period_max_ms"]:8.2f} '
              f'{b["missed_cycles"]:8d} {b["max_consecutive_missed"]:12d} {b["compute_mean_ms"]:11.3f} '
              f'{b["steal_ms"]:9.0f}')
    print('steal: CPU time the hypervisor took from this machine during the run (/proc/stat); a stall it causes '
          'reaches a SCHED_FIFO thread too')
    out = {'load_average': load, 'realtime_priority': args.realtime_priority,
           'driver_loop': {k: v[0] for k, v in runs.items()},
           'joint_states_latency': {k: v[1] for k, v in runs.items()}, 'bare_loop': bare,
           'seconds': args.seconds, 'bare_seconds': args.bare_seconds}
    os.makedirs(os.path.join(os.path.dirname(os.path.abspath(__file__)), 'results'), exist_ok=True)
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'results', 'bench_driver.json')
    with open(path, 'w', encoding='utf-8') as f:
        json.dump(out, f, indent=2)
    print(f'\nwritten {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
