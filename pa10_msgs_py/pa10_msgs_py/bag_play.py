"""The ``play`` node: republish a rosbag2 MCAP bag with its original timing.

* Messages are published in log-time order; message ``i`` goes out at
  ``t_start + (log_time_i - log_time_first - start_offset) / rate`` on the monotonic clock, from a
  dedicated playback thread (the executor keeps serving the node meanwhile). The stored bytes are
  published as they are (``publish(bytes)``), never decoded.
* ``topics`` selects topics (default ``['*']``: all), ``start_offset`` skips the first seconds of the
  bag, ``rate`` scales time, ``loop`` restarts at the end.
* Each topic's publisher offers the QoS stored in the bag (rosbag2's
  ``adapt_offer_to_recorded_offers``): the recorded profile when all recorded publishers agree on
  the policies that affect compatibility; otherwise, and for bags without QoS metadata, reliable
  volatile. History is keep-last ``queue_depth`` (1000) for volatile topics, deeper than rosbag2's 10
  so that a reliable subscriber lagging behind a fast playback loses nothing, and 10 for
  transient-local topics. So a latched ``robot_description`` is republished
  transient local and late subscribers still get it.
* ``wait_for_subscribers`` holds the start until every publisher has that many subscribers
  (bounded by ``wait_timeout``; transient-local publishers excepted, since late subscribers get
  their messages anyway), then ``delay`` seconds pass before the first message.
* At the end the player waits (at most ``ack_timeout``) until reliable subscribers acknowledged every
  message, then prints a summary (messages, and how late they went out: median, p99, max).
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from pa10_msgs_py.bag import INFINITE_NS, BagReader, TopicInfo, UnknownTypeError, message_class
from pa10_msgs_py.params import Param, declare, values

#: ``topics`` value meaning every topic of the bag.
ALL_TOPICS = '*'
#: History depth of the playback publishers (rosbag2's ``Rosbag2QoS`` default).
DEFAULT_DEPTH = 10

SCHEMA = (
    Param('bag', '', 'bag folder or .mcap file to play', read_only=True),
    Param('topics', [ALL_TOPICS], "topics to play; ['*'] = every topic of the bag", read_only=True),
    Param('rate', 1.0, 'playback rate factor (2.0 = twice as fast)', '', (0.01, 100.0), read_only=True),
    Param('start_offset', 0.0, 'skip this much of the bag from its first message', 's', (0.0, 1e9), read_only=True),
    Param('loop', False, 'restart from the beginning at the end', read_only=True),
    Param('delay', 0.0, 'wait this long before the first message (after wait_for_subscribers)', 's',
          (0.0, 3600.0), read_only=True),
    Param('wait_for_subscribers', 0, 'before starting, wait until every publisher has this many subscribers',
          '', (0, 1000), read_only=True),
    Param('queue_depth', 1000,
          'history depth of the publishers of volatile topics (rosbag2: 10; deeper loses nothing when a '
          'reliable subscriber lags at high rates); transient-local topics keep 10', '', (1, 1_000_000),
          read_only=True),
    Param('ack_timeout', 5.0, 'at the end, wait this long at most for reliable subscribers to acknowledge '
          'every message', 's', (0.0, 3600.0), read_only=True),
    Param('wait_timeout', 10.0, 'longest wait for wait_for_subscribers (then play anyway)', 's', (0.0, 3600.0),
          read_only=True),
)


def _duration(d: dict[str, int]) -> Duration:
    ns = d['sec'] * 1_000_000_000 + d['nsec']
    return Duration(nanoseconds=min(ns, INFINITE_NS))


def _compatible(a: dict[str, Any], b: dict[str, Any]) -> bool:
    keys = ('reliability', 'durability', 'deadline', 'liveliness', 'liveliness_lease_duration')
    return all(a[k] == b[k] for k in keys)


def offer_qos(topic: TopicInfo, depth: int = DEFAULT_DEPTH) -> QoSProfile:
    """The QoS to offer when replaying ``topic`` (rosbag2's ``adapt_offer_to_recorded_offers``).

    Args:
        topic: The topic, with the offered profiles recorded in the bag.
        depth: History depth of a volatile topic (history does not affect QoS compatibility);
            transient-local topics keep rosbag2's 10, since a late subscriber gets all of them.
    """
    profiles = topic.offered_qos_profiles
    if not profiles or not all(_compatible(profiles[0], p) for p in profiles[1:]):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
    p = profiles[0]

    def policy(enum: Any, name: str) -> Any:
        return enum.SYSTEM_DEFAULT if name == 'unknown' else enum[name.upper()]

    durability = policy(DurabilityPolicy, p['durability'])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST,
                      depth=DEFAULT_DEPTH if durability == DurabilityPolicy.TRANSIENT_LOCAL else depth,
                      reliability=policy(ReliabilityPolicy, p['reliability']),
                      durability=durability,
                      deadline=_duration(p['deadline']), lifespan=_duration(p['lifespan']),
                      liveliness=policy(LivelinessPolicy, p['liveliness']),
                      liveliness_lease_duration=_duration(p['liveliness_lease_duration']),
                      avoid_ros_namespace_conventions=p['avoid_ros_namespace_conventions'])


class Player(Node):
    """Play a bag back; see the module docstring.

    Args:
        overrides: Parameter defaults from the command line (``play`` options).
        **kwargs: Passed to ``Node``.

    Raises:
        pa10_msgs_py.bag.BagError: no bag, a corrupt bag, a selected topic missing from the bag or of
            a type not installed here.
    """

    def __init__(self, overrides: dict[str, Any] | None = None, **kwargs: Any) -> None:
        super().__init__('play', **kwargs)
        declare(self, SCHEMA, overrides)
        self.cfg = values(self, SCHEMA)
        if not self.cfg['bag']:
            raise FileNotFoundError('play: no bag given (play BAG, or -p bag:=BAG)')
        self.reader = BagReader(self.cfg['bag'])
        selected = self.cfg['topics']
        if ALL_TOPICS in selected:
            names = sorted(self.reader.topics)
        else:
            names = sorted(self.reader.resolve_topics(selected) or ())
        self.topics = [self.reader.topics[n] for n in names]
        classes = {}
        for t in self.topics:
            try:
                classes[t.name] = message_class(t.type)
            except UnknownTypeError as exc:
                raise UnknownTypeError(t.type, str(exc).split(': ', 1)[-1] +
                                       '; leave the topic out with --topics', topic=t.name) from None
        qos = {t.name: offer_qos(t, self.cfg['queue_depth']) for t in self.topics}
        self._latched = {n for n, q in qos.items() if q.durability == DurabilityPolicy.TRANSIENT_LOCAL}
        self.publishers_ = {t.name: self.create_publisher(classes[t.name], t.name, qos[t.name]) for t in self.topics}
        self.done = threading.Event()
        self._stop = threading.Event()
        self.published = 0
        self.lateness: list[float] = []  # [s] how late each message went out
        self.error: Exception | None = None  # why playback stopped early, if it failed
        self._thread = threading.Thread(target=self._play, name='play', daemon=True)

    def start(self) -> None:
        """Start the playback thread."""
        self._thread.start()

    def stop(self) -> None:
        """Stop playback (returns when the thread has ended)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def _wait_for_subscribers(self) -> None:
        need = self.cfg['wait_for_subscribers']
        if not need:
            return
        deadline = time.monotonic() + self.cfg['wait_timeout']
        while not self._stop.is_set():
            short = [n for n, p in self.publishers_.items()
                     if n not in self._latched and p.get_subscription_count() < need]
            if not short:
                return
            if time.monotonic() >= deadline:
                self.get_logger().warning(f'playing although {short} have fewer than {need} subscribers')
                return
            self._stop.wait(0.01)  # polling the graph with a bound

    def _wait_for_acks(self) -> None:
        """Let reliable subscribers receive the last messages before the process exits."""
        deadline = time.monotonic() + self.cfg['ack_timeout']
        for name, pub in self.publishers_.items():
            if pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9))):
                self.get_logger().warning(f'{name}: not every subscriber acknowledged the last messages')

    def _play(self) -> None:
        try:
            self._wait_for_subscribers()
            if self.cfg['delay'] and self._stop.wait(self.cfg['delay']):
                return
            rate = self.cfg['rate']
            names = [t.name for t in self.topics]
            bag_start = self.reader.start_time_ns + int(self.cfg['start_offset'] * 1e9)
            while not self._stop.is_set():
                wall_start = time.monotonic_ns()
                played_before = self.published
                for raw in self.reader.raw_messages(names, start_ns=bag_start):
                    target = wall_start + (raw.log_time_ns - bag_start) / rate
                    remaining = (target - time.monotonic_ns()) * 1e-9
                    if remaining > 0 and self._stop.wait(remaining):
                        return
                    if self._stop.is_set():
                        return
                    self.publishers_[raw.topic].publish(raw.data)
                    self.lateness.append((time.monotonic_ns() - target) * 1e-9)
                    self.published += 1
                if not self.cfg['loop'] or self.published == played_before:  # nothing to loop over
                    break
            self._wait_for_acks()
        except Exception as exc:  # noqa: BLE001 - reported, and main() exits non-zero
            self.get_logger().error(f'playback failed: {exc}')
            self.error = exc
        finally:
            self.done.set()

    def summary(self) -> str:
        """``played N messages ...; lateness median / p99 / max [ms]``."""
        late = np.asarray(self.lateness) * 1e3
        if late.size:
            stats = (f'; lateness median {np.median(late):.3f} ms, p99 {np.percentile(late, 99):.3f} ms, '
                     f'max {late.max():.3f} ms')
        else:
            stats = ''
        return f'played {self.published} messages of {len(self.topics)} topic(s) from {self.cfg["bag"]}{stats}'


def print_summary(player: Player) -> None:
    """Print the player's summary on stdout."""
    sys.stdout.write(player.summary() + '\n')
    sys.stdout.flush()
