"""PA10 ARCNET frames: layouts, unit scalings, status and alarm decoding, reply validation.

Everything follows ``pa10_arcnet_protocol.md`` (section numbers below refer to it). A *frame* is
what a Linux packet socket sends or receives on the ARCNET interface: the 4-byte ARCNET hard header
``{src, dst, offset, pad}``, then ``seq`` and ``cmd``, then the data. Multi-byte fields are
big-endian. Slot ``k`` (0..6) is axis S1 S2 S3 E1 E2 W1 W2; the ``A`` command numbers axes ``k + 1``
by default (Q3).

Units on the wire (3.2): angle 2π/819200 rad per count (s32), speed 2e-4 rad/s per count (s16),
torque rated-motor-torque/4096 per count (s16, motor side). Every conversion to counts rounds to
nearest and **saturates** to the field's range (Orca wrapped around, 5.5 item 10); NaN becomes 0.

Pure functions and small dataclasses only; no I/O.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import struct
from collections.abc import Sequence

import numpy as np

# --- Addresses and header (1.1, 1.4) -------------------------------------------------------------

#: Node id of the PC's ARCNET board (the board must be set to it: software cannot choose it).
PC_NODE = 0xFF
#: Node id of the PA10 controller.
CONTROLLER_NODE = 0xFE
#: Byte 3 of every PC frame (Orca's value; it never reaches the wire in a short packet, Q9).
PAD_BYTE = 0xB7
#: ARCNET hard header {src, dst, offset, pad} [bytes].
HARD_HEADER_LEN = 4
#: Hard header + seq + cmd [bytes].
HEADER_LEN = 6
#: ARCNET short-packet page [bytes]: offset byte = PAGE - payload length.
PAGE_LEN = 256
#: Slots in every command and reply (7C and 6C alike, 3.4).
N_SLOTS = 7
#: Sequence numbers are 7-bit (values >= 0x80 select other kernel encapsulations, 2.1).
SEQ_MODULO = 128

# --- Command codes (2.1) ---------------------------------------------------------------------------

CMD_START = 0x53  # 'S' start control
CMD_END = 0x45  # 'E' end control
CMD_ALARM_CLEAR = 0x41  # 'A' alarm clear, one axis
CMD_MOTION = 0x43  # 'C' motion command, all axes
#: 'T' ("start brake release" per Orca, meaning unknown, Q4). Never sent by the driver: the encoders
#: below refuse it; only the emulator knows the value, to answer it as an unknown command.
CMD_T = 0x54
DRIVER_COMMANDS = frozenset({CMD_START, CMD_END, CMD_ALARM_CLEAR, CMD_MOTION})

#: Frame length per command [bytes] (2.1).
FRAME_LEN = {CMD_START: 6, CMD_END: 6, CMD_ALARM_CLEAR: 8, CMD_MOTION: 50}
#: Length of the status reply [bytes] (2.6).
REPLY_LEN = 78

# --- Servo command word (2.5) ----------------------------------------------------------------------

SERVO_CMD_BRAKE = 0x0001  # brake engaged (polarity Q1: configurable in the backend)
SERVO_CMD_POWER = 0x0002  # servo power on
SERVO_CMD_TORQUE_MODE = 0x0004  # torque command mode (clear: speed mode)
SERVO_CMD_STOP_ON_OTHER_ALARM = 0x0010  # an alarm on another axis also stops this one
#: Communication-CPU command word: ask the controller to monitor the dead-man switch.
COMM_CMD_MONITOR_DEADMAN = 0x0008

# --- Servo status word (2.6) -----------------------------------------------------------------------

SERVO_ST_LIMIT_POS = 0x0001  # positive angle limit reached (warning)
SERVO_ST_LIMIT_NEG = 0x0002  # negative angle limit reached (warning)
SERVO_ST_NOT_CONTROLLABLE = 0x4000
SERVO_ST_POWER_OFF = 0x8000
#: Bits 4..11 hold one enumerated alarm code (not flags): ``code = (word >> 4) & 0xFF``.
ALARM_FIELD = 0x0FF0
ALARM_SHIFT = 4

# --- Communication-CPU status word (2.6) -----------------------------------------------------------

COMM_ST_DEADMAN_CLOSED = 0x0001
COMM_ST_TEMPERATURE = 0x0002  # power-supply temperature abnormal (warning)
COMM_ST_POWER_100V_ON = 0x0004
COMM_ST_ESTOP_OPEN = 0x0008
COMM_ST_TEACHING_CLOSED = 0x1000
COMM_ST_LIMIT_SWITCH_OPEN = 0x2000
COMM_ST_NOT_CONTROLLABLE = 0x4000
#: Nominal running comm status (inferred, Q22): e-stop open, limit switch open, 100 V on.
COMM_ST_NOMINAL = COMM_ST_LIMIT_SWITCH_OPEN | COMM_ST_ESTOP_OPEN | COMM_ST_POWER_100V_ON

#: Servo alarm codes (the value of bits 4..11) and their meaning (2.6).
SERVO_ALARMS: dict[int, str] = {
    0x01: 'shared-memory fault',
    0x02: 'EEPROM fault',
    0x05: 'CPU fault',
    0x06: 'speed-deviation fault',
    0x07: 'resolver-deviation fault',
    0x08: 'position limit exceeded',
    0x09: 'motor-torque fault',
    0x0A: 'IPM (power module) fault',
    0x0B: 'brake short circuit',
    0x0C: 'motor-side resolver short circuit',
    0x0D: 'gear-side resolver short circuit',
    0x0E: 'over-current',
    0x0F: 'over-speed',
    0x10: 'unidentified CPU fault',
    0x11: 'emergency-stop switch closed',
    0x12: 'dead-man switch opened',
    0x13: 'limit switch closed',
    0xFF: 'communication time-out',
}

#: Communication-CPU alarm codes (same field encoding) and their meaning (2.6).
COMM_ALARMS: dict[int, str] = {
    0x02: 'EEPROM fault',
    0x03: 'ARCNET initialisation error',
    0x04: 'CPU fault',
    0x05: 'communication with the PC timed out',
    0x06: 'power-supply temperature fault',
    0x07: '100 V output fault',
    0x10: 'unidentified fault',
    0x11: 'emergency-stop switch closed',
    0x12: 'dead-man switch opened',
    0x13: 'limit switch closed',
}

# Named codes used by the emulator and the tests.
ALARM_POSITION_LIMIT = 0x08
ALARM_OVER_SPEED = 0x0F
ALARM_SPEED_DEVIATION = 0x06
ALARM_ESTOP = 0x11
ALARM_DEADMAN = 0x12
ALARM_LIMIT_SWITCH = 0x13
ALARM_COMM_TIMEOUT = 0xFF
COMM_ALARM_PC_TIMEOUT = 0x05

# --- Scalings (3.2) --------------------------------------------------------------------------------

#: Joint angle [rad] per count (0.439453125e-3 deg).
ANGLE_RAD_PER_COUNT = 2.0 * math.pi / 819200.0
#: Joint speed counts per rad/s.
SPEED_COUNTS_PER_RAD_S = 5000.0
#: Torque counts for 100 % of the slot's rated motor torque.
TORQUE_COUNTS_PER_RATED = 4096.0

S16 = (-(2**15), 2**15 - 1)
S32 = (-(2**31), 2**31 - 1)
U16_MAX = 0xFFFF

_CMD_DATA = struct.Struct('>' + 'Hhh' * N_SLOTS + 'H')  # 44 bytes
_REPLY_DATA = struct.Struct('>' + 'Hihh' * N_SLOTS + 'H')  # 72 bytes
assert _CMD_DATA.size == FRAME_LEN[CMD_MOTION] - HEADER_LEN
assert _REPLY_DATA.size == REPLY_LEN - HEADER_LEN


class FrameError(ValueError):
    """A frame cannot be built or parsed (bad argument, wrong length)."""


# --- Count conversions -----------------------------------------------------------------------------


def to_counts(x: np.ndarray | float, lo: int, hi: int) -> np.ndarray:
    """Round half away from zero and saturate to ``[lo, hi]``; NaN becomes 0, ±inf saturates.

    Args:
        x: Value(s) already expressed in counts (float).
        lo, hi: Inclusive range of the wire field.

    Returns:
        ``int64`` array of the same shape.
    """
    a = np.minimum(np.maximum(np.asarray(x, dtype=float), float(lo)), float(hi))
    r = np.trunc(a + np.copysign(0.5, a))
    r = np.minimum(np.maximum(r, float(lo)), float(hi))
    return np.where(r == r, r, 0.0).astype(np.int64)  # r != r: NaN


def counts_list(x: np.ndarray | Sequence[float], lo: int, hi: int) -> list[int]:
    """Saturated counts as a list of ints (integer input is clipped, float input rounded as :func:`to_counts`)."""
    a = np.asarray(x)
    if a.dtype.kind in 'iu':
        return np.minimum(np.maximum(a.astype(np.int64), lo), hi).ravel().tolist()
    return to_counts(a, lo, hi).ravel().tolist()


def _count(x: float, lo: int, hi: int) -> int:
    return int(to_counts(x, lo, hi))


def speed_to_counts(speed: np.ndarray | float) -> np.ndarray:
    """Joint speed [rad/s] → s16 speed counts (saturated)."""
    return to_counts(np.asarray(speed, dtype=float) * SPEED_COUNTS_PER_RAD_S, *S16)


def counts_to_speed(counts: np.ndarray | int) -> np.ndarray:
    """s16 speed counts → joint speed [rad/s]."""
    return np.asarray(counts, dtype=float) / SPEED_COUNTS_PER_RAD_S


def torque_to_counts(motor_torque: np.ndarray | float, rated: np.ndarray | float) -> np.ndarray:
    """Motor torque [N·m] → s16 torque counts (4096 = rated), saturated (±8 × rated)."""
    return to_counts(np.asarray(motor_torque, dtype=float) / np.asarray(rated, dtype=float)
                     * TORQUE_COUNTS_PER_RATED, *S16)


def counts_to_torque(counts: np.ndarray | int, rated: np.ndarray | float) -> np.ndarray:
    """s16 torque counts → motor torque [N·m]."""
    return np.asarray(counts, dtype=float) / TORQUE_COUNTS_PER_RATED * np.asarray(rated, dtype=float)


def angle_to_counts(angle: np.ndarray | float) -> np.ndarray:
    """Joint angle [rad] → s32 angle counts (saturated)."""
    return to_counts(np.asarray(angle, dtype=float) / ANGLE_RAD_PER_COUNT, *S32)


def counts_to_angle(counts: np.ndarray | int) -> np.ndarray:
    """s32 angle counts → joint angle [rad]."""
    return np.asarray(counts, dtype=float) * ANGLE_RAD_PER_COUNT


# --- Sequence numbers ------------------------------------------------------------------------------


class SeqCounter:
    """7-bit request sequence numbers: ``start``, ``start + step``, … modulo 128.

    ``step=1`` is the recommended counter (2.1); ``step=2, start=1`` reproduces the odd numbers
    1, 3, …, 127 that Orca sent on hardware (Q7).
    """

    def __init__(self, start: int = 1, step: int = 1) -> None:
        if not 0 <= start < SEQ_MODULO or not 1 <= step < SEQ_MODULO:
            raise FrameError(f'sequence start {start} / step {step} out of the 7-bit range')
        self._next = start
        self._step = step

    def next(self) -> int:
        """Return the next sequence number and advance."""
        value = self._next
        self._next = (self._next + self._step) % SEQ_MODULO
        return value


def seq_behind(expected: int, got: int) -> int:
    """How many numbers ``got`` lies behind ``expected`` on the 7-bit ring (0 = equal)."""
    return (expected - got) % SEQ_MODULO


# --- Frame building --------------------------------------------------------------------------------


def _header(seq: int, cmd: int, data_len: int, src: int, dst: int, pad: int) -> bytes:
    if not 0 <= seq < SEQ_MODULO:
        raise FrameError(f'sequence number {seq} outside 0..127')
    for name, v in (('src', src), ('dst', dst), ('pad', pad), ('cmd', cmd)):
        if not 0 <= v <= 0xFF:
            raise FrameError(f'{name} {v} is not a byte')
    return bytes((src, dst, PAGE_LEN - (2 + data_len), pad, seq, cmd))


def encode_simple(seq: int, cmd: int, src: int = PC_NODE, dst: int = CONTROLLER_NODE,
                  pad: int = PAD_BYTE) -> bytes:
    """A header-only command: ``S`` (start control) or ``E`` (end control), 6 bytes (2.2, 2.3).

    Raises:
        FrameError: ``cmd`` is not ``S`` or ``E`` (in particular ``T`` is never built, Q4).
    """
    if cmd not in (CMD_START, CMD_END):
        raise FrameError(f'command 0x{cmd:02X} is not a header-only driver command (S or E)')
    return _header(seq, cmd, 0, src, dst, pad)


def encode_start(seq: int, **addr: int) -> bytes:
    """``S``: start control (6 bytes)."""
    return encode_simple(seq, CMD_START, **addr)


def encode_end(seq: int, **addr: int) -> bytes:
    """``E``: end control (6 bytes)."""
    return encode_simple(seq, CMD_END, **addr)


def encode_alarm_clear(seq: int, axis: int, src: int = PC_NODE, dst: int = CONTROLLER_NODE,
                       pad: int = PAD_BYTE) -> bytes:
    """``A``: clear the alarms of one axis (8 bytes, 2.4).

    Args:
        axis: Axis number as sent (1..7 with the default 1-based numbering, Q3), u16.
    """
    if not 0 <= axis <= U16_MAX:
        raise FrameError(f'axis number {axis} is not a u16')
    return _header(seq, CMD_ALARM_CLEAR, 2, src, dst, pad) + struct.pack('>H', axis)


@dataclasses.dataclass
class MotionFrame:
    """The data of one ``C`` motion command (2.5), in wire units.

    Attributes:
        words: ``(7,)`` servo command words (u16): brake, power, torque-mode, option bits.
        torque: ``(7,)`` torque command counts (s16).
        speed: ``(7,)`` speed command counts (s16).
        comm_word: Communication-CPU command word (u16).
    """

    words: np.ndarray
    torque: np.ndarray
    speed: np.ndarray
    comm_word: int = 0

    @classmethod
    def zeros(cls) -> MotionFrame:
        """All seven slots zero (no power, no brake bit, speed mode, value 0)."""
        z = np.zeros(N_SLOTS, dtype=np.int64)
        return cls(z.copy(), z.copy(), z.copy(), 0)

    @classmethod
    def brakes_on(cls, slots: np.ndarray | None = None) -> MotionFrame:
        """Orca's "brake on" command: servos on, brakes on, speed mode, zero (slots not in use zero)."""
        f = cls.zeros()
        used = np.ones(N_SLOTS, dtype=bool) if slots is None else np.asarray(slots, dtype=bool)
        f.words[used] = SERVO_CMD_POWER | SERVO_CMD_BRAKE
        return f


def encode_motion(seq: int, motion: MotionFrame, src: int = PC_NODE, dst: int = CONTROLLER_NODE,
                  pad: int = PAD_BYTE) -> bytes:
    """``C``: one motion command for all seven slots (50 bytes, 2.5).

    Values are saturated to their field (u16 words, s16 counts) before packing, so a caller's
    out-of-range value can never wrap around.
    """
    words = counts_list(motion.words, 0, U16_MAX)
    torque = counts_list(motion.torque, *S16)
    speed = counts_list(motion.speed, *S16)
    fields: list[int] = []
    for k in range(N_SLOTS):
        fields += [words[k], torque[k], speed[k]]
    comm = _count(float(motion.comm_word), 0, U16_MAX)
    return _header(seq, CMD_MOTION, _CMD_DATA.size, src, dst, pad) + _CMD_DATA.pack(*fields, comm)


# --- Frame parsing ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Header:
    """The 6 header bytes of any frame."""

    src: int
    dst: int
    offset: int
    pad: int
    seq: int
    cmd: int


def decode_header(frame: bytes) -> Header:
    """Parse the 6-byte header.

    Raises:
        FrameError: the frame is shorter than 6 bytes.
    """
    if len(frame) < HEADER_LEN:
        raise FrameError(f'frame of {len(frame)} bytes is shorter than the {HEADER_LEN}-byte header')
    return Header(*frame[:HEADER_LEN])


def decode_motion(frame: bytes) -> MotionFrame:
    """Parse the data of a ``C`` frame (the emulator's side). Longer frames: the rest is ignored.

    Raises:
        FrameError: shorter than 50 bytes.
    """
    n = FRAME_LEN[CMD_MOTION]
    if len(frame) < n:
        raise FrameError(f'C frame of {len(frame)} bytes, need {n}')
    v = _CMD_DATA.unpack_from(frame, HEADER_LEN)
    a = np.array(v[:-1], dtype=np.int64).reshape(N_SLOTS, 3)
    return MotionFrame(a[:, 0].copy(), a[:, 1].copy(), a[:, 2].copy(), int(v[-1]))


def decode_alarm_clear(frame: bytes) -> int:
    """Axis number of an ``A`` frame.

    Raises:
        FrameError: shorter than 8 bytes.
    """
    n = FRAME_LEN[CMD_ALARM_CLEAR]
    if len(frame) < n:
        raise FrameError(f'A frame of {len(frame)} bytes, need {n}')
    return struct.unpack_from('>H', frame, HEADER_LEN)[0]


@dataclasses.dataclass
class Reply:
    """A decoded 78-byte status reply (2.6), in wire units.

    Attributes:
        header: The 6 header bytes.
        status: ``(7,)`` servo status words (u16).
        angle: ``(7,)`` joint angle counts (s32).
        speed: ``(7,)`` joint speed counts (s16).
        torque: ``(7,)`` motor torque counts (s16).
        comm_status: Communication-CPU status word (u16).
    """

    header: Header
    status: np.ndarray
    angle: np.ndarray
    speed: np.ndarray
    torque: np.ndarray
    comm_status: int

    @property
    def alarm_codes(self) -> np.ndarray:
        """``(7,)`` servo alarm code per slot (0 = none)."""
        return (self.status >> ALARM_SHIFT) & 0xFF

    @property
    def comm_alarm_code(self) -> int:
        """Communication-CPU alarm code (0 = none)."""
        return alarm_code(self.comm_status)


def encode_reply(seq: int, cmd: int, status: np.ndarray, angle: np.ndarray, speed: np.ndarray,
                 torque: np.ndarray, comm_status: int, src: int = CONTROLLER_NODE, dst: int = PC_NODE,
                 pad: int = 0) -> bytes:
    """Build a 78-byte status reply (the emulator's side); values saturated to their fields."""
    st = counts_list(status, 0, U16_MAX)
    an = counts_list(angle, *S32)
    sp = counts_list(speed, *S16)
    tq = counts_list(torque, *S16)
    fields: list[int] = []
    for k in range(N_SLOTS):
        fields += [st[k], an[k], sp[k], tq[k]]
    comm = _count(float(comm_status), 0, U16_MAX)
    return _header(seq, cmd, _REPLY_DATA.size, src, dst, pad) + _REPLY_DATA.pack(*fields, comm)


def decode_reply(frame: bytes) -> Reply:
    """Parse a status reply of at least 78 bytes (longer: the rest is ignored, 2.8 item 1).

    Raises:
        FrameError: shorter than 78 bytes.
    """
    if len(frame) < REPLY_LEN:
        raise FrameError(f'reply of {len(frame)} bytes, need {REPLY_LEN}')
    v = _REPLY_DATA.unpack_from(frame, HEADER_LEN)
    a = np.array(v[:-1], dtype=np.int64).reshape(N_SLOTS, 4)
    return Reply(decode_header(frame), a[:, 0].copy(), a[:, 1].copy(), a[:, 2].copy(), a[:, 3].copy(),
                 int(v[-1]))


# --- Reply validation (2.8) ------------------------------------------------------------------------


class ReplyCheck(enum.Enum):
    """Verdict on one received frame while waiting for the reply to a request (2.8)."""

    OK = 'ok'
    FOREIGN = 'wrong src/dst'  # discard, keep waiting
    STALE = 'stale seq'  # an older request's late reply: discard, keep waiting
    TOO_SHORT = 'shorter than the header'
    TRUNCATED = 'truncated reply'
    BAD_SEQ = 'unexpected seq'
    BAD_CMD = 'wrong cmd echo'

    @property
    def keep_waiting(self) -> bool:
        """The frame is not the reply, but is no error either: wait on until the deadline."""
        return self in (ReplyCheck.FOREIGN, ReplyCheck.STALE)


def validate_reply(frame: bytes, seq: int, cmd: int, pc_node: int = PC_NODE,
                   controller_node: int = CONTROLLER_NODE, check_cmd: bool = True,
                   stale_window: int = SEQ_MODULO // 2 - 1) -> ReplyCheck:
    """Judge a received frame as the reply to request ``(seq, cmd)`` (2.8).

    * length ≥ 6, and for a ``C`` reply ≥ 78 (longer is accepted);
    * ``src`` = controller, ``dst`` = PC, otherwise :attr:`ReplyCheck.FOREIGN` (keep waiting);
    * ``seq`` equal to the request's; up to ``stale_window`` behind is :attr:`ReplyCheck.STALE`
      (keep waiting), anything else :attr:`ReplyCheck.BAD_SEQ`;
    * for a ``C`` request and ``check_cmd``, ``cmd`` echoed. Replies to ``S``, ``E``, ``A`` are only
      checked for address and ``seq`` (their layout is unknown, 2.7 / Q5);
    * bytes 2 and 3 are ignored.
    """
    if len(frame) < HEADER_LEN:
        return ReplyCheck.TOO_SHORT
    src, dst, _offset, _pad, rseq, rcmd = frame[:HEADER_LEN]
    if src != controller_node or dst != pc_node:
        return ReplyCheck.FOREIGN
    behind = seq_behind(seq, rseq)
    if behind != 0:
        return ReplyCheck.STALE if 1 <= behind <= stale_window else ReplyCheck.BAD_SEQ
    if cmd == CMD_MOTION:
        if check_cmd and rcmd != CMD_MOTION:
            return ReplyCheck.BAD_CMD
        if len(frame) < REPLY_LEN:
            return ReplyCheck.TRUNCATED
    return ReplyCheck.OK


# --- Status decoding -------------------------------------------------------------------------------


def alarm_code(word: int) -> int:
    """The enumerated alarm code held in bits 4..11 of a status word (not a bit set, 5.5 item 2)."""
    return (int(word) >> ALARM_SHIFT) & 0xFF


def alarm_field(code: int) -> int:
    """The status-word bits that encode alarm ``code`` (inverse of :func:`alarm_code`)."""
    if not 0 <= code <= 0xFF:
        raise FrameError(f'alarm code {code} is not a byte')
    return (code << ALARM_SHIFT) & ALARM_FIELD


def servo_alarm_text(code: int) -> str:
    """One description for a servo alarm code (unlisted codes are named as such, Q11)."""
    if code == 0:
        return 'no alarm'
    return SERVO_ALARMS.get(code, f'unlisted servo alarm code 0x{code:02X}')


def comm_alarm_text(code: int) -> str:
    """One description for a communication-CPU alarm code."""
    if code == 0:
        return 'no alarm'
    return COMM_ALARMS.get(code, f'unlisted communication-CPU alarm code 0x{code:02X}')


@dataclasses.dataclass(frozen=True)
class ServoStatus:
    """One slot's servo status word, decoded."""

    positive_limit: bool
    negative_limit: bool
    alarm_code: int
    controllable: bool
    powered: bool

    @classmethod
    def decode(cls, word: int) -> ServoStatus:
        """Decode a u16 servo status word."""
        w = int(word)
        return cls(bool(w & SERVO_ST_LIMIT_POS), bool(w & SERVO_ST_LIMIT_NEG), alarm_code(w),
                   not w & SERVO_ST_NOT_CONTROLLABLE, not w & SERVO_ST_POWER_OFF)


@dataclasses.dataclass(frozen=True)
class CommStatus:
    """The communication-CPU status word, decoded (teaching switch: the bit means *closed*, 5.5 item 6)."""

    deadman_closed: bool
    temperature_abnormal: bool
    power_100v_on: bool
    estop_open: bool
    teaching_closed: bool
    limit_switch_open: bool
    controllable: bool
    alarm_code: int

    @classmethod
    def decode(cls, word: int) -> CommStatus:
        """Decode a u16 communication-CPU status word."""
        w = int(word)
        return cls(bool(w & COMM_ST_DEADMAN_CLOSED), bool(w & COMM_ST_TEMPERATURE), bool(w & COMM_ST_POWER_100V_ON),
                   bool(w & COMM_ST_ESTOP_OPEN), bool(w & COMM_ST_TEACHING_CLOSED),
                   bool(w & COMM_ST_LIMIT_SWITCH_OPEN), not w & COMM_ST_NOT_CONTROLLABLE, alarm_code(w))


def describe_faults(reply: Reply, slots_in_use: np.ndarray, joint_labels: tuple[str, ...]) -> list[str]:
    """Every fault a reply reports, one text each: servo alarms, uncontrollable axes, comm alarm.

    Angle-limit bits and the temperature bit are warnings, not faults (Orca's defect 5.5 item 1).

    Args:
        slots_in_use: ``(7,)`` bool, the slots of axes the arm has (6C: slot 2 unused).
        joint_labels: ``(7,)`` names for the messages.
    """
    out = []
    for k in range(N_SLOTS):
        if not slots_in_use[k]:
            continue
        s = ServoStatus.decode(int(reply.status[k]))
        if s.alarm_code:
            out.append(f'{joint_labels[k]} alarm 0x{s.alarm_code:02X} {servo_alarm_text(s.alarm_code)}')
        if not s.controllable:
            out.append(f'{joint_labels[k]} not controllable')
    c = CommStatus.decode(reply.comm_status)
    if c.alarm_code:
        out.append(f'controller alarm 0x{c.alarm_code:02X} {comm_alarm_text(c.alarm_code)}')
    if not c.controllable:
        out.append('arm not controllable')
    return out
