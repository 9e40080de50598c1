"""ARCNET frames, scalings and decoding against pa10_arcnet_protocol.md (byte-exact where the spec gives bytes)."""

import math
import struct

import numpy as np
import pytest

from pa10_driver.arcnet import protocol as p


def hexbytes(text: str) -> bytes:
    return bytes.fromhex(text.replace(' ', ''))


# --- 2.5 worked examples (7-axis arm, seq 0x05) --------------------------------------------------


def test_hold_with_brakes_frame_is_byte_exact():
    frame = p.encode_motion(0x05, p.MotionFrame.brakes_on())
    expected = hexbytes('FF FE D2 B7 05 43' + ' 00 03 00 00 00 00' * 7 + ' 00 00')
    assert frame == expected
    assert len(frame) == 50


def test_brakes_released_speed_zero_slots():
    f = p.MotionFrame.zeros()
    f.words[:] = p.SERVO_CMD_POWER
    frame = p.encode_motion(0x05, f)
    assert frame[6:48] == hexbytes('00 02 00 00 00 00' * 7)


def test_header_only_and_alarm_clear_frames():
    assert p.encode_start(0x05) == hexbytes('FF FE FE B7 05 53')
    assert p.encode_end(0x7F) == hexbytes('FF FE FE B7 7F 45')
    assert p.encode_alarm_clear(0x05, 3) == hexbytes('FF FE FC B7 05 41 00 03')


def test_t_is_never_encoded_and_seq_stays_7_bit():
    with pytest.raises(p.FrameError):
        p.encode_simple(1, p.CMD_T)
    with pytest.raises(p.FrameError):
        p.encode_start(128)
    with pytest.raises(p.FrameError):
        p.encode_alarm_clear(1, 70000)


def test_encoder_saturates_instead_of_wrapping():
    f = p.MotionFrame.zeros()
    f.speed[0] = 40000  # beyond s16
    f.torque[1] = -40000
    f.words[2] = 0x1FFFF
    frame = p.encode_motion(1, f)
    w0, t0, s0 = struct.unpack_from('>Hhh', frame, 6)
    _, t1, _ = struct.unpack_from('>Hhh', frame, 12)
    w2, _, _ = struct.unpack_from('>Hhh', frame, 18)
    assert s0 == 32767 and t1 == -32768 and w2 == 0xFFFF


# --- reply layout (2.6) ---------------------------------------------------------------------------


def test_reply_decoding_signed_fields_and_offsets():
    status = np.array([0x8000, 0x0001, 0x0050, 0, 0, 0, 0x4002])
    angle = np.array([-819200, 409600, 1, 0, 0, 0, -(2 ** 31)])
    speed = np.array([-500, 500, 0, 0, 0, 0, 32767])
    torque = np.array([-2048, 4096, 0, 0, 0, 0, -32768])
    frame = p.encode_reply(9, p.CMD_MOTION, status, angle, speed, torque, 0x200C)
    assert len(frame) == 78
    assert frame[:6] == bytes((0xFE, 0xFF, 182, 0, 9, 0x43))
    # slot 0 by hand: u16 status, s32 angle, s16 speed, s16 torque at offsets 6, 8, 12, 14
    assert struct.unpack_from('>Hihh', frame, 6) == (0x8000, -819200, -500, -2048)
    assert struct.unpack_from('>H', frame, 76)[0] == 0x200C
    r = p.decode_reply(frame + b'\x00' * 5)  # longer replies are accepted, the rest ignored
    assert r.header.seq == 9
    np.testing.assert_array_equal(r.angle, angle)
    np.testing.assert_array_equal(r.speed, speed)
    np.testing.assert_array_equal(r.torque, torque)
    assert r.comm_status == 0x200C
    assert r.alarm_codes.tolist() == [0, 0, 0x05, 0, 0, 0, 0]
    with pytest.raises(p.FrameError):
        p.decode_reply(frame[:77])


def test_command_round_trip_for_the_emulator_side():
    f = p.MotionFrame.zeros()
    f.words[:] = [3, 2, 6, 0, 2, 2, 0x12]
    f.torque[:] = [-1, 2, -3, 4, -5, 6, -7]
    f.speed[:] = [100, -100, 0, 32767, -32768, 1, -1]
    f.comm_word = 0x0008
    g = p.decode_motion(p.encode_motion(3, f))
    for a, b in ((f.words, g.words), (f.torque, g.torque), (f.speed, g.speed)):
        np.testing.assert_array_equal(a, b)
    assert g.comm_word == 0x0008
    assert p.decode_alarm_clear(p.encode_alarm_clear(1, 7)) == 7


# --- scalings (3.2) ------------------------------------------------------------------------------


def test_scalings():
    assert p.angle_to_counts(2 * math.pi) == 819200
    assert p.counts_to_angle(819200) == pytest.approx(2 * math.pi)
    assert p.counts_to_angle(1) == pytest.approx(7.669904e-6, rel=1e-6)
    assert p.speed_to_counts(0.1) == 500
    assert p.counts_to_speed(-5000) == pytest.approx(-1.0)
    assert p.torque_to_counts(0.145, 0.29) == 2048  # 50 % rated
    assert p.counts_to_torque(4096, 4.64) == pytest.approx(4.64)


def test_saturation_rounding_and_nan():
    counts = p.speed_to_counts([7.0, -7.0, np.inf, -np.inf, np.nan, 0.0001, -0.0001, 1e-5])
    assert counts.tolist() == [32767, -32768, 32767, -32768, 0, 1, -1, 0]  # 0.5 rounds away from zero
    assert p.torque_to_counts(9 * 2.0, 2.0) == 32767  # 9 x rated > 8 x rated: saturated
    assert p.torque_to_counts(-9 * 2.0, 2.0) == -32768
    assert p.angle_to_counts(1e9) == 2 ** 31 - 1
    assert p.to_counts([2.5, -2.5, 2.4999], -10, 10).tolist() == [3, -3, 2]


def test_sequence_counter():
    c = p.SeqCounter()
    seq = [c.next() for _ in range(130)]
    assert seq[0] == 1 and seq[126] == 127 and seq[127] == 0 and seq[128] == 1
    assert all(0 <= s < 128 for s in seq)
    odd = p.SeqCounter(start=1, step=2)
    vals = {odd.next() for _ in range(200)}
    assert vals == set(range(1, 128, 2))  # Orca's numbers (Q7)


# --- validation (2.8) ----------------------------------------------------------------------------


def reply(seq=5, cmd=p.CMD_MOTION, src=p.CONTROLLER_NODE, dst=p.PC_NODE):
    z = np.zeros(7, dtype=int)
    return p.encode_reply(seq, cmd, z, z, z, z, 0, src=src, dst=dst)


@pytest.mark.parametrize('frame, expected', [
    (reply(), p.ReplyCheck.OK),
    (reply() + b'\x01\x02', p.ReplyCheck.OK),
    (reply(seq=4), p.ReplyCheck.STALE),
    (reply(seq=100), p.ReplyCheck.STALE),  # 33 behind: still an older request
    (reply(seq=6), p.ReplyCheck.BAD_SEQ),  # ahead of the request
    (reply(seq=69), p.ReplyCheck.BAD_SEQ),
    (reply()[:77], p.ReplyCheck.TRUNCATED),
    (reply()[:5], p.ReplyCheck.TOO_SHORT),
    (reply(src=0x01), p.ReplyCheck.FOREIGN),
    (reply(dst=0x01), p.ReplyCheck.FOREIGN),
    (reply(cmd=p.CMD_START), p.ReplyCheck.BAD_CMD),
])
def test_validate_motion_reply(frame, expected):
    assert p.validate_reply(frame, 5, p.CMD_MOTION) is expected


def test_validation_rules_for_other_commands_and_options():
    assert p.ReplyCheck.STALE.keep_waiting and p.ReplyCheck.FOREIGN.keep_waiting
    assert not p.ReplyCheck.BAD_SEQ.keep_waiting and not p.ReplyCheck.TRUNCATED.keep_waiting
    # S/E/A replies: only address and seq (their layout is unknown, Q5).
    six = bytes((p.CONTROLLER_NODE, p.PC_NODE, 0, 0, 5, 0x00))
    assert p.validate_reply(six, 5, p.CMD_START) is p.ReplyCheck.OK
    assert p.validate_reply(six, 5, p.CMD_MOTION) is p.ReplyCheck.BAD_CMD
    assert p.validate_reply(six, 5, p.CMD_MOTION, check_cmd=False) is p.ReplyCheck.TRUNCATED
    assert p.validate_reply(reply(cmd=0x00), 5, p.CMD_MOTION, check_cmd=False) is p.ReplyCheck.OK
    # bytes 2 and 3 are ignored
    odd = bytearray(reply())
    odd[2], odd[3] = 0x00, 0xAA
    assert p.validate_reply(bytes(odd), 5, p.CMD_MOTION) is p.ReplyCheck.OK
    # wrap-around: request 0, reply 127 is one behind
    assert p.validate_reply(reply(seq=127), 0, p.CMD_MOTION) is p.ReplyCheck.STALE


# --- status and alarm decoding -------------------------------------------------------------------


def test_alarm_field_is_an_enumerated_code_not_bits():
    # 0x0050 = 0x0010 | 0x0040 bitwise, but it is the single code 0x05 (CPU fault).
    assert p.alarm_code(0x0050) == 0x05
    assert p.servo_alarm_text(p.alarm_code(0x0050)) == 'CPU fault'
    assert p.alarm_code(0x0FF0) == 0xFF
    assert p.servo_alarm_text(0xFF) == 'communication time-out'
    assert p.alarm_code(0x8003) == 0  # flags only
    assert p.alarm_field(0x13) == 0x0130
    for code in p.SERVO_ALARMS:
        assert p.alarm_code(p.alarm_field(code) | 0x8003) == code
    assert 'unlisted' in p.servo_alarm_text(0x03)
    assert p.comm_alarm_text(0x05).startswith('communication')


def test_describe_faults_one_text_per_alarm():
    status = np.zeros(7, dtype=int)
    status[1] = p.alarm_field(0x50 >> 4)  # 0x0050
    status[3] = p.SERVO_ST_LIMIT_POS  # a warning, not a fault (Orca defect 1)
    status[5] = p.SERVO_ST_NOT_CONTROLLABLE
    z = np.zeros(7, dtype=int)
    r = p.decode_reply(p.encode_reply(1, p.CMD_MOTION, status, z, z, z, p.COMM_ST_NOMINAL | p.COMM_ST_TEMPERATURE))
    labels = ('s1', 's2', 's3', 'e1', 'e2', 'w1', 'w2')
    faults = p.describe_faults(r, np.ones(7, dtype=bool), labels)
    assert faults == ['s2 alarm 0x05 CPU fault', 'w1 not controllable']
    r2 = p.decode_reply(p.encode_reply(1, p.CMD_MOTION, z, z, z, z, p.alarm_field(0x11) | p.COMM_ST_NOT_CONTROLLABLE))
    assert p.describe_faults(r2, np.ones(7, dtype=bool), labels) == [
        'controller alarm 0x11 emergency-stop switch closed', 'arm not controllable']
    unused = np.ones(7, dtype=bool)
    unused[1] = False
    assert p.describe_faults(r, unused, labels) == ['w1 not controllable']


def test_status_words_decoded():
    s = p.ServoStatus.decode(0x8000 | 0x4000 | 0x0002 | 0x00F0)
    assert (s.powered, s.controllable, s.negative_limit, s.positive_limit, s.alarm_code) == (False, False, True,
                                                                                            False, 0x0F)
    c = p.CommStatus.decode(0x200C | 0x1000 | 0x0001)
    assert c.teaching_closed and c.deadman_closed and c.estop_open and c.limit_switch_open and c.power_100v_on
    assert c.controllable and not c.temperature_abnormal and c.alarm_code == 0
    assert p.COMM_ST_NOMINAL == 0x200C
