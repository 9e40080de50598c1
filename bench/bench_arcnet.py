#!/usr/bin/env python3
"""Benchmark: the servo loop against the ARCNET controller emulator, compared with the sim backend.

Measures, in one run:

* **exchange round trip** of :class:`pa10_driver.arcnet.ArcnetBackend` over UDP loopback to the
  ``arcnet_emulator`` executable (a separate process, as in the integration tests): ``C`` sent →
  validated reply received, back to back (median, p99, max);
* **servo-loop period jitter** of :class:`pa10_driver.servo_loop.ServoLoop` (2 ms, HOLD with brakes
  released) with the ``arcnet`` backend against the emulator, and with the ``sim`` backend (the peer,
  in-process physics): median, p99, max period, missed cycles, longest run of consecutive misses
  (the real controller brakes after 3), and the backend's own missed replies.

Prints one table, writes ``bench/results/bench_arcnet.json``, exits 0: speed targets are reported,
never asserted (issue 4 target: no missed cycle over 60 s on an idle machine, p99 period error
≤ 0.5 ms, never 3 in a row).

Usage: ``scripts/with_env.sh python bench/bench_arcnet.py [--duration 60] [--exchanges 5000]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from pa10_driver.arcnet.backend import ArcnetBackend, ArcnetConfig
from pa10_driver.backend import AxisCommand
from pa10_driver.controller import Controller, ControllerConfig
from pa10_driver.servo_loop import ServoLoop
from pa10_driver.sim import SimBackend
from pa10_kinematics import load_model

CYCLE = 0.002  # [s]


def start_emulator(workdir: str) -> tuple[subprocess.Popen, int]:
    """Start ``arcnet_emulator`` on a free port; return the process and its port."""
    from pa10_msgs_py.testing import executable_path

    port_file = os.path.join(workdir, 'ports.json')
    # Generous watchdog so a stall of this (shared) machine shows in the figures, not as a latched alarm.
    proc = subprocess.Popen([executable_path('pa10_driver', 'arcnet_emulator'), '--port', '0', '--port_file',
                             port_file, '--watchdog', '0.5', '--missed_cycles', '250', '--log_level', 'warning'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 20.0
    while not os.path.exists(port_file):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f'arcnet_emulator did not start: {proc.stderr.read().decode()[-2000:]}')
        time.sleep(0.02)  # polling for the port file, bounded by the deadline
    with open(port_file, encoding='utf-8') as f:
        return proc, int(json.load(f)['port'])


def bench_exchange(model, port: int, n: int) -> dict:
    be = ArcnetBackend(model, ArcnetConfig(udp_port=port, reply_timeout=0.02, max_missed=10 ** 6))
    be.open()
    cmd = AxisCommand.hold(brakes=True)
    t0 = time.perf_counter()
    for _ in range(n):
        be.exchange(cmd, CYCLE)
    wall = time.perf_counter() - t0
    rtt = np.array(be.stats.rtt)[-n:] * 1e3
    stats = be.stats
    be.close()
    return {'exchanges': n, 'rate_hz': n / wall, 'rtt_median_ms': float(np.median(rtt)),
            'rtt_p99_ms': float(np.percentile(rtt, 99)), 'rtt_max_ms': float(rtt.max()),
            'missed': stats.missed, 'timeouts': stats.timeouts}


def bench_loop(model, backend, duration: float) -> dict:
    controller = Controller(model, ControllerConfig(cycle_period=CYCLE), enabled=True)
    loop = ServoLoop(backend, controller, CYCLE)
    loop.start()
    time.sleep(duration)  # the measurement window itself
    st = loop.stats()
    snap = loop.snapshot
    loop.stop()
    out = {'cycles': st.cycles, 'period_median_ms': st.period_median * 1e3, 'period_p99_ms': st.period_p99 * 1e3,
           'period_max_ms': st.period_max * 1e3, 'p99_error_ms': (st.period_p99 - CYCLE) * 1e3,
           'missed_cycles': st.missed_cycles, 'max_consecutive_missed': st.max_consecutive_missed,
           'compute_mean_ms': st.compute_mean * 1e3, 'fault': snap.state.fault if snap else ''}
    if isinstance(backend, ArcnetBackend):
        out['backend_missed_replies'] = backend.stats.missed
        out['backend_max_consecutive_missed_replies'] = backend.stats.max_consecutive_missed
        rtt = np.array(backend.stats.rtt) * 1e3
        out['rtt_median_ms'] = float(np.median(rtt)) if rtt.size else float('nan')
        out['rtt_p99_ms'] = float(np.percentile(rtt, 99)) if rtt.size else float('nan')
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='servo-loop run per backend [s]')
    ap.add_argument('--exchanges', type=int, default=5000, help='back-to-back exchanges for the round trip')
    args = ap.parse_args()
    model = load_model()
    results: dict = {'duration_s': args.duration, 'load_average': os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix='bench_arcnet_') as tmp:
        proc, port = start_emulator(tmp)
        try:
            results['exchange_udp'] = bench_exchange(model, port, args.exchanges)
            be = ArcnetBackend(model, ArcnetConfig(udp_port=port, reply_timeout=0.0015, max_missed=10 ** 6))
            results['loop_arcnet'] = bench_loop(model, be, args.duration)
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    results['loop_sim'] = bench_loop(model, SimBackend(model, np.asarray(model.ready_pose)), args.duration)

    ex = results['exchange_udp']
    print(f'ARCNET exchange over UDP loopback (emulator process), {ex["exchanges"]} back to back: '
          f'{ex["rate_hz"]:.0f} /s, RTT median {ex["rtt_median_ms"]:.3f} ms, p99 {ex["rtt_p99_ms"]:.3f} ms, '
          f'max {ex["rtt_max_ms"]:.3f} ms, missed {ex["missed"]}')
    print(f'servo loop, {args.duration:.0f} s each, load average {results["load_average"][0]:.2f}')
    print('| backend | cycles | median [ms] | p99 [ms] | max [ms] | missed cycles | longest miss run | '
          'missed replies |')
    print('|---|---|---|---|---|---|---|---|')
    for name in ('loop_arcnet', 'loop_sim'):
        r = results[name]
        print(f'| {name[5:]} | {r["cycles"]} | {r["period_median_ms"]:.3f} | {r["period_p99_ms"]:.3f} | '
              f'{r["period_max_ms"]:.3f} | {r["missed_cycles"]} | {r["max_consecutive_missed"]} | '
              f'{r.get("backend_missed_replies", "-")} |')
    os.makedirs(os.path.join(os.path.dirname(os.path.abspath(__file__)), 'results'), exist_ok=True)
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), 'results', 'bench_arcnet.json'), 'w',
              encoding='utf-8') as f:
        json.dump(results, f, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
