"""Keyboard jogging of the PA10 through the servo (``key_teleop``'s core), ROS-free.

Keys map to a jog channel: flange translation and rotation (a twist, in ``pa10_base_link`` or
``pa10_flange``), the arm angle (a rate), or one joint (a joint velocity). The deadman is the key
repeat: a channel moves only while its key keeps arriving. After the first press the terminal's
repeat starts late (``first_timeout``); once the key repeats, a gap longer than ``repeat_timeout``
means it was released. Focus loss stops at once.
"""

from __future__ import annotations

import dataclasses

import numpy as np

#: key → (channel, axis, sign); channels ``linear``, ``angular`` (axis 0-2), ``psi``, ``joint``.
BINDINGS: dict[str, tuple[str, int, float]] = {
    'w': ('linear', 0, 1.0), 's': ('linear', 0, -1.0),
    'a': ('linear', 1, 1.0), 'd': ('linear', 1, -1.0),
    'r': ('linear', 2, 1.0), 'f': ('linear', 2, -1.0),
    'u': ('angular', 0, 1.0), 'o': ('angular', 0, -1.0),
    'i': ('angular', 1, 1.0), 'k': ('angular', 1, -1.0),
    'j': ('angular', 2, 1.0), 'l': ('angular', 2, -1.0),
    'z': ('psi', 0, -1.0), 'x': ('psi', 0, 1.0),
    '=': ('joint', 0, 1.0), '+': ('joint', 0, 1.0), '-': ('joint', 0, -1.0),
}

HELP = """PA10 keyboard jog (through the servo)   Ctrl-C: quit
  translate  w/s: +x/-x   a/d: +y/-y   r/f: +z/-z
  rotate     u/o: roll +/-   i/k: pitch +/-   j/l: yaw +/-
  arm angle  x/z: +/-        joint: 1-7 select, =/- jog
  speed      ]/[: faster/slower   t: base/flange frame   space: stop
  Hold a key: motion only while it repeats."""


@dataclasses.dataclass(frozen=True)
class JogParams:
    """Speeds at scale 1 and the deadman timing.

    Attributes:
        linear_speed: [m/s]. angular_speed: [rad/s]. psi_speed: arm angle [rad/s].
        joint_speed: [rad/s].
        first_timeout: Wait for the first repeat of a new key [s] (terminal repeat delay).
        repeat_timeout: A repeating key missing this long is released [s].
        scale_step: Factor of one speed step. scale_range: ``(lo, hi)`` of the speed scale.
    """

    linear_speed: float = 0.05
    angular_speed: float = 0.3
    psi_speed: float = 0.3
    joint_speed: float = 0.3
    first_timeout: float = 0.6
    repeat_timeout: float = 0.15
    scale_step: float = 1.1
    scale_range: tuple[float, float] = (0.1, 2.0)


@dataclasses.dataclass
class JogCommand:
    """What to send: ``kind`` ``twist`` (6,) in ``frame``, ``psi`` (rate [rad/s]) or ``joint`` (index, rad/s)."""

    kind: str
    twist: np.ndarray | None = None
    frame: str = 'pa10_base_link'
    psi_rate: float = 0.0
    joint: int = 0
    joint_velocity: float = 0.0


class Jog:
    """The keyboard state: pressed key, its repeats, the speed scale, the frame, the selected joint."""

    def __init__(self, p: JogParams, frames: tuple[str, str] = ('pa10_base_link', 'pa10_flange')) -> None:
        self.p = p
        self.scale = 1.0
        self.frames = frames
        self.frame = frames[0]
        self.joint = 0
        self.key = ''
        self.repeats = 0
        self.last = -1e18

    def key_event(self, key: str, now: float) -> None:
        """A key arrived at ``now`` [s]."""
        if key in BINDINGS:
            self.repeats = self.repeats + 1 if key == self.key else 1
            self.key, self.last = key, now
            return
        self.stop()
        if key in '1234567' and key:
            self.joint = int(key) - 1
        elif key == ']':
            self.scale = min(self.p.scale_range[1], self.scale * self.p.scale_step)
        elif key == '[':
            self.scale = max(self.p.scale_range[0], self.scale / self.p.scale_step)
        elif key == 't':
            self.frame = self.frames[1] if self.frame == self.frames[0] else self.frames[0]

    def stop(self) -> None:
        """Release: no motion until the next key (space, focus loss, any non-motion key)."""
        self.key, self.repeats = '', 0

    def active(self, now: float) -> bool:
        """A motion key is held (it keeps repeating)."""
        if not self.key:
            return False
        timeout = self.p.repeat_timeout if self.repeats >= 2 else self.p.first_timeout
        if now - self.last > timeout:
            self.stop()
            return False
        return True

    def command(self, now: float) -> JogCommand | None:
        """The motion for the held key, or None when nothing is held."""
        if not self.active(now):
            return None
        channel, axis, sign = BINDINGS[self.key]
        p, s = self.p, self.scale * sign
        if channel in ('linear', 'angular'):
            v = np.zeros(6)
            v[axis + (3 if channel == 'angular' else 0)] = s * (p.angular_speed if channel == 'angular'
                                                               else p.linear_speed)
            return JogCommand('twist', twist=v, frame=self.frame)
        if channel == 'psi':
            return JogCommand('psi', psi_rate=s * p.psi_speed)
        return JogCommand('joint', joint=self.joint, joint_velocity=s * p.joint_speed)

    def describe(self, now: float) -> str:
        """One line: what moves, the speed scale, the frame, the selected joint."""
        moving = 'stopped'
        if self.active(now):
            channel, axis, sign = BINDINGS[self.key]
            name = {'linear': 'xyz', 'angular': ('roll', 'pitch', 'yaw')}.get(channel)
            what = name[axis] if name else ('arm angle' if channel == 'psi' else f'joint {self.joint + 1}')
            moving = f'moving {"+" if sign > 0 else "-"}{what}'
        frame = 'base' if self.frame == self.frames[0] else 'flange'
        return f'{moving} | speed x{self.scale:.2f} | frame {frame} | joint {self.joint + 1}'


def parse_keys(data: str) -> list[str]:
    """Split terminal input into keys; focus reports become ``'FOCUS_IN'`` / ``'FOCUS_OUT'``."""
    keys, i = [], 0
    while i < len(data):
        if data.startswith('\x1b[I', i):
            keys.append('FOCUS_IN')
            i += 3
        elif data.startswith('\x1b[O', i):
            keys.append('FOCUS_OUT')
            i += 3
        elif data[i] == '\x1b' and i + 2 < len(data) and data[i + 1] == '[':
            i += 3  # another escape sequence (arrows): ignored
        else:
            keys.append(data[i])
            i += 1
    return keys
