"""The ``record`` node: record topics into a rosbag2-compatible MCAP bag (:mod:`pa10_msgs_py.bag`).

Behaviour (the ``ros2 bag record`` behaviour the suite needs, without rosbag2):

* Topics: the ``topics`` parameter (default: every suite topic of :data:`pa10_msgs_py.names.SUITE_TOPICS`),
  or ``['*']`` for every topic in the graph. Names resolve in the node's namespace. A topic is
  subscribed when its first publisher appears (the graph is re-scanned every ``discovery_period``);
  its type is the publishers' type, its schema and hash come from the installed interface files.
* QoS matched to the publishers as rosbag2 does: reliable when every publisher is reliable (else best
  effort), transient local when every publisher is (so a latched ``robot_description`` published
  before the recorder started is recorded), keep last ``queue_depth``. The publishers' offered
  profiles are stored in the bag, so playback offers the same QoS.
* Subscriptions are raw (``raw=True``): the bytes stored are the bytes received, never re-encoded.
  Callbacks only put ``(topic, bytes, receive time, source time)`` on a queue; a dedicated writer
  thread writes them (so a slow disk or a chunk compression never blocks the executor), and each
  subscription keeps ``queue_depth`` samples so a short stall of the executor loses nothing. The
  node runs on the ``SingleThreadedExecutor``: ``rclpy.experimental.EventsExecutor`` of the rclpy
  7.1.6 wheels never fires timers, is not stopped by ``rclpy.shutdown()`` and fails in
  ``spin_once`` (SystemError), so it cannot run this node (tried).
* Splitting by size (``max_bag_size``) and by duration (``max_bag_duration``); chunk compression.
* A progress line (messages, bytes, rate per topic) every ``progress_period`` on stdout.
* SIGINT / SIGTERM: subscriptions are destroyed, the queue drained, the last file finished
  (summary, indexes) and ``metadata.yaml`` written; a summary is printed; exit code 0.
* SIGKILL / power loss: see :mod:`pa10_msgs_py.bag` "Crash safety": every file stays readable up
  to its last complete chunk (``BagReader(path, recover=True)``, or the ``mcap`` library's
  ``NonSeekingReader``); at most the last ``max_chunk_interval`` seconds of messages are lost
  (with ``fsync`` true, also on power loss). ``metadata.yaml`` is written at each split and at the
  end, so after a kill it lists the files finished so far (or is missing before the first split).
  :func:`pa10_msgs_py.bag.recover_bag` rewrites such a bag into a complete one for other tools.
"""

from __future__ import annotations

import datetime
import queue
import sys
import threading
import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pa10_msgs_py.bag import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_MAX_CHUNK_INTERVAL,
    BagSummary,
    BagWriter,
    UnknownTypeError,
    message_class,
    message_definition,
    normalize_type_name,
    type_hash,
)
from pa10_msgs_py.names import SUITE_TOPICS
from pa10_msgs_py.params import Param, declare, values

#: ``topics`` value meaning every topic in the graph.
ALL_TOPICS = '*'
#: Longest wait of the writer thread for a message before it checks whether a chunk is due [s].
_WRITER_POLL = 0.05
#: Most messages the writer thread writes per lock acquisition.
_WRITER_BATCH = 1000
#: Topics never recorded with ``topics: ['*']`` (every node has them; rosbag2 skips them too).
_IGNORED = ('/parameter_events', '/rosout')

SCHEMA = (
    Param('output', '', 'bag folder to create; empty: rosbag2_YYYY_MM_DD-HH_MM_SS in the working directory',
          read_only=True),
    Param('topics', list(SUITE_TOPICS), "topics to record; ['*'] = every topic in the graph", read_only=True),
    Param('max_bag_size', 0, 'split to a new file when the current one reaches this size; 0 = never', 'B',
          (0, 2**62), read_only=True),
    Param('max_bag_duration', 0.0, 'split when the current file spans this much time; 0 = never', 's',
          (0.0, 1e9), read_only=True),
    Param('compression', 'zstd', 'chunk compression', read_only=True, choices=('zstd', 'lz4', 'none')),
    Param('chunk_size', DEFAULT_CHUNK_SIZE, 'close a chunk when its uncompressed size passes this', 'B',
          (1024, 2**30), read_only=True),
    Param('max_chunk_interval', DEFAULT_MAX_CHUNK_INTERVAL,
          'write the open chunk out at the latest after this time (bounds the loss on SIGKILL); 0 = by size only',
          's', (0.0, 3600.0), read_only=True),
    Param('fsync', True, 'fsync after every chunk flush, split and close (power-loss safety)', read_only=True),
    Param('queue_depth', 1000, 'history depth of each subscription (KEEP_LAST)', '', (1, 1_000_000),
          read_only=True),
    Param('discovery_period', 0.2, 'graph re-scan period for topics without publishers yet', 's', (0.01, 60.0)),
    Param('progress_period', 1.0, 'progress line period; 0 = no progress line', 's', (0.0, 3600.0)),
)


def default_output() -> str:
    """rosbag2's default bag name, ``rosbag2_YYYY_MM_DD-HH_MM_SS``."""
    return datetime.datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


def request_qos(offers: list[QoSProfile], depth: int) -> QoSProfile:
    """The subscription QoS that matches every offer (rosbag2's ``adapt_request_to_offers``).

    Reliable only when every publisher is reliable, transient local only when every publisher is;
    deadline and liveliness left unspecified (compatible with every publisher).
    """
    reliable = bool(offers) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers)
    latched = bool(offers) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class Recorder(Node):
    """Record topics into a bag; see the module docstring.

    Args:
        overrides: Parameter defaults from the command line (``record`` options).
        **kwargs: Passed to ``Node`` (``context``, ``parameter_overrides``, ...).

    Raises:
        pa10_msgs_py.bag.BagWriteError: the output exists, or a bad writer option.
    """

    def __init__(self, overrides: dict[str, Any] | None = None, **kwargs: Any) -> None:
        super().__init__('record', **kwargs)
        declare(self, SCHEMA, overrides)
        self.cfg = values(self, SCHEMA)
        self.output = self.cfg['output'] or default_output()
        self.writer = BagWriter(self.output, compression=self.cfg['compression'], chunk_size=self.cfg['chunk_size'],
                                max_chunk_interval=self.cfg['max_chunk_interval'],
                                max_bag_size=self.cfg['max_bag_size'],
                                max_bag_duration=self.cfg['max_bag_duration'], fsync=self.cfg['fsync'])
        self._all = ALL_TOPICS in self.cfg['topics']
        self._wanted = [] if self._all else [self.resolve_topic_name(t) for t in self.cfg['topics']]
        self._subs: dict[str, Any] = {}
        self._skipped: dict[str, str] = {}  # topic -> why it is not recorded (logged once)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()  # BagWriter is not thread-safe: writer thread vs add_topic
        self.counts: dict[str, int] = {}
        self.write_errors = 0
        self._finished: BagSummary | None = None
        self._start = time.monotonic()
        self._last_progress = (self._start, 0, {})
        self._thread = threading.Thread(target=self._write_loop, name='record-writer', daemon=True)
        self._thread.start()
        self._discovery = self.create_timer(self.cfg['discovery_period'], self._discover)
        self._progress = None
        if self.cfg['progress_period'] > 0:
            self._progress = self.create_timer(self.cfg['progress_period'], self._print_progress)
        self._discover()
        what = 'every topic' if self._all else ', '.join(self._wanted)
        self.get_logger().info(f'recording {what} into {self.output}')

    # --- discovery ---

    def _discover(self) -> None:
        if self._all:
            names = [n for n, _ in self.get_topic_names_and_types() if n not in _IGNORED]
        else:
            names = self._wanted
        for name in names:
            if name in self._subs or name in self._skipped:
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue
            types = sorted({i.topic_type for i in infos})
            if len(types) > 1:
                self._skip(name, f'publishers disagree on the type: {types}')
                continue
            try:
                self._subscribe(name, types[0], [i.qos_profile for i in infos])
            except UnknownTypeError as exc:
                self._skip(name, str(exc))

    def _skip(self, name: str, why: str) -> None:
        self._skipped[name] = why
        self.get_logger().error(f'not recording {name}: {why}')

    def _subscribe(self, name: str, type_name: str, offers: list[QoSProfile]) -> None:
        type_name = normalize_type_name(type_name)
        cls = message_class(type_name)
        definition, digest = message_definition(type_name), type_hash(type_name)
        with self._lock:
            self.writer.add_topic(name, type_name, offers, type_description_hash=digest, definition=definition)
        self.counts.setdefault(name, 0)
        put = self._queue.put

        def on_message(data: bytes, info: dict, topic: str = name) -> None:
            put((topic, data, info['received_timestamp'] or time.time_ns(), info['source_timestamp']))

        qos = request_qos(offers, self.cfg['queue_depth'])
        self._subs[name] = self.create_subscription(cls, name, on_message, qos, raw=True)
        self.get_logger().info(
            f'subscribed to {name} [{type_name}] ({qos.reliability.name.lower()}, {qos.durability.name.lower()})')

    # --- writing ---

    def _write_loop(self) -> None:
        get = self._queue.get
        while True:
            try:
                item = get(timeout=_WRITER_POLL)
            except queue.Empty:
                with self._lock:
                    if not self.writer.topics:
                        continue
                    try:
                        self.writer.flush_if_due()
                    except OSError as exc:
                        self._write_failed(exc)
                continue
            batch = [item]
            try:
                while len(batch) < _WRITER_BATCH:
                    batch.append(self._queue.get_nowait())
            except queue.Empty:
                pass
            with self._lock:
                for entry in batch:
                    if entry is None:
                        return
                    topic, data, received, source = entry
                    try:
                        self.writer.write(topic, data, received, source)
                    except OSError as exc:
                        self._write_failed(exc)
                        continue
                    self.counts[topic] += 1

    def _write_failed(self, exc: OSError) -> None:
        self.write_errors += 1
        if self.write_errors == 1 or self.write_errors % 1000 == 0:
            self.get_logger().error(f'writing {self.output} failed ({self.write_errors} times): {exc}')

    # --- progress and finish ---

    def progress_line(self) -> str:
        """``recording <bag>: N msgs, X MB, T s, queue Q | /topic R Hz (n) | ...``.

        Counts are messages written; rates are since the previous line; ``queue`` is what the
        writer thread has still to write.
        """
        now = time.monotonic()
        t_last, _n_last, counts_last = self._last_progress
        dt = max(now - t_last, 1e-9)
        counts = dict(self.counts)
        total = sum(counts.values())
        parts = [f'recording {self.output}: {total} msgs, {self.writer.bytes_written / 1e6:.2f} MB, '
                 f'{now - self._start:.1f} s, queue {self._queue.qsize()}']
        for topic, n in sorted(counts.items()):
            parts.append(f'{topic} {(n - counts_last.get(topic, 0)) / dt:.1f} Hz ({n})')
        self._last_progress = (now, total, counts)
        return ' | '.join(parts)

    def _print_progress(self) -> None:
        line = self.progress_line()
        if sys.stdout.isatty():
            sys.stdout.write('\r\x1b[K' + line)
        else:
            sys.stdout.write(line + '\n')
        sys.stdout.flush()

    def finish(self) -> BagSummary:
        """Stop recording: no more callbacks, drain the queue, finish the bag. Idempotent.

        Returns:
            What was written (files, counts, bytes, times).
        """
        if self._finished is None:
            for timer in (self._discovery, self._progress):
                if timer is not None:
                    self.destroy_timer(timer)
            for sub in self._subs.values():
                self.destroy_subscription(sub)
            self._queue.put(None)
            self._thread.join()
            with self._lock:
                self._finished = self.writer.close()
            if sys.stdout.isatty() and self._progress is not None:
                sys.stdout.write('\n')
            s = self._finished
            lines = [f'recorded {s.message_count} messages, {s.bytes_written / 1e6:.3f} MB, '
                     f'{s.duration_ns * 1e-9:.3f} s, {len(s.files)} file(s) into {s.path}']
            lines += [f'  {t.name} [{t.type}]: {t.message_count}' for t in s.topics]
            if self.write_errors:
                lines.append(f'  {self.write_errors} write errors')
            sys.stdout.write('\n'.join(lines) + '\n')
            sys.stdout.flush()
        return self._finished

