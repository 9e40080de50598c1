"""Integration tests of the ``record`` and ``play`` executables (real processes over DDS, launch-free).

Tolerances stated here:

* recording: nothing lost, nothing altered (count and every field of every message, checked
  against the sequence-number-determined content the publisher sent);
* SIGKILL: the bag reads back up to its last complete chunk: a gap-free prefix of what was
  sent, reaching to within ``max_chunk_interval`` + 1.5 s (writer poll and scheduling margin on
  this shared 2-core machine) of the kill;
* playback timing: the publish times of the played messages (DDS source timestamps) against the
  bag's log times scaled by the rate, after removing the median offset: median error within 5 ms,
  95th percentile within 25 ms, total span within 3 % + 20 ms.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import re
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import zstandard
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader as RosbagsReader
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from pa10_msgs_py import bag
from pa10_msgs_py.names import LATCHED_QOS, STATE_QOS, STATE_RECORD_QOS
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration

HELPER_PATH = Path(__file__).with_name('bag_test_publisher.py')
_spec = importlib.util.spec_from_file_location('bag_test_publisher', HELPER_PATH)
helper = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(helper)

T0 = 1_700_000_000_000_000_000  # [ns]


class Publisher:
    """The helper publisher as a child process in the harness's domain."""

    def __init__(self, ros: RosHarness, duration: float, topics: list[str]) -> None:
        self.out_path = Path(ros.log_dir) / f'publisher.{time.monotonic_ns()}.out'
        self._out = open(self.out_path, 'wb')  # noqa: SIM115 - closed in stop()
        self.popen = subprocess.Popen([sys.executable, '-P', str(HELPER_PATH), '--duration', str(duration),
                                       '--topics', *topics], stdout=self._out, stderr=subprocess.STDOUT,
                                      env=ros.child_env(), start_new_session=True)

    def output(self) -> str:
        return self.out_path.read_text(errors='replace')

    def counts(self) -> dict[str, int]:
        return {'/' + t: int(n) for t, n in re.findall(r'published (\S+) (\d+)', self.output())}

    def stop(self) -> None:
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(10)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self._out.close()


@contextlib.contextmanager
def publisher(ros: RosHarness, duration: float, topics: list[str]):
    p = Publisher(ros, duration, topics)
    try:
        yield p
    finally:
        p.stop()


def recorded_counts(output: str) -> dict[str, int]:
    """Per-topic counts of the recorder's last progress line."""
    lines = [ln for ln in output.splitlines() if ln.startswith('recording ')]
    return {t: int(n) for t, n in re.findall(r'(/\S+) [\d.]+ Hz \((\d+)\)', lines[-1])} if lines else {}


def wait_recorded(ros: RosHarness, rec, expected: dict[str, int], timeout: float) -> None:
    ros.wait_until(lambda: all(recorded_counts(rec.output()).get(t, -1) >= n for t, n in expected.items()),
                   timeout, f'the recorder to write {expected}')


def check_content(reader: bag.BagReader, expected: dict[str, int]) -> None:
    """Every message of every topic is make(topic, seq) for seq = 0, 1, ... (no loss, no change)."""
    seqs: dict[str, list[int]] = {t: [] for t in expected}
    for topic, msg, _t in reader.messages(list(expected)):
        seq = int(msg.header.frame_id[3:])
        assert msg == helper.make(topic.lstrip('/'), seq), f'{topic} message {seq} altered'
        seqs[topic].append(seq)
    for topic, n in expected.items():
        assert seqs[topic] == list(range(n)), f'{topic}: {len(seqs[topic])} of {n} recorded in order'


def test_record_suite_topics_at_full_rate_loses_nothing(tmp_path):
    """7 suite topics, joint_states and command/velocity at 500 Hz, for 10 s from another process."""
    out = tmp_path / 'session'
    streams = list(helper.STREAMS)
    with RosHarness() as ros, publisher(ros, 10.0, streams) as pub:
        ros.wait_for_publishers('robot_description')  # latched, published before the recorder exists
        rec = ros.run('pa10_msgs_py', 'record', arguments=[
            '-o', str(out), '--progress-period', '0.5', 'robot_description', *streams])
        ros.wait_until(lambda: 'done' in pub.output(), 60.0, 'the publisher to finish')
        expected = pub.counts()
        assert expected['/joint_states'] == 5000 and len(expected) == 6
        wait_recorded(ros, rec, {**expected, '/robot_description': 1}, 20.0)
        graph_hash = ros.node.get_publishers_info_by_topic('/joint_states')[0].topic_type_hash
        rec.send_signal(signal.SIGINT)
        assert rec.wait(20.0) == 0, rec.report()
    total = sum(expected.values()) + 1
    assert f'recorded {total} messages' in rec.output()
    reader = bag.BagReader(out)
    assert not reader.truncated
    check_content(reader, expected)
    latched = reader.topics['/robot_description']
    assert latched.message_count == 1
    assert latched.offered_qos_profiles[0]['durability'] == 'transient_local'
    assert reader.topics['/joint_states'].offered_qos_profiles[0]['reliability'] == 'reliable'
    assert reader.topics['/joint_states'].type_description_hash == str(graph_hash)
    ((_t, description, _),) = list(reader.messages('robot_description'))
    assert description.data == helper.ROBOT_DESCRIPTION_TEXT
    with RosbagsReader(out) as r:  # the independent reader opens the folder
        assert r.message_count == total
        assert r.topics['/joint_states'].msgcount == 5000


def test_sigterm_finishes_a_split_bag(tmp_path):
    out = tmp_path / 'split'
    with RosHarness() as ros:
        rec = ros.run('pa10_msgs_py', 'record', arguments=[
            '-o', str(out), '--progress-period', '0.2', '--max-bag-duration', '0.5', '--all'])
        with publisher(ros, 2.0, ['joint_states']) as pub:
            ros.wait_until(lambda: 'done' in pub.output(), 30.0, 'the publisher to finish')
            expected = pub.counts()
            wait_recorded(ros, rec, expected, 20.0)
        rec.send_signal(signal.SIGTERM)
        assert rec.wait(20.0) == 0, rec.report()
    assert (out / 'metadata.yaml').is_file()
    reader = bag.BagReader(out)
    assert len(reader.files) >= 3  # 2 s of data in files of 0.5 s
    assert set(reader.topics) == {'/joint_states', '/robot_description'}  # --all: no /rosout, /parameter_events
    check_content(reader, expected)
    with RosbagsReader(out) as r:
        assert r.message_count == expected['/joint_states'] + 1


def test_sigkill_leaves_a_bag_readable_up_to_the_last_chunk(tmp_path):
    out = tmp_path / 'killed'
    interval = 0.25  # [s] max_chunk_interval
    with RosHarness() as ros:
        rec = ros.run('pa10_msgs_py', 'record', expect_failure=True, arguments=[
            '-o', str(out), '--progress-period', '0.2', '--max-chunk-interval', str(interval), 'joint_states'])
        with publisher(ros, 6.0, ['joint_states']):
            wait_recorded(ros, rec, {'/joint_states': 1000}, 30.0)
            kill_ns = time.time_ns()
            os.kill(rec.pid, signal.SIGKILL)
            assert rec.wait(10.0) == -signal.SIGKILL
    assert not (out / 'metadata.yaml').exists()
    with pytest.raises(bag.BagFormatError, match='recover=True'):
        bag.BagReader(out)
    reader = bag.BagReader(out, recover=True)
    n = reader.topics['/joint_states'].message_count
    assert n >= 500
    check_content(reader, {'/joint_states': n})
    assert reader.end_time_ns >= kill_ns - int((interval + 1.5) * 1e9)
    # The mcap library's non-seeking reader reads the same messages, then stops at the cut.
    (mcap_file,) = reader.files
    seen = 0
    with open(mcap_file, 'rb') as f, contextlib.suppress(McapError, zstandard.ZstdError, struct.error, ValueError):
        for _schema, channel, _message in NonSeekingReader(f).iter_messages(log_time_order=False):
            assert channel.topic == '/joint_states'
            seen += 1
    assert seen == n
    # recover_bag rewrites it into a complete bag that the independent reader opens.
    summary = bag.recover_bag(out, tmp_path / 'recovered')
    assert summary.message_count == n
    with RosbagsReader(tmp_path / 'recovered') as r:
        assert r.message_count == n


# --- play ----------------------------------------------------------------------------------------

def make_bag(path: Path, offsets_ms: list[float]) -> None:
    """joint_states at the given log-time offsets [ms] (seq in position[0]), a latched robot_description."""
    with bag.BagWriter(path) as w:
        w.add_topic('robot_description', 'std_msgs/msg/String', [LATCHED_QOS])
        w.add_topic('joint_states', 'sensor_msgs/msg/JointState', [STATE_QOS])
        w.write_message('robot_description', String(data='<robot/>'), T0)
        for i, off in enumerate(offsets_ms):
            w.write_message('joint_states', JointState(position=[float(i)]), T0 + int(off * 1e6))


class Stamped:
    """joint_states as (seq, DDS source timestamp [ns]): when the player published, free of this
    process's executor latency (the machine is shared; the subscriber side would measure itself)."""

    def __init__(self, ros: RosHarness) -> None:
        self.collector = ros.collect('joint_states', JointState, STATE_RECORD_QOS, with_info=True)

    @property
    def items(self) -> list[tuple[int, int]]:
        with self.collector._cond:
            pairs = list(zip(self.collector.messages, self.collector.infos))
        return [(int(m.position[0]), info['source_timestamp']) for m, info in pairs]

    def seqs(self) -> list[int]:
        return [s for s, _ in self.items]

    def wait_for_count(self, ros: RosHarness, n: int, timeout: float) -> None:
        self.collector.wait_for_count(n, timeout)


def timing_errors(stamped: Stamped, offsets_ms: np.ndarray, rate: float) -> np.ndarray:
    """Publish-time offset minus the bag's (scaled) offset [s], per message, relative to the first."""
    seq = np.array([s for s, _ in stamped.items])
    sent = np.array([t for _, t in stamped.items], dtype=np.int64)
    expected = (offsets_ms[seq] - offsets_ms[seq[0]]) * 1e-3 / rate
    return (sent - sent[0]) * 1e-9 - expected


def assert_timing(err: np.ndarray, span: float) -> None:
    centred = np.abs(err - np.median(err))  # a late first message shifts everything: judge the pacing
    assert np.median(centred) < 0.005, f'median timing error {np.median(centred) * 1e3:.1f} ms'
    assert np.percentile(centred, 95) < 0.025, f'p95 timing error {np.percentile(centred, 95) * 1e3:.1f} ms'
    assert abs(err[-1] - err[0]) < 0.03 * span + 0.02, f'span off by {(err[-1] - err[0]) * 1e3:.1f} ms'


def test_play_reproduces_timing_and_qos(tmp_path):
    # 300 messages over 1.5 s with 2 ms / 8 ms alternating gaps, one 200 ms pause.
    gaps = np.tile([2.0, 8.0], 150)
    gaps[150] = 200.0
    offsets = np.concatenate([[0.0], np.cumsum(gaps[:-1])])
    make_bag(tmp_path / 'b', list(offsets))
    with RosHarness() as ros:
        states = Stamped(ros)
        play = ros.run('pa10_msgs_py', 'play', arguments=[str(tmp_path / 'b'), '--wait-for-subscribers', '1'])
        states.wait_for_count(ros, 1, 20.0)
        # Subscribe to the latched topic only now, after it was published: transient local delivers it.
        latched_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
        description = ros.collect('robot_description', String, latched_qos)
        description.wait_for_count(1, 10.0)
        info = ros.node.get_publishers_info_by_topic('/robot_description')
        assert info and info[0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        states.wait_for_count(ros, len(offsets), 20.0)
        assert play.wait(20.0) == 0, play.report()
    assert description.messages[0].data == '<robot/>'
    assert states.seqs() == list(range(len(offsets)))
    assert_timing(timing_errors(states, offsets, 1.0), offsets[-1] * 1e-3)
    assert re.search(r'played 301 messages .* lateness median', play.output())


def test_play_rate_offset_selection_and_loop(tmp_path):
    offsets = np.arange(200) * 5.0  # 200 Hz for 1 s
    make_bag(tmp_path / 'b', list(offsets))
    with RosHarness() as ros:
        states = Stamped(ros)
        description = ros.collect('robot_description', String, LATCHED_QOS)
        play = ros.run('pa10_msgs_py', 'play', arguments=[
            str(tmp_path / 'b'), '--topics', 'joint_states', '--rate', '2.0', '--start-offset', '0.5',
            '--wait-for-subscribers', '1'])
        assert play.wait(20.0) == 0, play.report()
        states.wait_for_count(ros, 100, 5.0)
        assert not description.messages  # not selected
        assert states.seqs() == list(range(100, 200))  # from 0.5 s on
        assert_timing(timing_errors(states, offsets, 2.0), (offsets[-1] - offsets[100]) * 1e-3 / 2.0)

        looped = ros.collect('joint_states', JointState, STATE_RECORD_QOS)
        loop = ros.run('pa10_msgs_py', 'play', arguments=[
            str(tmp_path / 'b'), '--rate', '4.0', '--loop', '--wait-for-subscribers', '2'])
        looped.wait_for_count(450, 20.0)  # more than two passes of 200
        loop.send_signal(signal.SIGINT)
        assert loop.wait(10.0) == 0, loop.report()
    seq = [int(m.position[0]) for m in looped.messages[:450]]
    assert seq[:200] == list(range(200)) and seq[200:400] == list(range(200)) and seq[400] == 0


def test_bad_input_gives_clear_errors(tmp_path):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'not an mcap file' * 20)
    with bag.BagWriter(tmp_path / 'foreign') as w:
        w.add_topic('joint_states', 'sensor_msgs/msg/JointState')
        w.add_topic('foreign', 'foo_msgs/msg/Bar', definition='float64 x\n', type_description_hash='')
        w.write_message('joint_states', JointState(position=[1.0]), T0)
        w.write('foreign', bytes.fromhex('00010000000000000000f03f'), T0 + 1)
    (tmp_path / 'exists').mkdir()
    (tmp_path / 'exists' / 'x').write_text('x')
    cases = [
        ('play', [str(tmp_path / 'missing')], 2, 'no such bag'),
        ('play', [str(junk)], 2, 'not an MCAP file'),
        ('play', [str(tmp_path / 'foreign')], 2, "unknown message type 'foo_msgs/msg/Bar' (topic '/foreign')"),
        ('play', [str(tmp_path / 'foreign'), '--topics', 'nope'], 2, "topic 'nope' is not in the bag"),
        ('play', [str(tmp_path / 'foreign'), '--topics', 'joint_states'], 0, 'played 1 messages'),
        ('record', ['-o', str(tmp_path / 'exists'), 'joint_states'], 2, 'already exists'),
    ]
    with RosHarness() as ros:
        procs = [(ros.run('pa10_msgs_py', exe, arguments=args, expect_failure=True), code, text)
                 for exe, args, code, text in cases]
        for p, code, text in procs:
            assert p.wait(30.0) == code, p.report()
            assert text in p.output(), p.report()
