"""ArcnetBackend against the emulator: start-up order, per-cycle exchange, saturation and guards, reply
validation, missed replies and faults, alarm clear, stop -- in-process with a manual clock (deterministic),
and over UDP on 127.0.0.1 with the threaded emulator server."""

import socket
import struct
import time

import numpy as np
import pytest

from pa10_driver.arcnet import protocol as p
from pa10_driver.arcnet.backend import ArcnetBackend, ArcnetConfig
from pa10_driver.arcnet.params import ARCNET_PARAMS
from pa10_driver.arcnet.transport import PACKET_OUTGOING, RawArcnetTransport, TransportError, UdpTransport
from pa10_driver.backend import AxisCommand, AxisMode, BackendError
from pa10_driver.backends import make_backend
from pa10_driver.emulator import ControllerEmulator, DirectTransport, EmulatorConfig, EmulatorServer, ManualClock
from pa10_kinematics import load_model

MODEL = load_model()
CYCLE = 0.002


class Rig:
    """Backend + emulator in one thread: the backend's waits move the manual clock."""

    def __init__(self, emu=None, **cfg):
        self.clock = ManualClock(10.0)
        self.emu = ControllerEmulator(EmulatorConfig(**(emu or {})), model=MODEL)
        self.tr = DirectTransport(self.emu, self.clock)
        self.be = ArcnetBackend(MODEL, ArcnetConfig(**cfg), transport=self.tr, clock=self.clock)

    def cycle(self, cmd, n=1):
        st = None
        for _ in range(n):
            st = self.be.exchange(cmd, CYCLE)
            self.clock.advance(CYCLE)
            self.emu.tick(self.clock())
        return st

    def sent_cmds(self, start=0):
        return [f[5] for f in self.tr.sent[start:]]

    def last_motion(self) -> p.MotionFrame:
        frames = [f for f in self.tr.sent if f[5] == p.CMD_MOTION]
        return p.decode_motion(frames[-1])


def velocity(**axes):
    cmd = AxisCommand.hold(brakes=False)
    for k, v in axes.items():
        cmd.value[int(k[1:])] = v
    return cmd


def slot_bytes(frame: bytes, k: int) -> bytes:
    return frame[6 + 6 * k: 12 + 6 * k]


# --- start-up, exchange, stop -------------------------------------------------------------------


def test_open_clears_each_axis_starts_reads_and_stops():
    r = Rig()
    st = r.be.open()
    cmds = r.sent_cmds()
    assert cmds == [p.CMD_ALARM_CLEAR] * 7 + [p.CMD_START, p.CMD_MOTION, p.CMD_END]
    assert [p.decode_alarm_clear(f) for f in r.tr.sent[:7]] == [1, 2, 3, 4, 5, 6, 7]
    brakes = r.tr.sent[8]
    assert brakes[6:] == bytes.fromhex('00 03 00 00 00 00' * 7 + '00 00')  # servos on, brakes on, speed 0
    assert brakes[:4] == bytes((0xFF, 0xFE, 0xD2, 0xB7))
    np.testing.assert_allclose(st.position, MODEL.ready_pose, atol=p.ANGLE_RAD_PER_COUNT)
    assert st.fault == '' and not st.missed
    assert r.emu.state == 'IDLE'  # control left stopped until the loop runs
    seqs = [f[4] for f in r.tr.sent]
    assert seqs == list(range(1, 11))


def test_first_exchange_starts_control_and_velocity_moves_the_arm():
    r = Rig()
    q0 = r.be.open().position
    n0 = len(r.tr.sent)
    st = r.cycle(velocity(s0=0.3, s6=-0.5), 100)
    assert r.sent_cmds(n0)[:2] == [p.CMD_START, p.CMD_MOTION]
    assert st.position[0] - q0[0] == pytest.approx(0.3 * 0.2, abs=0.01)
    assert st.position[6] - q0[6] == pytest.approx(-0.5 * 0.2, abs=0.01)
    assert st.velocity[0] == pytest.approx(0.3, abs=0.01)
    assert st.powered.all() and not st.brake_on.any() and not st.missed and st.fault == ''
    assert r.be.stats.replies == 100 and r.be.stats.missed == 0
    # reply torque is motor side: the backend reports joint torque (x gear ratio), Orca defect 5
    np.testing.assert_allclose(st.effort, r.emu._tau, atol=60 * MODEL.rated_motor_torques.max() / 4096 * 2)


def test_close_brakes_powers_off_and_ends_control():
    r = Rig()
    r.be.open()
    r.cycle(velocity(s0=0.2), 5)
    n0 = len(r.tr.sent)
    r.be.close()
    frames = r.tr.sent[n0:]
    assert [f[5] for f in frames] == [p.CMD_MOTION, p.CMD_MOTION, p.CMD_END]
    assert all(w == 0x0003 for w in p.decode_motion(frames[0]).words)
    assert all(w == 0x0001 for w in p.decode_motion(frames[1]).words)
    assert r.emu.state == 'IDLE' and r.tr.closed
    r.be.close()  # twice: nothing happens
    st = r.be.exchange(velocity(s0=0.2), CYCLE)  # after close: reported, never raised
    assert st.missed and 'not open' in st.fault


def test_open_fails_cleanly_when_the_controller_is_silent():
    r = Rig(startup_timeout=0.005, startup_retries=1)
    r.emu.inject('offline', on=True)
    with pytest.raises(BackendError, match='did not answer'):
        r.be.open()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a port with nobody listening
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    be = ArcnetBackend(MODEL, ArcnetConfig(udp_port=port, startup_timeout=0.01, startup_retries=0))
    with pytest.raises(BackendError):
        be.open()


# --- command encoding: worked examples, saturation, guards --------------------------------------


def test_worked_examples_through_the_backend():
    r = Rig(unused_field='same', torque_mode=True, gear_ratios=[1.0] * 7)
    r.be.open()
    cmd = velocity(s0=0.1)
    cmd.mode[4] = AxisMode.TORQUE
    cmd.value[4] = 0.5 * MODEL.rated_motor_torques[4]  # 50 % rated, gear 1
    motion, _ = r.be.encode_command(cmd)
    frame = p.encode_motion(5, motion)
    assert slot_bytes(frame, 0) == bytes.fromhex('00 02 01 F4 01 F4')
    assert slot_bytes(frame, 4) == bytes.fromhex('00 06 08 00 08 00')
    r2 = Rig(torque_mode=True, gear_ratios=[1.0] * 7)  # default: the unused field is 0 (Q2)
    motion, _ = r2.be.encode_command(cmd)
    frame = p.encode_motion(5, motion)
    assert slot_bytes(frame, 0) == bytes.fromhex('00 02 00 00 01 F4')
    assert slot_bytes(frame, 4) == bytes.fromhex('00 06 08 00 00 00')


def test_commands_are_limited_and_saturated_never_wrapped():
    r = Rig(torque_mode=True)
    r.be.open()
    cmd = velocity(s0=100.0, s6=-1e9, s2=float('nan'))
    motion, brakes = r.be.encode_command(cmd)
    assert motion.speed[0] == round(MODEL.velocity_limits[0] * 5000)
    assert motion.speed[6] == -round(MODEL.velocity_limits[6] * 5000)
    assert motion.speed[2] == 0 and brakes[2]  # a non-finite value brakes its axis
    cmd = AxisCommand.hold(brakes=False)
    cmd.mode[:] = AxisMode.TORQUE
    cmd.value[:] = 1e6
    motion, _ = r.be.encode_command(cmd)
    expected = p.torque_to_counts(MODEL.effort_limits / 50.0, MODEL.rated_motor_torques)
    np.testing.assert_array_equal(motion.torque, expected)
    assert np.all(np.abs(motion.torque) <= 32767)
    r3 = Rig(torque_mode=True, gear_ratios=[1.0] * 7)  # 158 N·m on a 4.64 N·m motor: s16 saturates
    motion, _ = r3.be.encode_command(cmd)
    assert motion.torque[0] == 32767 and r3.be.stats.saturated > 0


def test_limit_guards():
    q0 = np.array(MODEL.ready_pose, dtype=float)
    q0[1] = MODEL.q_max[1] - 0.001
    q0[3] = MODEL.q_min[3] + 0.002
    r = Rig(emu={'initial_positions': list(q0)}, torque_mode=True)
    r.be.open()
    motion, _ = r.be.encode_command(velocity(s1=0.5, s3=-0.5))
    assert motion.speed[1] == 0 and motion.speed[3] == 0 and r.be.stats.guarded == 2
    motion, _ = r.be.encode_command(velocity(s1=-0.5, s3=0.5))  # away from the limits: allowed
    assert motion.speed[1] == -2500 and motion.speed[3] == 2500
    cmd = AxisCommand.hold(brakes=False)
    cmd.mode[:] = AxisMode.TORQUE
    cmd.value[1] = 5.0
    cmd.value[3] = 5.0
    _, brakes = r.be.encode_command(cmd)
    assert brakes[1] and not brakes[3]  # torque towards the near limit brakes that axis only


def test_torque_mode_disabled_brakes_and_faults():
    r = Rig()
    r.be.open()
    cmd = AxisCommand.hold(brakes=False)
    cmd.mode[5] = AxisMode.TORQUE
    cmd.value[5] = 1.0
    st = r.cycle(cmd)
    assert 'torque mode is disabled' in st.fault
    assert r.last_motion().words[5] & p.SERVO_CMD_BRAKE and r.last_motion().torque[5] == 0


def test_configurable_bits_brake_polarity_option_deadman_6c():
    r = Rig(brake_bit_engages=False, stop_on_other_alarm=True, monitor_deadman=True)
    motion, _ = r.be.encode_command(AxisCommand.hold(brakes=True))
    assert all(w == p.SERVO_CMD_POWER | p.SERVO_CMD_STOP_ON_OTHER_ALARM for w in motion.words)
    assert motion.comm_word == p.COMM_CMD_MONITOR_DEADMAN
    motion, _ = r.be.encode_command(AxisCommand.hold(brakes=False))
    assert all(w & p.SERVO_CMD_BRAKE for w in motion.words)
    r6 = Rig(emu={'arm': '6C'}, arm='6C')
    r6.be.open()
    assert [p.decode_alarm_clear(f) for f in r6.tr.sent[:6]] == [1, 2, 4, 5, 6, 7]
    st = r6.cycle(velocity(s2=1.0, s0=0.1), 3)
    m = r6.last_motion()
    assert m.words[2] == 0 and m.speed[2] == 0 and st.position[2] == 0.0 and st.fault == ''


# --- reply validation in the loop ---------------------------------------------------------------


def test_stale_and_foreign_frames_are_skipped():
    r = Rig()
    r.be.open()
    r.cycle(velocity(), 2)
    r.emu.inject('stale')
    st = r.cycle(velocity())
    assert not st.missed and r.be.stats.stale == 1
    r.emu.inject('oversize')
    assert not r.cycle(velocity()).missed
    r.emu.inject('wrong_src')
    st = r.cycle(velocity())
    assert st.missed and r.be.stats.foreign == 1 and 'no reply' in r.be.last_error
    assert st.fault == ''  # one miss is no fault yet


@pytest.mark.parametrize('fault, why', [('wrong_seq', 'unexpected seq'), ('truncate', 'truncated'),
                                        ('wrong_cmd', 'wrong cmd echo')])
def test_invalid_replies_miss_the_cycle(fault, why):
    r = Rig()
    r.be.open()
    good = r.cycle(velocity(s0=0.2), 5)
    r.emu.inject(fault)
    st = r.cycle(velocity(s0=0.2))
    assert st.missed and why in r.be.last_error and r.be.stats.invalid == 1
    np.testing.assert_array_equal(st.position, good.position)  # last known values
    assert not r.cycle(velocity(s0=0.2)).missed


def test_cmd_echo_check_can_be_disabled_q5():
    r = Rig(check_cmd_echo=False)
    r.be.open()
    r.emu.inject('wrong_cmd')
    assert not r.cycle(velocity()).missed


def test_consecutive_misses_latch_a_fault_brakes_and_clear_recovers():
    r = Rig(max_missed=3)
    r.be.open()
    r.cycle(velocity(s0=0.3), 10)
    r.emu.inject('drop', n=3)
    states = [r.cycle(velocity(s0=0.3)) for _ in range(3)]
    assert all(s.missed for s in states)
    assert states[1].fault == '' and 'no valid reply for 3 consecutive cycles' in states[2].fault
    st = r.cycle(velocity(s0=0.3))
    assert not st.missed and st.fault  # answered again, but the fault stays latched
    m = r.last_motion()
    assert all(w & p.SERVO_CMD_BRAKE for w in m.words) and not m.speed.any()  # brakes on a fault
    assert r.be.stats.max_consecutive_missed == 3
    n0 = len(r.tr.sent)
    r.be.clear_alarms()
    assert r.sent_cmds(n0) == [p.CMD_ALARM_CLEAR] * 7 + [p.CMD_START]
    st = r.cycle(velocity(s0=0.3), 3)
    assert st.fault == '' and r.last_motion().speed[0] == 1500


def test_late_reply_is_a_miss_then_discarded_as_stale():
    r = Rig(reply_timeout=0.0015)
    r.be.open()
    r.cycle(velocity(), 2)
    r.emu.inject('delay', seconds=0.003, n=1)  # arrives after the deadline, before the next reply
    assert r.cycle(velocity()).missed
    st = r.cycle(velocity())
    assert not st.missed and r.be.stats.stale == 1 and r.be.stats.timeouts == 1


def test_retry_within_the_cycle():
    r = Rig(retries=1, reply_timeout=0.0005)
    r.be.open()
    r.cycle(velocity(), 2)
    r.emu.inject('drop', n=1)
    st = r.cycle(velocity())
    assert not st.missed and r.be.stats.retries == 1 and r.be.stats.timeouts == 1


def test_alarm_reported_cleared_and_could_not_clear():
    r = Rig()
    r.be.open()
    r.cycle(velocity(s1=0.1), 3)
    r.emu.inject('servo_alarm', axis=1, code=p.ALARM_POSITION_LIMIT)
    st = r.cycle(velocity(s1=0.1))
    assert st.alarm_codes.tolist() == [0, 8, 0, 0, 0, 0, 0]
    assert st.fault == 'pa10_s2 alarm 0x08 position limit exceeded'
    r.be.clear_alarms()
    st = r.cycle(velocity(s1=0.1), 2)
    assert st.fault == '' and not st.alarm_codes.any()
    r.emu.inject('servo_alarm', axis=4, code=0x0C, sticky=True)
    assert r.cycle(velocity()).fault
    r.be.clear_alarms()
    st = r.cycle(velocity())
    assert st.fault.startswith('could not clear: pa10_e2 alarm 0x0C')


def test_comm_alarm_estop_and_power_lost_fault():
    r = Rig()
    r.be.open()
    r.cycle(velocity(), 2)
    r.emu.inject('estop', pressed=True)
    st = r.cycle(velocity())
    assert st.comm_alarm_code == 0x11 and 'emergency-stop' in st.fault
    r2 = Rig(power_grace_cycles=2)
    r2.be.open()
    r2.cycle(velocity(), 4)
    r2.emu.inject('power_lost', axis=6)
    st = r2.cycle(velocity())
    assert not st.powered[6] and st.fault == 'pa10_w2 servo power lost'


def test_limit_bits_reported_as_at_limit():
    r = Rig()
    r.be.open()
    r.emu.inject('limit_warning', axis=2, positive=True, on=True)
    st = r.cycle(velocity())
    assert st.at_limit.tolist() == [False, False, True, False, False, False, False] and st.fault == ''


# --- over UDP on 127.0.0.1 -----------------------------------------------------------------------


def test_over_udp_loopback_moves_and_detects_dropped_replies():
    emu = ControllerEmulator(EmulatorConfig(watchdog=1.0, missed_cycles=100), model=MODEL)
    with EmulatorServer(emu, port=0) as srv:
        be = ArcnetBackend(MODEL, ArcnetConfig(udp_port=srv.port, reply_timeout=0.05, max_missed=3))
        q0 = be.open().position
        assert isinstance(be._transport, UdpTransport)
        st = None
        for _ in range(50):
            st = be.exchange(velocity(s0=0.5), CYCLE)
            assert not st.missed, be.last_error
        assert st.velocity[0] > 0.2 and st.position[0] > q0[0]
        be.config.reply_timeout = 0.005
        emu.inject('drop', n=3)
        states = [be.exchange(velocity(s0=0.5), CYCLE) for _ in range(3)]
        assert [s.missed for s in states] == [True] * 3 and 'consecutive' in states[-1].fault
        be.close()
        assert emu.state == 'IDLE'
        assert len(be.stats.rtt) >= 50 and min(be.stats.rtt) > 0  # + the start-up and stop C


# --- configuration and transports ------------------------------------------------------------------


def test_parameter_rows_match_config_defaults_and_factory():
    defaults = ArcnetConfig()
    names = [row.name for row in ARCNET_PARAMS]
    assert len(names) == len(set(names))
    for row in ARCNET_PARAMS:
        field = row.name.removeprefix('arcnet.')
        value = getattr(defaults, field)
        assert (list(value) if isinstance(value, tuple) else value) == row.default, row.name
    params = {row.name: row.default for row in ARCNET_PARAMS}
    params['arcnet.reply_timeout'] = 0.003
    params['arcnet.gear_ratios'] = [100.0] * 7
    be = make_backend('arcnet', MODEL, params)
    assert isinstance(be, ArcnetBackend) and be.config.reply_timeout == 0.003
    assert tuple(be.config.gear_ratios) == (100.0,) * 7
    params['arcnet.gear_ratios'] = [1.0] * 3
    with pytest.raises(BackendError, match='gear_ratios'):
        make_backend('arcnet', MODEL, params)
    with pytest.raises(ValueError):
        ArcnetConfig(transport='tcp')


def test_raw_transport_refuses_a_missing_interface_and_skips_own_frames():
    with pytest.raises(TransportError):
        RawArcnetTransport('arcnone9')
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    tr = RawArcnetTransport('arc0', sock=a)
    assert not tr._accept(b'x', ('arc0', 0x1A, PACKET_OUTGOING, 7, b'\xff'))
    assert tr._accept(b'x', ('arc0', 0x1A, 0, 7, b'\xfe'))
    b.send(struct.pack('>6B', 0xFE, 0xFF, 0xFE, 0, 1, 0x53))
    assert tr.recv(1.0)[4] == 1
    assert tr.recv(0.0) is None
    tr.close()
    tr.close()
    b.close()
    assert 'arcnet arc0' == tr.describe()


def test_exchange_never_raises_on_a_malformed_command():
    r = Rig()
    r.be.open()
    bad = AxisCommand.hold(brakes=False)
    bad.value = np.zeros(3)
    st = r.cycle(bad)
    assert 'malformed command' in st.fault and all(w & p.SERVO_CMD_BRAKE for w in r.last_motion().words)
    r2 = Rig()
    r2.be.open()
    st = r2.be.exchange(None, CYCLE)  # not even a command: reported, not raised
    assert st.missed and 'internal error' in st.fault


def test_over_udp_late_reply_is_missed_then_skipped():
    emu = ControllerEmulator(EmulatorConfig(watchdog=1.0, missed_cycles=100), model=MODEL)
    with EmulatorServer(emu, port=0) as srv:
        be = ArcnetBackend(MODEL, ArcnetConfig(udp_port=srv.port, reply_timeout=0.05, max_missed=5))
        be.open()
        assert not be.exchange(velocity(), CYCLE).missed, be.last_error
        be.config.reply_timeout = 0.01
        emu.inject('delay', seconds=0.03, n=1)  # the server's delayed-reply queue
        assert be.exchange(velocity(), CYCLE).missed
        be.config.reply_timeout = 0.05
        deadline = time.monotonic() + 5.0
        while be.stats.stale == 0 and time.monotonic() < deadline:  # cycle on until the late reply shows up
            st = be.exchange(velocity(), CYCLE)
            assert not st.missed and st.fault == '', be.last_error
        assert be.stats.stale >= 1 and be.stats.timeouts == 1
        assert any('delayed' in t for t in emu.event_texts())
        be.close()


def test_random_pad_byte_in_replies_is_ignored():
    r = Rig(emu={'reply_pad': None})
    r.be.open()
    st = r.cycle(velocity(s0=0.1), 20)
    assert not st.missed and st.fault == '' and r.be.stats.invalid == 0
    pads = {r.emu.handle_frame(p.encode_start(k), r.clock())[0][1][3] for k in range(20)}
    assert len(pads) > 1  # the emulator did send varying byte 3
