"""Command-line entry points ``record`` and ``play`` (rosbag2-compatible MCAP, no ros2 CLI needed).

Usage (``ros2 run pa10_msgs_py record ...`` on a full ROS install, or ``install/.../lib/pa10_msgs_py/record``)::

    record [-o BAG] [-a] [TOPIC ...] [--max-bag-size BYTES] [--max-bag-duration S]
           [--compression zstd|lz4|none] [--max-chunk-interval S] [--no-fsync] [--progress-period S]
           [--ros-args ...]
    play BAG [--topics TOPIC ...] [--rate R] [--start-offset S] [--loop] [--delay S]
         [--wait-for-subscribers N] [--ros-args ...]

Command-line options set the defaults of the node parameters of the same names
(:data:`pa10_msgs_py.bag_record.SCHEMA`, :data:`pa10_msgs_py.bag_play.SCHEMA`); ``-p name:=value``
after ``--ros-args`` wins over them. Exit codes: 0 on success and on SIGINT/SIGTERM (the bag is
finished), 1 when playback or writing failed, 2 for bad input (no such bag, a corrupt bag, an
unknown topic or type, an existing output).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

#: Exit code for bad input (argparse's convention).
EXIT_BAD_INPUT = 2


def _record_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='record', description='Record topics into a rosbag2 MCAP bag folder.')
    p.add_argument('topics', nargs='*', help='topics to record (default: every suite topic)')
    p.add_argument('-a', '--all', action='store_true', help='record every topic in the graph')
    p.add_argument('-o', '--output', help='bag folder to create (default: rosbag2_YYYY_MM_DD-HH_MM_SS)')
    p.add_argument('-b', '--max-bag-size', type=int, help='split at this file size [bytes]; 0 = never')
    p.add_argument('-d', '--max-bag-duration', type=float, help='split at this file duration [s]; 0 = never')
    p.add_argument('--compression', choices=('zstd', 'lz4', 'none'), help='chunk compression (default zstd)')
    p.add_argument('--chunk-size', type=int, help='chunk size before compression [bytes]')
    p.add_argument('--max-chunk-interval', type=float,
                   help='write the open chunk out at least this often [s] (bounds loss on SIGKILL)')
    p.add_argument('--no-fsync', action='store_true', help='do not fsync after chunk flushes')
    p.add_argument('--queue-depth', type=int, help='subscription history depth')
    p.add_argument('--progress-period', type=float, help='progress line period [s]; 0 = none')
    return p


def _play_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='play', description='Play a rosbag2 MCAP bag back with its original timing.')
    p.add_argument('bag', nargs='?', help='bag folder or .mcap file')
    p.add_argument('--topics', nargs='+', help='only these topics (default: all)')
    p.add_argument('-r', '--rate', type=float, help='rate factor (default 1.0)')
    p.add_argument('--start-offset', type=float, help='start this far into the bag [s]')
    p.add_argument('-l', '--loop', action='store_true', help='loop playback')
    p.add_argument('--delay', type=float, help='wait before the first message [s]')
    p.add_argument('--wait-for-subscribers', type=int, help='wait for this many subscribers per topic')
    p.add_argument('--wait-timeout', type=float, help='longest wait for subscribers [s]')
    p.add_argument('--queue-depth', type=int, help='publisher history depth of volatile topics')
    return p


def _overrides(ns: argparse.Namespace, names: dict[str, str]) -> dict[str, Any]:
    out = {}
    for attr, param in names.items():
        v = getattr(ns, attr)
        if v is not None and v is not False:
            out[param] = v
    return out


def _split_args(argv: list[str] | None) -> tuple[list[str], list[str]]:
    from rclpy.utilities import remove_ros_args

    full = list(sys.argv if argv is None else argv)
    return full, remove_ros_args(full)[1:]


def record_main(argv: list[str] | None = None) -> int:
    """Record topics into a rosbag2-compatible MCAP bag (see the module docstring)."""
    full, args = _split_args(argv)
    ns = _record_parser().parse_args(args)
    overrides = _overrides(ns, {'output': 'output', 'max_bag_size': 'max_bag_size',
                                'max_bag_duration': 'max_bag_duration', 'compression': 'compression',
                                'chunk_size': 'chunk_size', 'max_chunk_interval': 'max_chunk_interval',
                                'queue_depth': 'queue_depth', 'progress_period': 'progress_period'})
    if ns.topics:
        overrides['topics'] = list(ns.topics)
    if ns.all:
        overrides['topics'] = ['*']
    if ns.no_fsync:
        overrides['fsync'] = False

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from pa10_msgs_py.bag import BagError
    from pa10_msgs_py.bag_record import Recorder

    rclpy.init(args=full)
    executor = SingleThreadedExecutor()
    node = None
    code = 0
    try:
        node = Recorder(overrides)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagError, OSError, ValueError) as exc:
        sys.stderr.write(f'record: error: {exc}\n')
        code = EXIT_BAD_INPUT
    finally:
        if node is not None:
            summary_ok = True
            try:
                node.finish()
            except Exception as exc:  # noqa: BLE001 - the bag could not be finished: say so, exit 1
                sys.stderr.write(f'record: error finishing the bag: {exc}\n')
                summary_ok = False
            if not summary_ok or node.write_errors:
                code = code or 1
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def play_main(argv: list[str] | None = None) -> int:
    """Play a rosbag2 bag back with its original timing (see the module docstring)."""
    full, args = _split_args(argv)
    ns = _play_parser().parse_args(args)
    overrides = _overrides(ns, {'bag': 'bag', 'rate': 'rate', 'start_offset': 'start_offset', 'loop': 'loop',
                                'delay': 'delay', 'wait_for_subscribers': 'wait_for_subscribers',
                                'wait_timeout': 'wait_timeout', 'queue_depth': 'queue_depth'})
    if ns.topics:
        overrides['topics'] = list(ns.topics)

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from pa10_msgs_py.bag import BagError
    from pa10_msgs_py.bag_play import Player, print_summary

    rclpy.init(args=full)
    executor = SingleThreadedExecutor()
    node = None
    code = 0
    try:
        node = Player(overrides)
        executor.add_node(node)
        node.start()
        while not node.done.is_set():
            executor.spin_once(timeout_sec=0.1)
        if node.error is not None:
            code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagError, OSError, ValueError) as exc:
        sys.stderr.write(f'play: error: {exc}\n')
        code = EXIT_BAD_INPUT
    finally:
        if node is not None:
            node.stop()
            print_summary(node)
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
