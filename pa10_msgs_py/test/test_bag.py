"""Unit tests of pa10_msgs_py.bag: writer, reader, rosbags as the independent reader, recovery, errors."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped, TwistStamped
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pa10_msgs_py import bag
from pa10_msgs_py.msg import DriverState, KinematicState, ServoStatus
from pa10_msgs_py.names import JOINT_NAMES, LATCHED_QOS, STATE_QOS

T0 = 1_700_000_000_000_000_000  # [ns] an arbitrary epoch time
DT = 2_000_000  # [ns] 500 Hz


def stamp(i: int) -> Time:
    ns = T0 + i * DT
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def joint_state(i: int) -> JointState:
    m = JointState()
    m.header.stamp = stamp(i)
    m.header.frame_id = f'frame{i}'
    m.name = list(JOINT_NAMES)
    m.position = [i + 0.1 * k for k in range(7)]
    m.velocity = [-i - 0.01 * k for k in range(7)]
    m.effort = [1e-3 * i * k for k in range(7)]
    return m


def pose(i: int) -> PoseStamped:
    m = PoseStamped()
    m.header.stamp = stamp(i)
    m.header.frame_id = 'pa10_base_link'
    m.pose.position.x, m.pose.position.y, m.pose.position.z = 0.1 * i, -0.2, 0.3 + i
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = 0.5, -0.5, 0.5, 0.5
    return m


def twist(i: int) -> TwistStamped:
    m = TwistStamped()
    m.header.stamp = stamp(i)
    m.header.frame_id = 'pa10_flange'
    m.twist.linear.x, m.twist.linear.y, m.twist.linear.z = 0.01 * i, 0.02, -0.03
    m.twist.angular.x, m.twist.angular.y, m.twist.angular.z = -0.1, 0.2 * i, 0.3
    return m


def trajectory(i: int) -> JointTrajectory:
    m = JointTrajectory()
    m.header.stamp = stamp(i)
    m.joint_names = list(JOINT_NAMES)
    for k in range(3):
        p = JointTrajectoryPoint()
        p.positions = [k + 0.1 * j for j in range(7)]
        p.velocities = [0.01 * j for j in range(7)]
        p.accelerations = [-0.02 * j for j in range(7)]
        p.effort = [float(i)] * 7
        p.time_from_start = Duration(sec=k, nanosec=5000 * k + i)
        m.points.append(p)
    return m


def driver_state(i: int) -> DriverState:
    m = DriverState()
    m.header.stamp = stamp(i)
    m.backend = 'sim'
    m.mode = DriverState.MODE_VELOCITY
    m.enabled, m.brakes_engaged, m.estop_latched, m.fault = True, False, True, i % 2 == 0
    m.fault_message = f'fault {i}'
    m.alarm_codes = [k * 3 + i for k in range(7)]
    m.comm_alarm_code = 65535
    m.at_limit = [k % 2 == 0 for k in range(7)]
    m.command_timed_out, m.trajectory_active = True, True
    m.cycles, m.missed_cycles, m.max_consecutive_missed = 2**63 + i, 17, 4_000_000_000
    m.period_target, m.period_mean, m.period_p99, m.period_max, m.compute_mean = 0.002, 0.00201, 0.0024, 0.009, 1e-4
    m.commands_accepted, m.commands_rejected, m.commands_wrong_mode = 10, 2, 1
    m.commands_clamped, m.command_timeouts = 3, 4
    m.last_rejection = 'NaN in command'
    return m


def kinematic_state(i: int) -> KinematicState:
    m = KinematicState()
    m.header.stamp = stamp(i)
    m.positions = [0.1 * k - i for k in range(7)]
    m.flange_pose.position.x = 0.5
    m.flange_pose.orientation.w = 1.0
    m.arm_angle, m.arm_angle_valid, m.configuration = 0.25, True, -3
    m.manipulability, m.condition_number, m.min_singular_value = 0.04, float('inf'), 0.0
    m.near_elbow_singularity, m.near_wrist_singularity, m.near_shoulder_singularity = True, False, True
    return m


def servo_status(i: int) -> ServoStatus:
    m = ServoStatus()
    m.header.stamp = stamp(i)
    m.code = ServoStatus.HALT_FOR_SINGULARITY
    m.message = 'halt'
    m.active_input = 'twist'
    m.condition_number, m.arm_angle, m.arm_angle_target = 123.0, -0.5, 0.5
    m.velocity_scale, m.position_error, m.orientation_error = 0.5, 1e-4, 2e-4
    m.invalid_commands = 7
    return m


#: topic → (type, factory); every message type the issue lists plus the suite's own.
SAMPLES = {
    '/joint_states': ('sensor_msgs/msg/JointState', joint_state),
    '/servo/pose': ('geometry_msgs/msg/PoseStamped', pose),
    '/servo/twist': ('geometry_msgs/msg/TwistStamped', twist),
    '/joint_trajectory': ('trajectory_msgs/msg/JointTrajectory', trajectory),
    '/driver_state': ('pa10_msgs_py/msg/DriverState', driver_state),
    '/kinematic_state': ('pa10_msgs_py/msg/KinematicState', kinematic_state),
    '/servo/status': ('pa10_msgs_py/msg/ServoStatus', servo_status),
}
N = 20


def write_samples(path: Path, **kwargs) -> dict[str, list]:
    """Write N messages of every SAMPLES topic plus a latched robot_description; return what was written."""
    written: dict[str, list] = {t: [] for t in SAMPLES}
    with bag.BagWriter(path, **kwargs) as w:
        w.add_topic('robot_description', 'std_msgs/msg/String', [LATCHED_QOS])
        w.write_message('robot_description', String(data='<robot name="pa10"/>'), T0 - 1)
        for topic, (type_name, _) in SAMPLES.items():
            w.add_topic(topic, type_name, [STATE_QOS])
        for i in range(N):
            for k, (topic, (_, make)) in enumerate(SAMPLES.items()):
                msg = make(i)
                w.write_message(topic, msg, T0 + i * DT + k)
                written[topic].append(msg)
    return written


def assert_same(ours, theirs, path: str = 'msg') -> None:
    """Every field of an rclpy message equals the field of a rosbags message (recursively)."""
    for name in ours.get_fields_and_field_types():
        a, b = getattr(ours, name), getattr(theirs, name)
        where = f'{path}.{name}'
        if hasattr(a, 'get_fields_and_field_types'):
            assert_same(a, b, where)
        elif isinstance(a, list) and a and hasattr(a[0], 'get_fields_and_field_types'):
            assert len(a) == len(b), where
            for k, (x, y) in enumerate(zip(a, b)):
                assert_same(x, y, f'{where}[{k}]')
        elif isinstance(a, (str, bool, int, float)):
            assert a == b, f'{where}: {a!r} != {b!r}'
        else:
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=where)


# --- round trips ---------------------------------------------------------------------------------

def test_round_trip_through_our_reader(tmp_path):
    written = write_samples(tmp_path / 'b')
    with bag.BagReader(tmp_path / 'b') as r:
        assert r.message_count == N * len(SAMPLES) + 1
        assert r.ros_distro == 'jazzy'
        got: dict[str, list] = {t: [] for t in SAMPLES}
        times = []
        for topic, msg, t in r.messages():
            times.append(t)
            if topic in got:
                got[topic].append(msg)
            else:
                assert topic == '/robot_description' and msg.data == '<robot name="pa10"/>'
        assert times == sorted(times)
        for topic, msgs in written.items():
            assert r.topics[topic].type == SAMPLES[topic][0]
            assert r.topics[topic].message_count == N
            assert got[topic] == msgs, topic  # rclpy __eq__ compares every field


def test_round_trip_through_rosbags_reader(tmp_path):
    written = write_samples(tmp_path / 'b')
    with AnyReader([tmp_path / 'b']) as r:
        assert {c.topic for c in r.connections} == {*SAMPLES, '/robot_description'}
        got: dict[str, list] = {t: [] for t in SAMPLES}
        for conn, _t, raw in r.messages():
            if conn.topic in got:
                got[conn.topic].append(r.deserialize(raw, conn.msgtype))
        for topic, msgs in written.items():
            assert len(got[topic]) == N
            for k, (ours, theirs) in enumerate(zip(msgs, got[topic])):
                assert_same(ours, theirs, f'{topic}[{k}]')


def test_rosbags_opens_the_folder_and_reads_metadata_yaml(tmp_path):
    write_samples(tmp_path / 'b')
    with RosbagsReader(tmp_path / 'b') as r:
        assert r.message_count == N * len(SAMPLES) + 1
        assert r.ros_distro == 'jazzy'
        assert r.start_time == T0 - 1
        assert r.end_time == T0 + (N - 1) * DT + len(SAMPLES) - 1 + 1  # rosbags: end is exclusive
        topics = r.topics
        assert topics['/joint_states'].msgcount == N
        latched = [c for c in r.connections if c.topic == '/robot_description'][0]
        assert latched.ext.offered_qos_profiles[0].durability.name == 'TRANSIENT_LOCAL'
        assert latched.digest.startswith('RIHS01_')


def test_lone_mcap_opens_in_both_readers(tmp_path):
    write_samples(tmp_path / 'b')
    lone = tmp_path / 'lone.mcap'
    shutil.copy(tmp_path / 'b' / 'b_0.mcap', lone)
    assert bag.BagReader(lone).message_count == N * len(SAMPLES) + 1
    with AnyReader([lone]) as r:
        assert r.message_count == N * len(SAMPLES) + 1


def test_reads_a_bag_written_by_rosbags(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    Time_, Header = store.types['builtin_interfaces/msg/Time'], store.types['std_msgs/msg/Header']
    JS = store.types['sensor_msgs/msg/JointState']
    with RosbagsWriter(tmp_path / 'rb', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=store,
                                offered_qos_profiles=parse_qos(bag.dump_qos_profiles([STATE_QOS])))
        for i in range(N):
            m = JS(header=Header(stamp=Time_(sec=i, nanosec=7), frame_id='f'), name=['a', 'b'],
                   position=np.array([i, 2.0 * i]), velocity=np.array([]), effort=np.array([1.0, float(i)]))
            w.write(conn, T0 + i * DT, store.serialize_cdr(m, 'sensor_msgs/msg/JointState'))
    r = bag.BagReader(tmp_path / 'rb')
    assert r.topics['/joint_states'].offered_qos_profiles == [bag.qos_dict(STATE_QOS)]
    msgs = [m for _, m, _ in r.messages('joint_states')]
    assert len(msgs) == N
    assert list(msgs[5].position) == [5.0, 10.0] and msgs[5].header.stamp.sec == 5 and msgs[5].header.frame_id == 'f'
    a = bag.read_arrays(r, '/joint_states', ['position', 'effort'])
    assert a['position'].shape == (N, 2) and a['effort'][3, 1] == 3.0


# --- the rosbag2 format, field by field ------------------------------------------------------------

def test_file_carries_what_rosbag2_jazzy_reads(tmp_path):
    write_samples(tmp_path / 'b')
    with open(tmp_path / 'b' / 'b_0.mcap', 'rb') as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.profile == 'ros2'
        assert header.library.startswith('pa10_msgs_py.bag')
        summary = reader.get_summary()
        assert summary.statistics.message_count == N * len(SAMPLES) + 1
        assert summary.statistics.channel_count == len(SAMPLES) + 1
        assert summary.chunk_indexes and all(ci.compression == 'zstd' for ci in summary.chunk_indexes)
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        schemas = {s.name: s for s in summary.schemas.values()}
        assert len(schemas) == len(summary.schemas)  # one schema per type
        for ch in summary.channels.values():
            assert ch.message_encoding == 'cdr'
            assert set(ch.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert ch.metadata['topic_type_hash'] == bag.type_hash(summary.schemas[ch.schema_id].name)
            assert summary.schemas[ch.schema_id].encoding == 'ros2msg'
        metadata = list(reader.iter_metadata())
        assert [(m.name, m.metadata) for m in metadata] == [('rosbag2', {'ROS_DISTRO': 'jazzy'})]
    js = schemas['sensor_msgs/msg/JointState'].data.decode()
    share = Path(get_package_share_directory('sensor_msgs'))
    assert js.startswith((share / 'msg' / 'JointState.msg').read_text())
    sep = '\n' + '=' * 80 + '\n'
    assert js.count(sep) == 2
    assert sep + 'MSG: std_msgs/Header\n' in js and sep + 'MSG: builtin_interfaces/Time\n' in js
    assert js.index('MSG: std_msgs/Header') < js.index('MSG: builtin_interfaces/Time')  # depth first
    ds = schemas['pa10_msgs_py/msg/DriverState'].data.decode()
    assert ds.count(sep) == 2 and 'MSG: std_msgs/Header' in ds
    ks = schemas['pa10_msgs_py/msg/KinematicState'].data.decode()
    # Sorted dependencies, each once: Pose, Point, Quaternion, then Header and Time.
    order = [line[5:] for line in ks.splitlines() if line.startswith('MSG: ')]
    assert order == ['geometry_msgs/Pose', 'geometry_msgs/Point', 'geometry_msgs/Quaternion', 'std_msgs/Header',
                     'builtin_interfaces/Time']


@pytest.mark.parametrize('type_name', ['sensor_msgs/msg/JointState', 'geometry_msgs/msg/PoseStamped',
                                       'trajectory_msgs/msg/JointTrajectory', 'geometry_msgs/msg/TwistStamped',
                                       'std_msgs/msg/String'])
def test_type_hash_matches_rosbags_jazzy_typestore(type_name):
    assert bag.type_hash(type_name) == get_typestore(Stores.ROS2_JAZZY).hash_rihs01(type_name)


def test_qos_yaml_is_rosbag2_jazzy_form():
    profile = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable', 'durability': 'transient_local',
               'deadline': bag.INFINITE_NS, 'lifespan': bag.INFINITE_NS, 'liveliness': 'automatic',
               'liveliness_lease_duration': bag.INFINITE_NS, 'avoid_ros_namespace_conventions': False}
    text = bag.dump_qos_profiles([profile])
    assert text == (
        '- history: unknown\n  depth: 0\n  reliability: reliable\n  durability: transient_local\n'
        '  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  liveliness: automatic\n'
        '  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  avoid_ros_namespace_conventions: false')
    (q,) = parse_qos(text)
    assert (q.reliability.name, q.durability.name, q.liveliness.name, q.deadline.sec) == (
        'RELIABLE', 'TRANSIENT_LOCAL', 'AUTOMATIC', 9223372036)
    assert bag.parse_qos_profiles(text) == [bag.qos_dict(profile)]
    # Version-8 integers parse to the same names.
    v8 = text.replace('reliable', '1').replace('transient_local', '1').replace('automatic', '1').replace(
        'unknown', '3')
    assert bag.parse_qos_profiles(v8) == bag.parse_qos_profiles(text)
    assert bag.qos_dict(LATCHED_QOS)['durability'] == 'transient_local'


def test_serialized_bytes_are_the_cdr_prefix_rosbags_accepts():
    store = get_typestore(Stores.ROS2_JAZZY)
    for make in (joint_state, pose, trajectory, twist):
        msg = make(3)
        full, exact = serialize_message(msg), bag.serialized_bytes(msg)
        assert full.startswith(exact) and len(full) - len(exact) <= 16
        assert deserialize_message(exact, type(msg)) == msg
        typename = bag.normalize_type_name(type(msg).__module__.split('.')[0] + '/' + type(msg).__name__)
        assert len(store.serialize_cdr(store.deserialize_cdr(exact, typename), typename)) == len(exact)


# --- splitting, recovery -------------------------------------------------------------------------

def test_split_by_size(tmp_path):
    with bag.BagWriter(tmp_path / 'b', max_bag_size=4096, chunk_size=1024, compression='none', fsync=False) as w:
        w.add_topic('joint_states', 'sensor_msgs/msg/JointState')
        for i in range(400):
            w.write_message('joint_states', joint_state(i), T0 + i * DT)
    names = sorted(p.name for p in (tmp_path / 'b').glob('*.mcap'))
    assert len(names) >= 3 and f'b_{len(names) - 1}.mcap' in names
    with RosbagsReader(tmp_path / 'b') as r:
        assert r.message_count == 400
    assert [p.name for p in bag.BagReader(tmp_path / 'b').files] == sorted(names, key=lambda n: int(n[2:-5]))
    sizes = [(tmp_path / 'b' / n).stat().st_size for n in names]
    assert max(sizes[:-1]) < 4096 + 2 * 1024 + 4096  # split at the first chunk past the size, plus summary
    got = [m.position[0] for _, m, _ in bag.BagReader(tmp_path / 'b').messages()]
    assert got == [float(i) for i in range(400)]


def test_split_by_duration(tmp_path):
    with bag.BagWriter(tmp_path / 'b', max_bag_duration=0.2, fsync=False) as w:
        w.add_topic('joint_states', 'sensor_msgs/msg/JointState')
        for i in range(500):  # 1 s of log time at 500 Hz → 5 files of 0.2 s
            w.write_message('joint_states', joint_state(i), T0 + i * DT)
    r = bag.BagReader(tmp_path / 'b')
    assert len(r.files) == 5
    meta = r.metadata
    assert [f['message_count'] for f in meta['files']] == [100] * 5
    assert all(f['duration']['nanoseconds'] < 200_000_000 for f in meta['files'])
    assert r.message_count == 500 and r.duration_ns == 499 * DT


def _truncated_copy(src: Path, dst: Path, size: int) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.write_bytes(src.read_bytes()[:size])


def test_recovery_of_a_file_cut_in_a_chunk(tmp_path):
    w = bag.BagWriter(tmp_path / 'b', max_chunk_interval=0)
    w.add_topic('joint_states', 'sensor_msgs/msg/JointState')
    chunk_ends = []  # (file size, messages written) after each flush
    for i in range(300):
        w.write_message('joint_states', joint_state(i), T0 + i * DT)
        if i % 50 == 49:
            w.flush()
            chunk_ends.append((w.bytes_written, i + 1))
    w.close()
    src = tmp_path / 'b' / 'b_0.mcap'
    for (end, count), (next_end, _) in zip(chunk_ends, chunk_ends[1:]):
        cut = (end + next_end) // 2  # in the middle of the next chunk, as after SIGKILL
        dst = tmp_path / f'cut{cut}' / 'cut.mcap'
        _truncated_copy(src, dst, cut)
        with pytest.raises(bag.BagFormatError, match='recover=True'):
            bag.BagReader(dst)
        r = bag.BagReader(dst.parent, recover=True)
        assert r.truncated and r.recovery_report[0][1] == end
        msgs = [m for _, m, _ in r.messages()]
        assert [m.position[0] for m in msgs] == [float(i) for i in range(count)]
        assert msgs[-1] == joint_state(count - 1)
        fixed = bag.recover_bag(dst.parent, tmp_path / f'fixed{cut}')
        assert fixed.message_count == count
        assert [m for _, m, _ in bag.BagReader(tmp_path / f'fixed{cut}').messages()] == msgs
        with open(dst, 'rb') as f:  # the mcap library's non-seeking reader reads the same prefix
            seen = []
            with pytest.raises(EndOfFile):
                for _s, _c, m in NonSeekingReader(f).iter_messages(log_time_order=False):
                    seen.append(m.log_time)
            assert seen == [T0 + i * DT for i in range(count)]


def test_recover_reads_an_unlisted_split_file(tmp_path):
    with bag.BagWriter(tmp_path / 'b', max_bag_duration=0.1) as w:
        w.add_topic('joint_states', 'sensor_msgs/msg/JointState')
        for i in range(100):
            w.write_message('joint_states', joint_state(i), T0 + i * DT)
    # Simulate a recorder killed in its second file: metadata.yaml lists only the first.
    import yaml
    meta_path = tmp_path / 'b' / 'metadata.yaml'
    meta = yaml.safe_load(meta_path.read_text())
    meta['rosbag2_bagfile_information']['relative_file_paths'] = ['b_0.mcap']
    meta_path.write_text(yaml.safe_dump(meta))
    assert bag.BagReader(tmp_path / 'b').message_count == 50
    assert bag.BagReader(tmp_path / 'b', recover=True).message_count == 100


# --- arrays --------------------------------------------------------------------------------------

def test_read_arrays(tmp_path):
    write_samples(tmp_path / 'b')
    a = bag.read_arrays(tmp_path / 'b', 'joint_states', ['position', 'velocity', 'header.stamp.sec'])
    assert a['position'].shape == (N, 7) and a['velocity'].shape == (N, 7)
    np.testing.assert_array_equal(a['position'][:, 0], np.arange(N))
    np.testing.assert_allclose(a.stamp - a.stamp[0], np.arange(N) * DT * 1e-9, atol=1e-6)
    np.testing.assert_array_equal(np.diff(a.log_time), DT)
    p = bag.read_arrays(tmp_path / 'b', '/servo/pose', ['pose', 'pose.position.x'])
    assert p['pose'].shape == (N, 7)  # position xyz + orientation xyzw
    np.testing.assert_allclose(p['pose.position.x'], 0.1 * np.arange(N))
    with pytest.raises(bag.BagError, match='no field'):
        bag.read_arrays(tmp_path / 'b', 'joint_states', ['nope'])
    with pytest.raises(bag.BagError, match='not numeric'):
        bag.read_arrays(tmp_path / 'b', 'joint_states', ['name'])


# --- bad input -----------------------------------------------------------------------------------

def test_missing_bag_is_a_clear_error(tmp_path):
    with pytest.raises(bag.BagNotFoundError, match='no such bag') as err:
        bag.BagReader(tmp_path / 'nope')
    assert isinstance(err.value, FileNotFoundError)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(bag.BagNotFoundError, match='no .mcap file'):
        bag.BagReader(tmp_path / 'empty')


def test_corrupt_bag_is_a_clear_error(tmp_path):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'this is not an mcap file at all' * 10)
    with pytest.raises(bag.BagFormatError, match='not an MCAP file'):
        bag.BagReader(junk)
    write_samples(tmp_path / 'b')
    data = bytearray((tmp_path / 'b' / 'b_0.mcap').read_bytes())
    data[200:400] = bytes(200)  # damage the first chunk
    (tmp_path / 'b' / 'b_0.mcap').write_bytes(bytes(data))
    with pytest.raises(bag.BagFormatError):
        list(bag.BagReader(tmp_path / 'b').raw_messages())
    with pytest.raises(bag.BagFormatError, match='not an MCAP file'):
        bag.BagReader(tmp_path / 'b' / 'metadata.yaml')
    (tmp_path / 'b' / 'metadata.yaml').write_text('{{{ not yaml')
    with pytest.raises(bag.BagFormatError, match='metadata.yaml'):
        bag.BagReader(tmp_path / 'b')


def test_unknown_types_and_topics_are_clear_errors(tmp_path):
    w = bag.BagWriter(tmp_path / 'b')
    with pytest.raises(bag.UnknownTypeError, match="foo_msgs/msg/Bar.*package 'foo_msgs'"):
        w.add_topic('x', 'foo_msgs/msg/Bar')
    with pytest.raises(bag.UnknownTypeError, match='Nope'):
        w.add_topic('x', 'sensor_msgs/msg/Nope')
    with pytest.raises(bag.BagWriteError, match='not added'):
        w.write('y', b'\x00\x01\x00\x00', T0)
    # A type this machine does not have, with its definition given (as from another machine's bag).
    w.add_topic('foreign', 'foo_msgs/msg/Bar', definition='float64 x\nstring label\n', type_description_hash='')
    w.write('foreign', bytes.fromhex('00010000' '000000000000f03f' '03000000' '686900'), T0)
    w.close()
    with pytest.raises(bag.BagWriteError, match='closed'):
        w.add_topic('z', 'std_msgs/msg/String')
    r = bag.BagReader(tmp_path / 'b')
    with pytest.raises(bag.UnknownTypeError, match="foo_msgs/msg/Bar.*'/foreign'.*dynamic=True"):
        list(r.messages())
    ((topic, msg, _t),) = list(r.messages('foreign', dynamic=True))
    assert topic == '/foreign' and msg.x == 1.0 and msg.label == 'hi'
    with pytest.raises(bag.UnknownTopicError, match=r"'/nope'.*\['/foreign'\]"):
        list(r.messages('/nope'))
    with pytest.raises(bag.BagWriteError, match='already exists'):
        bag.BagWriter(tmp_path / 'b')
