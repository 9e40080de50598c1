"""The ARCNET controller emulator: state machine (spec 6.2), per-axis rules (6.3), timing (6.4) and every
fault-injection point (6.5), driven frame by frame with an explicit clock (no sockets, no threads)."""

import json
import socket

import numpy as np
import pytest

from pa10_driver.arcnet import protocol as p
from pa10_driver.emulator import (
    FAULT_KINDS,
    ControllerEmulator,
    EmulatorConfig,
    EmulatorServer,
    State,
    build_parser,
    config_from_args,
    control_request,
    handle_control,
    normalise_argv,
    parse_faults,
)
from pa10_kinematics import load_model

MODEL = load_model()
CYCLE = 0.002


class Driver:
    """A minimal PC side: builds frames with increasing seq and runs the emulator clock."""

    def __init__(self, **cfg):
        self.emu = ControllerEmulator(EmulatorConfig(**cfg), model=MODEL)
        self.seq = p.SeqCounter()
        self.t = 0.0

    def send(self, frame_builder, *args):
        seq = self.seq.next()
        return seq, self.emu.handle_frame(frame_builder(seq, *args), self.t)

    def one(self, frame_builder, *args) -> p.Reply:
        seq, replies = self.send(frame_builder, *args)
        assert len(replies) == 1, replies
        r = p.decode_reply(replies[0][1])
        assert r.header.seq == seq
        return r

    def start(self):
        for axis in range(1, 8):
            self.one(p.encode_alarm_clear, axis)
        self.one(p.encode_start)
        assert self.emu.state == State.CONTROL

    def cycle(self, motion: p.MotionFrame, n: int = 1) -> p.Reply:
        r = None
        for _ in range(n):
            r = self.one(p.encode_motion, motion)
            self.t += CYCLE
            self.emu.tick(self.t)
        return r


def motion(speed=None, brake=False, torque_mode=None, torque=None):
    f = p.MotionFrame.zeros()
    f.words[:] = p.SERVO_CMD_POWER | (p.SERVO_CMD_BRAKE if brake else 0)
    if speed is not None:
        f.speed[:] = speed
    if torque_mode is not None:
        f.words[torque_mode] |= p.SERVO_CMD_TORQUE_MODE
        f.torque[:] = torque
    return f


# --- state machine (6.2) ----------------------------------------------------------------------


def test_idle_replies_to_everything_ignores_c_content_and_powers_off():
    d = Driver()
    q0 = d.emu.snapshot()['position']
    r = d.one(p.encode_motion, motion(speed=[5000] * 7))
    assert d.emu.state == State.IDLE
    assert len(p.encode_reply(0, 0, *(np.zeros(7, int),) * 4, 0)) == 78
    assert all(int(w) & p.SERVO_ST_POWER_OFF for w in r.status)
    assert r.header.cmd == p.CMD_MOTION and r.header.src == 0xFE and r.header.dst == 0xFF
    assert r.header.offset == 182
    for _ in range(20):
        d.t += CYCLE
        d.emu.tick(d.t)
    assert d.emu.snapshot()['position'] == pytest.approx(q0, abs=1e-9)
    assert d.one(p.encode_end).header.cmd == p.CMD_END  # E in IDLE: reply, stay
    assert d.emu.state == State.IDLE


def test_start_control_end():
    d = Driver()
    d.start()
    r = d.cycle(motion(brake=True))
    assert not any(int(w) & p.SERVO_ST_POWER_OFF for w in r.status)
    d.one(p.encode_start)  # S in CONTROL: no change
    assert d.emu.state == State.CONTROL
    d.one(p.encode_end)
    assert d.emu.state == State.IDLE
    assert 'IDLE' in d.emu.event_texts()[-1]


def test_s_refused_with_latched_alarm_unless_configured():
    d = Driver()
    d.emu.inject('servo_alarm', axis=2, code=0x09)
    d.one(p.encode_start)
    assert d.emu.state == State.IDLE
    d.one(p.encode_alarm_clear, 3)  # axis numbers are 1-based: slot 2
    assert d.emu.alarms[2] == 0
    d.one(p.encode_start)
    assert d.emu.state == State.CONTROL

    d2 = Driver(start_with_alarm=True)
    d2.emu.inject('servo_alarm', axis=2, code=0x09)
    r = d2.one(p.encode_start)
    assert d2.emu.state == State.CONTROL
    r = d2.cycle(motion())
    assert int(r.status[2]) & p.SERVO_ST_NOT_CONTROLLABLE and r.alarm_codes[2] == 0x09


def test_alarm_clear_numbering_is_configurable():
    d = Driver(alarm_clear_base=0)
    d.emu.inject('servo_alarm', axis=0, code=0x0E)
    d.one(p.encode_alarm_clear, 0)
    assert d.emu.alarms[0] == 0
    d1 = Driver()  # 1-based: number 0 is no axis, the alarm stays
    d1.emu.inject('servo_alarm', axis=0, code=0x0E)
    d1.one(p.encode_alarm_clear, 0)
    assert d1.emu.alarms[0] == 0x0E
    assert 'no such axis' in d1.emu.event_texts()[-1]


def test_short_frames_unknown_commands_and_foreign_frames():
    d = Driver()
    assert d.emu.handle_frame(b'\xff\xfe\xfe', 0.0) == []
    assert d.emu.handle_frame(p.encode_motion(1, motion())[:49], 0.0) == []
    assert d.emu.handle_frame(p.encode_alarm_clear(1, 1)[:7], 0.0) == []
    d2 = Driver(reply_to_short=True)
    assert len(d2.emu.handle_frame(p.encode_motion(1, motion())[:49], 0.0)) == 1
    # T: replied, no state change (Q4)
    t_frame = bytes((0xFF, 0xFE, 0xFE, 0xB7, 9, p.CMD_T))
    replies = d.emu.handle_frame(t_frame, 0.0)
    assert len(replies) == 1 and d.emu.state == State.IDLE and replies[0][1][5] == p.CMD_T
    d3 = Driver(ignore_foreign=True)
    assert d3.emu.handle_frame(p.encode_start(1, src=0x01), 0.0) == []
    assert d3.emu.handle_frame(p.encode_start(1, dst=0x01), 0.0) == []
    assert len(d3.emu.handle_frame(p.encode_start(1), 0.0)) == 1


def test_unused_field_rule_rejects_frames_q2():
    d = Driver(unused_field_rule='require_zero')
    d.start()
    f = motion(speed=[1000, 0, 0, 0, 0, 0, 0])
    f.torque[0] = 1000  # the field speed mode does not select
    d.cycle(f, 5)
    assert d.emu.stats['rejected'] == 5
    assert abs(d.emu.snapshot()['velocity'][0]) < 1e-6
    d2 = Driver(unused_field_rule='require_same')
    d2.start()
    d2.cycle(f, 30)
    assert d2.emu.stats['rejected'] == 0
    assert d2.emu.snapshot()['velocity'][0] > 0.1


# --- per-axis behaviour (6.3) ------------------------------------------------------------------


def test_speed_mode_follows_and_brake_locks():
    d = Driver()
    d.start()
    q0 = np.array(d.emu.snapshot()['position'])
    r = d.cycle(motion(speed=[1500, 0, 0, 0, 0, 0, -2500]), 100)  # 0.3 rad/s, -0.5 rad/s, 0.2 s
    q = p.counts_to_angle(r.angle)
    assert q[0] - q0[0] == pytest.approx(0.3 * 0.2, abs=0.01)
    assert q[6] - q0[6] == pytest.approx(-0.5 * 0.2, abs=0.01)
    assert p.counts_to_speed(r.speed[0]) == pytest.approx(0.3, abs=0.01)
    assert abs(q[3] - q0[3]) < 1e-3  # holding against gravity at speed 0
    r = d.cycle(motion(speed=[1500] * 7, brake=True), 20)
    q_braked = p.counts_to_angle(r.angle)
    r = d.cycle(motion(speed=[1500] * 7, brake=True), 20)
    np.testing.assert_allclose(p.counts_to_angle(r.angle), q_braked, atol=1e-9)
    assert np.all(r.speed == 0)


def test_servo_off_holds_axis():
    d = Driver()
    d.start()
    f = motion(speed=[2000] * 7)
    f.words[1] = 0  # S2 servo off, brake bit clear
    r0 = d.cycle(f, 1)
    r = d.cycle(f, 30)
    assert int(r.status[1]) & p.SERVO_ST_POWER_OFF
    assert r.angle[1] == r0.angle[1]
    assert r.angle[0] != r0.angle[0]


def test_torque_mode_uses_gear_ratio_and_reports_motor_torque():
    d = Driver(gear_ratios=[50.0] * 7, speed_deviation_alarm=False)
    d.start()
    # W2 (slot 6): 16 counts = 16/4096 x 0.29 x 50 = 0.057 N·m joint torque on the lightest link.
    counts = 16
    f = motion(torque_mode=[6], torque=[0, 0, 0, 0, 0, 0, counts])
    r = d.cycle(f, 10)
    assert p.counts_to_speed(r.speed[6]) > 0.05
    assert r.alarm_codes[6] == 0
    tau_joint = p.counts_to_torque(r.torque[6], MODEL.rated_motor_torques[6]) * 50.0
    assert tau_joint == pytest.approx(counts / 4096 * 0.29 * 50.0, rel=0.02)


def test_limit_bits_stop_motion_and_position_alarm():
    q0 = np.array(MODEL.ready_pose, dtype=float)
    q0[0] = MODEL.q_max[0] - 0.002
    d = Driver(initial_positions=list(q0))
    d.start()
    r = d.cycle(motion(speed=[2500, 0, 0, 0, 0, 0, 0]), 40)
    assert int(r.status[0]) & p.SERVO_ST_LIMIT_POS
    assert r.alarm_codes[0] == 0
    assert p.counts_to_angle(r.angle[0]) <= MODEL.q_max[0] + 0.005
    # torque mode pushes past the limit: alarm 0x08
    d2 = Driver(initial_positions=list(q0), limit_alarm_margin=0.001, speed_deviation_alarm=False)
    d2.start()
    r = d2.cycle(motion(torque_mode=[0], torque=[4096 * 8 - 1, 0, 0, 0, 0, 0, 0]), 60)
    assert r.alarm_codes[0] == p.ALARM_POSITION_LIMIT


def test_over_speed_alarm_and_stop_on_other_alarm_option():
    d = Driver(speed_deviation_alarm=False)
    d.start()
    f = motion(torque_mode=[6], torque=[0, 0, 0, 0, 0, 0, 32767])
    f.words[5] |= p.SERVO_CMD_STOP_ON_OTHER_ALARM
    f.speed[5] = 2000
    f.speed[4] = 2000
    for _ in range(200):
        r = d.cycle(f)
        if r.alarm_codes[6]:
            break
    assert r.alarm_codes[6] == p.ALARM_OVER_SPEED
    r1 = d.cycle(f, 2)
    r2 = d.cycle(f, 10)
    assert r2.angle[5] == r1.angle[5]  # option bit: stopped by the other axis's alarm
    assert r2.angle[4] != r1.angle[4]  # no option bit: keeps moving


def test_comm_status_nominal_and_deadman():
    d = Driver()
    r = d.one(p.encode_start)
    assert r.comm_status == 0x200C
    d2 = Driver(deadman_held=True)
    assert d2.one(p.encode_start).comm_status == 0x200D


def test_six_axis_controller_leaves_slot_2_zero():
    d = Driver(arm='6C')
    d.start()
    r = d.cycle(motion(speed=[1000] * 7), 5)
    assert r.status[2] == 0 and r.angle[2] == 0 and r.speed[2] == 0 and r.torque[2] == 0
    assert r.angle[3] != 0


# --- timing (6.4) --------------------------------------------------------------------------------


def test_watchdog_stop_after_three_cycles_then_comm_timeout():
    d = Driver()
    d.start()
    d.cycle(motion(speed=[1000] * 7), 10)
    t_last = d.t - CYCLE
    d.t = t_last + 2.5 * CYCLE
    d.emu.tick(d.t)
    assert d.emu.state == State.CONTROL  # 2.5 cycles silent: still running
    d.t = t_last + 3 * CYCLE
    d.emu.tick(d.t)
    assert d.emu.state == State.STOPPED
    assert not d.emu.alarms.any()
    d.t = t_last + 0.0101
    d.emu.tick(d.t)
    assert (d.emu.alarms == p.ALARM_COMM_TIMEOUT).all() and d.emu.comm_alarm == p.COMM_ALARM_PC_TIMEOUT
    text = ' '.join(d.emu.event_texts())
    assert 'STOPPED' in text and 'watchdog' in text
    # the reply reports both alarms; A + S recovers
    r = d.one(p.encode_motion, motion())
    assert r.alarm_codes.tolist() == [0xFF] * 7 and r.comm_alarm_code == 0x05
    d.start()
    r = d.cycle(motion(speed=[1000] * 7), 3)
    assert not r.alarm_codes.any() and r.comm_alarm_code == 0


def test_stopped_resume_rules():
    d = Driver()
    d.start()
    d.cycle(motion(), 1)
    d.t += 2 * CYCLE  # silent for 3 cycles since the last C
    d.emu.tick(d.t)
    assert d.emu.state == State.STOPPED and not d.emu.alarms.any()
    d.cycle(motion(), 1)  # a fresh C resumes (default)
    assert d.emu.state == State.CONTROL

    d2 = Driver(stopped_resume_on_c=False, stopped_requires_clear=True)
    d2.start()
    d2.cycle(motion(), 1)
    d2.t += 2 * CYCLE
    d2.emu.tick(d2.t)
    d2.cycle(motion(), 1)
    assert d2.emu.state == State.STOPPED
    d2.one(p.encode_start)
    assert d2.emu.state == State.STOPPED  # A required first
    d2.one(p.encode_alarm_clear, 1)
    d2.one(p.encode_start)
    assert d2.emu.state == State.CONTROL


def test_alarm_to_idle_option():
    d = Driver(alarm_to_idle=True)
    d.start()
    d.emu.inject('servo_alarm', axis=4, code=0x0A)
    assert d.emu.state == State.IDLE


# --- fault injection (6.5) -----------------------------------------------------------------------


def test_every_fault_kind_is_known_and_logged():
    d = Driver()
    for kind in FAULT_KINDS:
        before = len(d.emu.events)
        d.emu.inject(kind)
        assert len(d.emu.events) > before and kind in d.emu.event_texts()[-1] or kind in ' '.join(
            d.emu.event_texts()[before:])
    with pytest.raises(ValueError):
        d.emu.inject('melt_down')
    with pytest.raises(ValueError):
        d.emu.inject('stuck', axis=9)


def test_drop_and_offline():
    d = Driver()
    d.emu.inject('drop', n=2)
    assert d.send(p.encode_start)[1] == [] and d.send(p.encode_start)[1] == []
    assert len(d.send(p.encode_start)[1]) == 1
    d.emu.inject('offline', on=True)
    assert d.emu.state == State.OFFLINE
    assert d.send(p.encode_start)[1] == [] and d.send(p.encode_alarm_clear, 1)[1] == []
    d.emu.inject('offline', on=False)
    assert d.emu.state == State.IDLE and len(d.send(p.encode_start)[1]) == 1


def test_delay_with_count_and_jitter():
    d = Driver(latency=0.0002)
    assert d.send(p.encode_start)[1][0][0] == pytest.approx(0.0002)
    d.emu.inject('delay', seconds=0.009, n=2)
    assert d.send(p.encode_start)[1][0][0] == pytest.approx(0.009)
    assert d.send(p.encode_start)[1][0][0] == pytest.approx(0.009)
    assert d.send(p.encode_start)[1][0][0] == pytest.approx(0.0002)
    d.emu.inject('delay', seconds=0.02, jitter=0.005)
    delays = [d.send(p.encode_start)[1][0][0] for _ in range(20)]
    assert all(0.02 <= x <= 0.025 for x in delays) and len(set(delays)) > 1
    d.emu.inject('clear')
    assert d.send(p.encode_start)[1][0][0] == pytest.approx(0.0002)


def test_reply_mutations():
    d = Driver()
    d.one(p.encode_start)
    d.emu.inject('wrong_seq')
    seq, replies = d.send(p.encode_start)
    assert p.validate_reply(replies[0][1], seq, p.CMD_START) is p.ReplyCheck.BAD_SEQ
    d.emu.inject('stale')
    seq, replies = d.send(p.encode_motion, motion())
    assert [p.validate_reply(r, seq, p.CMD_MOTION) for _, r in replies] == [p.ReplyCheck.STALE, p.ReplyCheck.OK]
    d.emu.inject('truncate', length=40)
    seq, replies = d.send(p.encode_motion, motion())
    assert len(replies[0][1]) == 40 and p.validate_reply(replies[0][1], seq, p.CMD_MOTION) is p.ReplyCheck.TRUNCATED
    d.emu.inject('oversize', extra=7)
    seq, replies = d.send(p.encode_motion, motion())
    assert len(replies[0][1]) == 85 and p.validate_reply(replies[0][1], seq, p.CMD_MOTION) is p.ReplyCheck.OK
    for kind in ('wrong_src', 'wrong_dst'):
        d.emu.inject(kind)
        seq, replies = d.send(p.encode_motion, motion())
        assert p.validate_reply(replies[0][1], seq, p.CMD_MOTION) is p.ReplyCheck.FOREIGN
    d.emu.inject('wrong_cmd')
    seq, replies = d.send(p.encode_motion, motion())
    assert p.validate_reply(replies[0][1], seq, p.CMD_MOTION) is p.ReplyCheck.BAD_CMD
    seq, replies = d.send(p.encode_motion, motion())  # counts consumed: clean again
    assert p.validate_reply(replies[0][1], seq, p.CMD_MOTION) is p.ReplyCheck.OK


@pytest.mark.parametrize('code', sorted(p.SERVO_ALARMS))
def test_any_servo_alarm_latched_until_clear(code):
    d = Driver()
    d.start()
    d.emu.inject('servo_alarm', axis=3, code=code)
    r = d.cycle(motion(), 2)
    assert r.alarm_codes[3] == code and p.alarm_code(int(r.status[3])) == code
    d.one(p.encode_alarm_clear, 4)
    assert d.cycle(motion(), 1).alarm_codes[3] == 0


def test_sticky_alarm_survives_clear():
    d = Driver()
    d.emu.inject('servo_alarm', axis=1, code=0x0B, sticky=True)
    d.one(p.encode_alarm_clear, 2)
    assert d.one(p.encode_start).alarm_codes[1] == 0x0B
    assert 'survives' in ' '.join(d.emu.event_texts())


def test_comm_alarm_temperature_and_limit_warning():
    d = Driver()
    d.emu.inject('comm_alarm', code=0x06)
    d.emu.inject('temperature', on=True)
    d.emu.inject('limit_warning', axis=5, positive=False, on=True)
    r = d.one(p.encode_start)
    assert r.comm_alarm_code == 0x06 and r.comm_status & p.COMM_ST_TEMPERATURE
    assert int(r.status[5]) & p.SERVO_ST_LIMIT_NEG and r.alarm_codes[5] == 0
    r = d.one(p.encode_alarm_clear, 1)
    assert d.one(p.encode_start).comm_alarm_code == 0


def test_switch_events():
    d = Driver()
    d.emu.inject('estop', pressed=True)
    r = d.one(p.encode_start)
    assert not r.comm_status & p.COMM_ST_ESTOP_OPEN
    assert r.comm_alarm_code == 0x11 and r.alarm_codes.tolist() == [0x11] * 7
    d.one(p.encode_alarm_clear, 1)
    assert d.one(p.encode_start).alarm_codes[0] == 0x11  # still pressed: re-latched
    d.emu.inject('estop', pressed=False)
    d.start()

    d2 = Driver()
    d2.start()
    f = motion()
    f.comm_word = p.COMM_CMD_MONITOR_DEADMAN
    r = d2.cycle(f, 2)
    assert r.comm_alarm_code == 0x12  # monitored, not held

    d3 = Driver()
    d3.emu.inject('limit_switch', closed=True)
    r = d3.one(p.encode_start)
    assert not r.comm_status & p.COMM_ST_LIMIT_SWITCH_OPEN and r.comm_alarm_code == 0x13
    d3.emu.inject('teaching_switch', closed=True)
    assert d3.one(p.encode_start).comm_status & p.COMM_ST_TEACHING_CLOSED


def test_power_lost_uncontrollable_and_stuck_axis():
    d = Driver()
    d.start()
    d.emu.inject('power_lost', axis=0)
    d.emu.inject('uncontrollable', axis=1)
    d.emu.inject('arm_uncontrollable')
    r = d.cycle(motion(speed=[1000] * 7), 2)
    assert int(r.status[0]) & p.SERVO_ST_POWER_OFF
    assert int(r.status[1]) & p.SERVO_ST_NOT_CONTROLLABLE
    assert r.comm_status & p.COMM_ST_NOT_CONTROLLABLE

    d2 = Driver()
    d2.start()
    d2.emu.inject('stuck', axis=3)
    r0 = d2.cycle(motion(speed=[2500] * 7), 1)
    for _ in range(60):
        r = d2.cycle(motion(speed=[2500] * 7), 1)
        if r.alarm_codes[3]:
            break
    assert r.angle[3] == r0.angle[3]
    assert r.alarm_codes[3] == p.ALARM_SPEED_DEVIATION
    assert r.alarm_codes[0] == 0


def test_restart_forgets_everything():
    d = Driver()
    d.start()
    d.emu.inject('servo_alarm', axis=0, code=0x05)
    d.emu.inject('restart')
    assert d.emu.state == State.IDLE and not d.emu.alarms.any()
    d.emu.inject('stale')
    seq, replies = d.send(p.encode_start)
    assert len(replies) == 1  # no sequence history for a stale copy


def test_scheduled_faults_by_frame_count_and_time():
    d = Driver()
    d.emu.inject('drop', n=1, at_frame=3)
    assert len(d.send(p.encode_alarm_clear, 1)[1]) == 1
    assert len(d.send(p.encode_alarm_clear, 1)[1]) == 1
    assert d.send(p.encode_alarm_clear, 1)[1] == []  # the third frame
    d.emu.inject('servo_alarm', axis=6, code=0x0D, at_time=0.05)
    d.t = 0.049
    d.emu.tick(d.t)
    assert d.emu.alarms[6] == 0
    d.t = 0.051
    d.emu.tick(d.t)
    assert d.emu.alarms[6] == 0x0D
    assert any('scheduled' in t for t in d.emu.event_texts())


# --- control channel and executable options ---------------------------------------------------------


def test_control_requests():
    emu = ControllerEmulator(EmulatorConfig(), model=MODEL)
    assert handle_control(emu, json.dumps({'fault': 'servo_alarm', 'axis': 1, 'code': 8}).encode())['ok']
    assert emu.alarms[1] == 8
    status = handle_control(emu, b'{"query": "status"}')
    assert status['ok'] and status['alarms'][1] == 8 and status['state'] == 'IDLE'
    assert not handle_control(emu, b'{"fault": "nope"}')['ok']
    assert not handle_control(emu, b'not json')['ok']
    assert not handle_control(emu, b'[1]')['ok']


def test_server_serves_frames_and_control_over_udp_loopback():
    emu = ControllerEmulator(EmulatorConfig(), model=MODEL)
    with EmulatorServer(emu, port=0, control_port=0) as srv, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(2.0)
        s.sendto(p.encode_start(7), ('127.0.0.1', srv.port))
        data, _ = s.recvfrom(1024)
        assert len(data) == 78 and data[4] == 7
        assert control_request(srv.control_port, {'fault': 'drop', 'n': 1})['ok']
        s.sendto(p.encode_start(8), ('127.0.0.1', srv.port))
        s.sendto(p.encode_start(9), ('127.0.0.1', srv.port))
        data, _ = s.recvfrom(1024)
        assert data[4] == 9  # the reply to 8 was dropped
        assert control_request(srv.control_port, {'query': 'status'})['stats']['dropped'] == 1


def test_fault_spec_and_ros_style_arguments():
    assert parse_faults('drop,n=50,at_time=3.0; servo_alarm,axis=1,code=8,sticky=true') == [
        ('drop', {'n': 50, 'at_time': 3.0}), ('servo_alarm', {'axis': 1, 'code': 8, 'sticky': True})]
    with pytest.raises(ValueError):
        parse_faults('drop,n')
    argv = normalise_argv(['--latency', '0.001', '--ros-args', '-p', 'port:=1234', '-r', '__node:=x',
                           '-p', 'faults:=drop,n=1'])
    assert argv == ['--latency', '0.001', '--port', '1234', '--faults', 'drop,n=1']


def test_command_line_options_build_the_configuration():
    assert config_from_args(build_parser().parse_args([])) == EmulatorConfig()
    argv = normalise_argv(['--ros-args', '-p', 'initial_positions:=[0.0, 0.1, 0.0, 1.0, 0.0, 1.5, 0.0]',
                           '-p', 'gear_ratios:=[100.0, 100.0, 80.0, 80.0, 50.0, 50.0, 50.0]',
                           '-p', 'start_with_alarm:=true', '-p', 'cycle:=0.004', '-p', 'arm:=6C',
                           '-p', 'reply_pad:=-1', '-p', 'comm_nominal:=8204'])
    cfg = config_from_args(build_parser().parse_args(argv))
    assert list(cfg.initial_positions) == [0.0, 0.1, 0.0, 1.0, 0.0, 1.5, 0.0]
    assert cfg.gear_ratios == (100.0, 100.0, 80.0, 80.0, 50.0, 50.0, 50.0)
    assert cfg.start_with_alarm and cfg.cycle == 0.004 and cfg.arm == '6C' and cfg.reply_pad is None
    assert cfg.comm_nominal == 0x200C
    with pytest.raises(SystemExit):
        build_parser().parse_args(['--start_with_alarm', 'maybe'])
