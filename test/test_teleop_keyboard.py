"""key_teleop in a real pseudo-terminal: typing as a person does, reading the screen (pexpect + pyte)."""

import threading
import time

import numpy as np
import pexpect
import pyte
import pytest
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import JointState

from pa10_kinematics import fk, load_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import time_to_sec
from pa10_msgs_py.msg import ServoStatus
from pa10_msgs_py.testing import RosHarness, executable_path

pytestmark = pytest.mark.integration
M = load_model()
Q0 = [0.0, 0.6, 0.3, 1.4, -0.4, 0.9, 0.2]
REPEAT = 1.0 / 30.0  # a terminal's key repeat interval [s]
REPEAT_DELAY = 0.4  # and its delay before the first repeat [s]


class Terminal:
    """The program on a pty, its output fed into a VT100 screen."""

    def __init__(self, argv, env):
        self.screen = pyte.Screen(140, 30)
        self.stream = pyte.ByteStream(self.screen)
        self.child = pexpect.spawn(argv[0], argv[1:], env=env, dimensions=(30, 140))
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    def _pump(self):
        while not self._stop.is_set():
            try:
                data = self.child.read_nonblocking(4096, timeout=0.05)
            except pexpect.TIMEOUT:
                continue
            except (pexpect.EOF, OSError):
                return
            with self._lock:
                self.stream.feed(data)

    def text(self):
        with self._lock:
            return '\n'.join(self.screen.display)

    def send(self, s):
        self.child.send(s)

    def hold(self, key, seconds):
        """Press and hold: one key, the repeat delay, then repeats; return the time of the last one."""
        self.send(key)
        time.sleep(REPEAT_DELAY)  # the human holds the key: real time, not a wait for a condition
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.send(key)
            time.sleep(REPEAT)
        return time.monotonic()

    def close(self):
        self._stop.set()
        self._thread.join(1.0)


def test_keyboard_jogs_the_flange_while_a_key_repeats_and_stops_on_release_or_focus_loss():
    with RosHarness() as ros:
        ros.run('pa10_driver', 'driver', parameters={'initial_positions': Q0})
        ros.run('pa10_kinematics', 'servo')
        js = ros.collect(names.JOINT_STATES, JointState, keep=20)
        status = ros.collect(names.SERVO_STATUS, ServoStatus, keep=20)
        twists = ros.collect(names.SERVO_TWIST, TwistStamped)
        js.wait_for_count(1, 60.0)
        status.wait_for(lambda m: bool(m) and m[-1].code == ServoStatus.IDLE, 60.0, 'servo IDLE')
        term = Terminal([executable_path('pa10_teleop', 'key_teleop')], ros.child_env())
        try:
            ros.wait_until(lambda: 'servo: IDLE' in term.text(), 30.0, 'the servo status line on screen')
            assert 'w/s: +x/-x' in term.text()
            ros.wait_for_publishers(names.SERVO_TWIST, 1, 10.0)
            clock = ros.node.get_clock()
            x0 = fk(np.array(js.last.position), M)[0, 3]
            term.hold('w', 1.5)
            t_release = clock.now().nanoseconds * 1e-9
            ros.wait_until(lambda: any(m.twist.linear.x == 0.0 and time_to_sec(m.header.stamp) > t_release - 0.5
                                       for m in twists.snapshot()), 10.0, 'a zero twist after the release')
            moving = [m for m in twists.snapshot() if m.twist.linear.x > 0]
            assert len(moving) > 20 and all(m.header.frame_id == names.BASE_FRAME for m in moving)
            # the deadman: nothing moves later than the repeat timeout (0.15 s) after the last repeat
            assert time_to_sec(moving[-1].header.stamp) <= t_release + 0.15 + 0.1
            ros.wait_until(lambda: fk(np.array(js.last.position), M)[0, 3] - x0 > 0.02, 10.0, 'flange +20 mm x')
            # focus loss while a key repeats stops at once
            twists.clear()
            stop = threading.Event()

            def repeat_a():
                term.send('a')
                time.sleep(REPEAT_DELAY)
                while not stop.is_set():
                    term.send('a')
                    time.sleep(REPEAT)
            th = threading.Thread(target=repeat_a, daemon=True)
            th.start()
            twists.wait_for(lambda m: sum(1 for x in m if x.twist.linear.y > 0) > 10, 10.0, 'jogging +y')
            stop.set()
            th.join(2.0)
            t_focus = clock.now().nanoseconds * 1e-9
            term.send('\x1b[O')
            ros.wait_until(lambda: any(m.twist.linear.y == 0.0 and time_to_sec(m.header.stamp) >= t_focus
                                       for m in twists.snapshot()), 10.0, 'a zero twist after the focus loss')
            left = [m for m in twists.snapshot() if m.twist.linear.y > 0]
            assert time_to_sec(left[-1].header.stamp) <= t_focus + 0.1
            # speed scale and frame on screen
            term.send(']')
            term.send('t')
            ros.wait_until(lambda: 'speed x1.10' in term.text() and 'frame flange' in term.text(), 10.0,
                           'speed x1.10 and the flange frame on screen')
            term.send('\x03')  # Ctrl-C
            ros.wait_until(lambda: not term.child.isalive(), 15.0, 'key_teleop to exit on Ctrl-C')
            term.close()
            term.child.close()
            assert term.child.exitstatus == 0, term.text()
        finally:
            term.close()
            if term.child.isalive():
                term.child.terminate(force=True)
