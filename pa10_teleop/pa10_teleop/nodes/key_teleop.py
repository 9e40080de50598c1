"""``key_teleop``: jog the PA10 from a terminal, through the servo (docs/nodes/key_teleop.md).

In the style of ``teleop_twist_keyboard``: keys jog the flange (``servo/twist``, base or flange
frame), the arm angle (``servo/arm_angle_rate``) and single joints (``servo/joint_jog``); the
screen shows the keys, the servo's status line (``servo/status``) and what moves. Motion only while
a key repeats (:class:`pa10_teleop.keyboard.Jog`); release or focus loss stops it. A reader thread
stores the keys; a timer at ``rate`` publishes and redraws.
"""

from __future__ import annotations

import math
import os
import select
import sys
import termios
import threading
import time
import tty

from geometry_msgs.msg import TwistStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from pa10_msgs_py import names
from pa10_msgs_py.msg import ServoStatus
from pa10_msgs_py.node_main import run_node
from pa10_msgs_py.params import Param, declare, values
from pa10_teleop.keyboard import HELP, Jog, JogParams, parse_keys

_J = JogParams()
#: servo/status code → name, for the status line.
SERVO_CODES = {v: k for k, v in vars(ServoStatus).items() if k.isupper() and isinstance(v, int)}
#: Terminal focus reporting on / off (xterm; terminals without it ignore the request).
FOCUS_ON, FOCUS_OFF = '\x1b[?1004h', '\x1b[?1004l'

SCHEMA = (
    Param('rate', 50.0, 'command publish rate while a key is held (and screen refresh)', 'Hz', (5.0, 500.0),
          read_only=True),
    Param('linear_speed', _J.linear_speed, 'flange speed at speed scale 1', 'm/s', (0.001, 0.25)),
    Param('angular_speed', _J.angular_speed, 'flange angular speed at speed scale 1', 'rad/s', (0.01, 1.0)),
    Param('arm_angle_speed', _J.psi_speed, 'arm-angle rate at speed scale 1', 'rad/s', (0.01, 1.0)),
    Param('joint_speed', _J.joint_speed, 'joint speed at speed scale 1', 'rad/s', (0.01, 1.0)),
    Param('first_timeout', _J.first_timeout, 'a new key moves this long while the terminal\'s key repeat '
          'starts', 's', (0.05, 2.0), read_only=True),
    Param('repeat_timeout', _J.repeat_timeout, 'a repeating key missing this long is taken as released', 's',
          (0.02, 1.0), read_only=True),
)


class KeyTeleop(Node):
    """The keyboard teleop node (module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('key_teleop', **kwargs)
        declare(self, SCHEMA)
        c = self.cfg = values(self, SCHEMA)
        if not os.isatty(sys.stdin.fileno()):
            raise ValueError('key_teleop reads the keyboard: run it in a terminal')
        self.jog = Jog(JogParams(linear_speed=c['linear_speed'], angular_speed=c['angular_speed'],
                                 psi_speed=c['arm_angle_speed'], joint_speed=c['joint_speed'],
                                 first_timeout=c['first_timeout'], repeat_timeout=c['repeat_timeout']),
                       (names.BASE_FRAME, names.FLANGE_FRAME))
        self._lock = threading.Lock()
        self._keys: list[tuple[str, float]] = []
        self._status: ServoStatus | None = None
        self._was_moving = False
        q = names.COMMAND_PUB_QOS
        self.twist_pub = self.create_publisher(TwistStamped, names.SERVO_TWIST, q)
        self.jog_pub = self.create_publisher(JointState, names.SERVO_JOINT_JOG, q)
        self.psi_pub = self.create_publisher(Float64, names.SERVO_ARM_ANGLE_RATE, q)
        self.create_subscription(ServoStatus, names.SERVO_STATUS, self._on_status, names.FEEDBACK_QOS)
        self._fd = sys.stdin.fileno()
        self._saved = termios.tcgetattr(self._fd)
        tty.setcbreak(self._fd)
        sys.stdout.write(FOCUS_ON + HELP + '\n\n')
        sys.stdout.flush()
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._read, name='key-reader', daemon=True)
        self._reader.start()
        self._frames = 0
        self.create_timer(1.0 / c['rate'], self._tick)

    def _on_status(self, msg: ServoStatus) -> None:
        self._status = msg

    def _read(self) -> None:
        """Store keys with their arrival time (the deadman needs the repeat timing)."""
        while not self._stop.is_set():
            ready, _, _ = select.select([self._fd], [], [], 0.1)
            if not ready:
                continue
            data = os.read(self._fd, 64).decode(errors='ignore')
            now = time.monotonic()
            with self._lock:
                self._keys.extend((k, now) for k in parse_keys(data))

    def _tick(self) -> None:
        with self._lock:
            keys, self._keys = self._keys, []
        for k, t in keys:
            if k in ('FOCUS_OUT', ' '):
                self.jog.stop()
            elif k != 'FOCUS_IN':
                self.jog.key_event(k, t)
        now = time.monotonic()
        cmd = self.jog.command(now)
        if cmd is not None:
            self._publish(cmd.kind, cmd)
        elif self._was_moving:
            self._publish('stop', None)
        self._was_moving = cmd is not None
        self._frames += 1
        if self._frames % 5 == 0 or keys:
            self._draw(now)

    def _publish(self, kind: str, cmd) -> None:
        stamp = self.get_clock().now().to_msg()
        if kind in ('twist', 'stop'):
            m = TwistStamped()
            m.header.stamp = stamp
            m.header.frame_id = cmd.frame if cmd is not None else names.BASE_FRAME
            if cmd is not None:
                v = cmd.twist
                m.twist.linear.x, m.twist.linear.y, m.twist.linear.z = (float(x) for x in v[:3])
                m.twist.angular.x, m.twist.angular.y, m.twist.angular.z = (float(x) for x in v[3:])
            self.twist_pub.publish(m)
        if kind in ('psi', 'stop'):
            self.psi_pub.publish(Float64(data=cmd.psi_rate if cmd is not None else 0.0))
        if kind == 'joint':
            m = JointState()
            m.header.stamp = stamp
            m.name = [names.JOINT_NAMES[cmd.joint]]
            m.velocity = [float(cmd.joint_velocity)]
            self.jog_pub.publish(m)

    def _draw(self, now: float) -> None:
        s = self._status
        if s is None:
            servo = 'servo: no status'
        else:
            psi = f'{math.degrees(s.arm_angle):.1f} deg' if math.isfinite(s.arm_angle) else '-'
            servo = (f'servo: {SERVO_CODES.get(s.code, s.code)} (cond {s.condition_number:.1f}, arm angle {psi}, '
                     f'scale {s.velocity_scale:.2f})')
        sys.stdout.write('\r\x1b[K' + servo + ' | ' + self.jog.describe(now))
        sys.stdout.flush()

    def destroy_node(self) -> None:
        """Stop (a zero twist), restore the terminal, destroy the node."""
        self._stop.set()
        self._reader.join(timeout=1.0)
        if self._was_moving:
            self._publish('stop', None)
        termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
        sys.stdout.write(FOCUS_OFF + '\n')
        sys.stdout.flush()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the keyboard teleop until Ctrl-C."""
    return run_node(KeyTeleop, args, schema=SCHEMA)


if __name__ == '__main__':
    sys.exit(main())
