#!/usr/bin/env python3
"""Benchmark: recording throughput of :class:`pa10_msgs_py.bag.BagWriter` against ``rosbags``' writer.

Both writers get the same pre-serialized messages in the same run (what the recorder's writer thread
hands over: CDR bytes plus a receive time), a suite-like mix per 2 ms tick: ``joint_states`` and
``command/velocity`` (JointState, 7 joints) every tick, ``driver_state``, ``kinematic_state``,
``servo/status``, ``servo/twist`` every 5th tick. Each writer creates a rosbag2 MCAP folder; figures
per writer: messages/s and payload MB/s on the wall clock, CPU seconds (``time.process_time``),
file size, and the read-back rate of the same bag by our reader and by ``rosbags``' reader.

Writers compared:
* ``ours zstd`` — the defaults the recorder uses (zstd chunks, time-based chunk flush, fsync);
* ``ours zstd, no fsync`` and ``ours none`` (no compression, no fsync);
* ``rosbags zstd`` (``CompressionMode.STORAGE``: zstd chunks) and ``rosbags none``.

Live part (``--live-seconds``, 0 to skip): the ``record`` executable records the 7 suite topics
(``test/bag_test_publisher.py`` in another process: 2 × 500 Hz + 4 × 100 Hz + latched
``robot_description``) over loopback DDS in a private domain; figures: messages lost per topic and
the recorder's CPU (user + system from ``/proc``), once with the suite's own publisher QoS (history
10, commands 1) and once with 1000-deep publisher history.

Playback part (``--play-seconds``, 0 to skip): the ``play`` executable replays 500 Hz
``joint_states`` at rate 1 and 4; figures: publish-time error against the bag's timing (median,
p95, p99, max) and the player's own lateness summary.

Exits 0; figures are printed (and written to ``bench/results/bench_bag.json``), never asserted.
Usage: ``scripts/with_env.sh python bench/bench_bag.py [--seconds 30] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from geometry_msgs.msg import TwistStamped
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.rosbag2.metadata import parse_qos
from sensor_msgs.msg import JointState

from pa10_msgs_py import bag
from pa10_msgs_py.msg import DriverState, KinematicState, ServoStatus
from pa10_msgs_py.names import JOINT_NAMES, STATE_QOS

T0 = 1_700_000_000_000_000_000  # [ns]
TICK_NS = 2_000_000  # [ns] 500 Hz


def suite_messages(seconds: float) -> tuple[dict[str, str], list[tuple[str, bytes, int]]]:
    """Topic → type, and (topic, CDR bytes, log time) for ``seconds`` of suite-like traffic."""
    types = {'/joint_states': 'sensor_msgs/msg/JointState', '/command/velocity': 'sensor_msgs/msg/JointState',
             '/driver_state': 'pa10_msgs_py/msg/DriverState', '/kinematic_state': 'pa10_msgs_py/msg/KinematicState',
             '/servo/status': 'pa10_msgs_py/msg/ServoStatus', '/servo/twist': 'geometry_msgs/msg/TwistStamped'}
    out = []
    for tick in range(int(seconds * 1e9 / TICK_NS)):
        t = T0 + tick * TICK_NS
        js = JointState(name=list(JOINT_NAMES), position=[0.001 * tick + k for k in range(7)],
                        velocity=[0.1 * k for k in range(7)], effort=[float(tick % 13)] * 7)
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(t, 1_000_000_000)
        out.append(('/joint_states', bag.serialized_bytes(js), t + 100_000))
        out.append(('/command/velocity', bag.serialized_bytes(JointState(name=list(JOINT_NAMES),
                                                                         velocity=[0.01 * tick] * 7)), t + 200_000))
        if tick % 5 == 0:
            out.append(('/driver_state', bag.serialized_bytes(DriverState(backend='sim', cycles=tick,
                                                                          alarm_codes=[0] * 7)), t + 300_000))
            out.append(('/kinematic_state', bag.serialized_bytes(KinematicState(positions=[0.1] * 7)), t + 400_000))
            out.append(('/servo/status', bag.serialized_bytes(ServoStatus(message='ok')), t + 500_000))
            out.append(('/servo/twist', bag.serialized_bytes(TwistStamped()), t + 600_000))
    return types, out


def write_ours(path: Path, types, messages, **kwargs) -> None:
    with bag.BagWriter(path, **kwargs) as w:
        for topic, type_name in types.items():
            w.add_topic(topic, type_name, [STATE_QOS])
        write = w.write
        for topic, data, t in messages:
            write(topic, data, t)


def write_rosbags(path: Path, types, messages, compress: bool) -> None:
    w = RosbagsWriter(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compress:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    qos = parse_qos(bag.dump_qos_profiles([STATE_QOS]))
    with w:
        conns = {}
        for topic, type_name in types.items():
            conns[topic] = w.add_connection(topic, type_name, msgdef=bag.message_definition(type_name),
                                            rihs01=bag.type_hash(type_name), offered_qos_profiles=qos)
        write = w.write
        for topic, data, t in messages:
            write(conns[topic], t, data)


def read_ours(path: Path) -> int:
    return sum(1 for _ in bag.BagReader(path).raw_messages())


def read_rosbags(path: Path) -> int:
    with AnyReader([path]) as r:
        return sum(1 for _ in r.messages())


def measure(fn, path: Path) -> tuple[float, float]:
    """(wall [s], CPU [s]) of ``fn(path)`` into a fresh folder."""
    if path.exists():
        shutil.rmtree(path)
    wall, cpu = time.perf_counter(), time.process_time()
    fn(path)
    return time.perf_counter() - wall, time.process_time() - cpu


def _cpu_s(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def live(seconds: float, depth: int, tmp: Path) -> dict:
    """Record the helper's suite traffic with the real ``record`` process; losses and recorder CPU."""
    from pa10_msgs_py.testing import executable_path, reserved_domain_id

    helper = Path(__file__).resolve().parents[1] / 'test' / 'bag_test_publisher.py'
    out = tmp / f'live{depth}'
    with reserved_domain_id() as dom:
        env = dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        pub = subprocess.Popen([sys.executable, '-P', str(helper), '--duration', str(seconds), '--depth', str(depth)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True)
        rec = subprocess.Popen([executable_path('pa10_msgs_py', 'record'), '-o', str(out), '--progress-period', '0.5',
                                'robot_description', 'joint_states', 'command/velocity', 'driver_state',
                                'kinematic_state', 'servo/status', 'servo/twist'],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env, text=True)
        lines = []
        for line in pub.stdout:  # the helper prints its counts, then 'done'
            lines.append(line)
            if line.startswith('done') or line.startswith('no subscribers'):
                break
        published = {'/' + t: int(n) for t, n in re.findall(r'published (\S+) (\d+)', ''.join(lines))}
        deadline = time.monotonic() + 30.0
        recorded: dict[str, int] = {}
        for line in rec.stdout:  # wait for the progress line to show everything written (or stall)
            recorded = {t: int(n) for t, n in re.findall(r'(/\S+) [\d.]+ Hz \((\d+)\)', line)}
            if all(recorded.get(t, 0) >= n for t, n in published.items()) or time.monotonic() > deadline:
                break
            if time.monotonic() > deadline - 25.0 and line.count('0.0 Hz') == len(recorded):
                break  # nothing more is arriving: the rest was lost
        cpu = _cpu_s(rec.pid)
        rec.send_signal(signal.SIGINT)
        rec.communicate(timeout=30)
        pub.send_signal(signal.SIGINT)
        pub.communicate(timeout=30)
    counts = {t: i.message_count for t, i in bag.BagReader(out).topics.items()}
    lost = {t: n - counts.get(t, 0) for t, n in published.items()}
    return {'published': published, 'recorded': counts, 'lost': lost, 'recorder_cpu_s': cpu,
            'recorder_cpu_fraction': cpu / seconds}


def play_timing(seconds: float, rate: float, tmp: Path) -> dict:
    """Play ``seconds`` of 500 Hz joint_states with the real ``play`` process; timing errors [ms].

    Error = publish time (DDS source timestamp, seen by a subscriber in this process) minus the
    bag's log time scaled by ``rate``, both relative to the first message, minus their median.
    """
    import threading

    import numpy as np
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from pa10_msgs_py.names import STATE_RECORD_QOS
    from pa10_msgs_py.testing import executable_path, reserved_domain_id

    path = tmp / f'play{rate}'
    n = int(seconds * 1e9 / TICK_NS)
    with bag.BagWriter(path) as w:
        w.add_topic('joint_states', 'sensor_msgs/msg/JointState', [STATE_QOS])
        for i in range(n):
            w.write_message('joint_states', JointState(position=[float(i)]), T0 + i * TICK_NS)
    with reserved_domain_id() as dom:
        env = dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        ctx = Context()
        rclpy.init(context=ctx, domain_id=dom)
        node = Node('bench_play', context=ctx)
        got: list[tuple[int, int]] = []
        node.create_subscription(JointState, 'joint_states',
                                 lambda m, info: got.append((int(m.position[0]), info['source_timestamp'])),
                                 STATE_RECORD_QOS)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        thread = threading.Thread(target=ex.spin, daemon=True)
        thread.start()
        play = subprocess.run([executable_path('pa10_msgs_py', 'play'), str(path), '--rate', str(rate),
                               '--wait-for-subscribers', '1'], env=env, capture_output=True, text=True, timeout=120)
        ex.shutdown()
        node.destroy_node()
        thread.join(5.0)
        rclpy.try_shutdown(context=ctx)
    seq = np.array([s for s, _ in got])
    sent = np.array([t for _, t in got], dtype=np.int64)
    err = (sent - sent[0]) * 1e-9 - (seq - seq[0]) * TICK_NS * 1e-9 / rate
    err = np.abs(err - np.median(err)) * 1e3
    summary = play.stdout.strip().splitlines()[-1] if play.stdout.strip() else play.stderr[-300:]
    return {'messages': n, 'received': len(got), 'median_ms': float(np.median(err)),
            'p95_ms': float(np.percentile(err, 95)), 'p99_ms': float(np.percentile(err, 99)),
            'max_ms': float(err.max()), 'player_summary': summary}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=30.0, help='seconds of suite traffic to write')
    parser.add_argument('--repeat', type=int, default=3, help='runs per writer (the best is reported)')
    parser.add_argument('--live-seconds', type=float, default=10.0, help='live recording time [s]; 0 = skip')
    parser.add_argument('--play-seconds', type=float, default=5.0, help='playback timing run [s]; 0 = skip')
    args = parser.parse_args()

    t = time.perf_counter()
    types, messages = suite_messages(args.seconds)
    payload = sum(len(d) for _, d, _ in messages)
    print(f'{len(messages)} messages ({args.seconds:.0f} s of suite traffic, {payload / 1e6:.2f} MB payload) '
          f'prepared in {time.perf_counter() - t:.1f} s')
    writers = {
        'ours zstd (recorder defaults)': lambda p: write_ours(p, types, messages),
        'ours zstd, no fsync': lambda p: write_ours(p, types, messages, fsync=False),
        'ours none, no fsync': lambda p: write_ours(p, types, messages, compression='none', fsync=False),
        'rosbags zstd': lambda p: write_rosbags(p, types, messages, compress=True),
        'rosbags none': lambda p: write_rosbags(p, types, messages, compress=False),
    }
    results = {}
    with tempfile.TemporaryDirectory(prefix='bench_bag_') as tmp:
        for name, fn in writers.items():
            path = Path(tmp) / name.split()[0]
            runs = [measure(fn, path) for _ in range(args.repeat)]  # interleaving is not needed: same data
            wall, cpu = min(runs, key=lambda r: r[0])
            size = sum(f.stat().st_size for f in path.glob('*.mcap'))
            r0 = time.perf_counter()
            n_ours = read_ours(path)
            read_ours_s = time.perf_counter() - r0
            r0 = time.perf_counter()
            n_rosbags = read_rosbags(path)
            read_rosbags_s = time.perf_counter() - r0
            assert n_ours == n_rosbags == len(messages), (name, n_ours, n_rosbags)
            results[name] = {
                'wall_s': wall, 'cpu_s': cpu, 'wall_median_s': statistics.median(r[0] for r in runs),
                'msgs_per_s': len(messages) / wall, 'payload_mb_per_s': payload / 1e6 / wall,
                'msgs_per_cpu_s': len(messages) / cpu,
                'file_mb': size / 1e6, 'read_ours_msgs_per_s': n_ours / read_ours_s,
                'read_rosbags_msgs_per_s': n_rosbags / read_rosbags_s,
            }
    print(f'\n{"writer":32s} {"msgs/s":>10s} {"MB/s":>7s} {"wall s":>7s} {"CPU s":>6s} {"msgs/CPU-s":>10s} '
          f'{"file MB":>8s} '
          f'{"read ours/s":>12s} {"read rosbags/s":>15s}')
    for name, r in results.items():
        print(f'{name:32s} {r["msgs_per_s"]:10.0f} {r["payload_mb_per_s"]:7.1f} {r["wall_s"]:7.3f} {r["cpu_s"]:6.3f} '
              f'{r["msgs_per_cpu_s"]:10.0f} '
              f'{r["file_mb"]:8.2f} {r["read_ours_msgs_per_s"]:12.0f} {r["read_rosbags_msgs_per_s"]:15.0f}')
    ours, peer = results['ours zstd, no fsync'], results['rosbags zstd']
    print(f'\nours / rosbags (zstd, no fsync): {ours["msgs_per_s"] / peer["msgs_per_s"]:.2f}x messages/s (wall), '
          f'{ours["cpu_s"] / peer["cpu_s"]:.2f}x CPU time (the machine is shared: CPU time is the steadier figure); '
          f'suite traffic is {len(messages) / args.seconds:.0f} msgs/s, '
          f'so our writer has {ours["msgs_per_s"] / (len(messages) / args.seconds):.0f}x headroom')
    live_results = {}
    if args.live_seconds > 0:
        with tempfile.TemporaryDirectory(prefix='bench_bag_live_') as tmp:
            for depth, label in ((0, 'suite QoS (history 10 / 1)'), (1000, 'publisher history 1000')):
                r = live(args.live_seconds, depth, Path(tmp))
                live_results[label] = r
                total = sum(r['published'].values())
                print(f'\nlive record, {args.live_seconds:.0f} s, {label}: {total} published, '
                      f'{sum(r["lost"].values())} lost {r["lost"]}; recorder CPU {r["recorder_cpu_s"]:.2f} s '
                      f'({100 * r["recorder_cpu_fraction"]:.0f} % of one core, including start-up)')
    play_results = {}
    if args.play_seconds > 0:
        with tempfile.TemporaryDirectory(prefix='bench_bag_play_') as tmp:
            for rate in (1.0, 4.0):
                r = play_timing(args.play_seconds, rate, Path(tmp))
                play_results[f'rate {rate}'] = r
                print(f'\nplay {args.play_seconds:.0f} s of 500 Hz joint_states at rate {rate}: {r["received"]} of '
                      f'{r["messages"]} received; publish-time error median {r["median_ms"]:.3f} ms, '
                      f'p95 {r["p95_ms"]:.3f} ms, p99 {r["p99_ms"]:.3f} ms, max {r["max_ms"]:.3f} ms\n'
                      f'  {r["player_summary"]}')
    out = Path(__file__).resolve().parent / 'results' / 'bench_bag.json'
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({'messages': len(messages), 'payload_bytes': payload, 'seconds': args.seconds,
                               'results': results, 'live': live_results, 'play': play_results}, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
