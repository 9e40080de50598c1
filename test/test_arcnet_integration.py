"""The ``driver`` executable with ``backend:=arcnet`` against the ``arcnet_emulator`` executable, both as
processes (as ``ros2 run`` starts them), over UDP on 127.0.0.1 and real DDS.

The real protocol code runs end to end: the driver moves the emulated arm in velocity mode, and faults
injected through the emulator's control channel -- dropped replies, late replies, a servo alarm, a stuck
axis -- make the driver brake and report in ``driver_state`` (fault, alarm_codes) without crashing; reset
and enable bring it back.
"""

import json
import os
import time

import pytest
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from pa10_driver.arcnet import protocol as p
from pa10_driver.emulator import control_request
from pa10_msgs_py import names
from pa10_msgs_py.msg import DriverState
from pa10_msgs_py.srv import SetMode
from pa10_msgs_py.testing import RosHarness, WaitTimeout

pytestmark = pytest.mark.integration

# The emulator's missed-cycle stop and watchdog are stretched so that a stall of this shared CI machine
# is not mistaken for an injected fault (both rules have their own unit tests); the driver keeps the
# real 2 ms cycle and a 20 ms reply timeout.
EMULATOR = {'port': 0, 'control_port': 0, 'watchdog': 0.5, 'missed_cycles': 100, 'log_level': 'info'}
DRIVER = {'backend': 'arcnet', 'arcnet.reply_timeout': 0.02, 'state_rate': 100.0, 'driver_state_rate': 20.0,
          'command_timeout': 0.5}


class Rig:
    """Emulator + driver processes, the collectors, a streaming velocity command, service clients."""

    def __init__(self, ros: RosHarness) -> None:
        self.ros = ros
        port_file = os.path.join(ros.log_dir, 'emulator_ports.json')
        self.emulator = ros.run('pa10_driver', 'arcnet_emulator', parameters={**EMULATOR, 'port_file': port_file})
        ros.wait_until(lambda: os.path.exists(port_file) or not self.emulator.alive(), 30.0, 'the emulator port file')
        assert self.emulator.alive(), self.emulator.report()
        with open(port_file, encoding='utf-8') as f:
            ports = json.load(f)
        self.control_port = ports['control_port']
        self.states = ros.collect(names.DRIVER_STATE, DriverState, keep=200)
        self.joints = ros.collect(names.JOINT_STATES, JointState, keep=50)
        self.driver = ros.run('pa10_driver', 'driver', parameters={**DRIVER, 'arcnet.udp_port': ports['port']})
        self.pub = ros.publisher(names.COMMAND_VELOCITY, JointState, names.COMMAND_PUB_QOS)
        self.velocity = 0.0
        self.timer = ros.node.create_timer(0.02, self._publish)
        self.set_mode = ros.client(SetMode, names.SET_MODE)
        self.reset_client = ros.client(Trigger, names.RESET)
        self.enable_client = ros.client(Trigger, names.ENABLE)
        self.joints.wait_for_count(5, 40.0)
        self.states.wait_for_count(1, 20.0)

    def _publish(self) -> None:
        self.pub.publish(JointState(name=['pa10_s1'], velocity=[self.velocity]))

    def emu(self, **request):
        answer = control_request(self.control_port, request)
        assert answer['ok'], answer
        return answer

    def alive(self) -> None:
        assert self.driver.alive(), self.driver.report()
        assert self.emulator.alive(), self.emulator.report()

    def recover(self) -> None:
        """reset (alarm clear + start control in the backend), enable, velocity mode, until healthy.

        Retried with a bound: a reset that races the end of an injected fault (the alarm clear itself
        unanswered) leaves the fault latched, and the next attempt clears it.
        """
        self.velocity = 0.0

        def attempt() -> bool:
            before = self.emu(query='status')['stats']
            self.ros.call(self.reset_client, Trigger.Request(), timeout=10.0)
            # The servo loop runs the alarm clear at its next cycle: wait until the controller saw it
            # (A for all 7 axes, then S), so that nothing injected afterwards is cleared by it.
            self.ros.wait_until(lambda: self._cleared_since(before), 20.0, 'the alarm clear reaching the controller')
            if not self.ros.call(self.enable_client, Trigger.Request(), timeout=10.0).success:
                return False
            mode = self.ros.call(self.set_mode, SetMode.Request(mode=SetMode.Request.VELOCITY), timeout=10.0)
            if not mode.success:
                return False
            try:
                self.states.wait_for_message(lambda m: not m.fault and m.enabled and not any(m.alarm_codes)
                                             and m.mode == DriverState.MODE_VELOCITY, 3.0)
            except WaitTimeout:
                return False
            return True

        self.ros.wait_until(attempt, 40.0, 'the driver healthy again after reset + enable + velocity mode')

    def move_until(self, velocity: float, predicate, what: str, timeout: float = 30.0) -> None:
        """Stream ``velocity`` to S1 until ``predicate(joint_states message)`` holds.

        A fault that this loaded machine causes by itself (three 20 ms reply stalls in a row) is
        recovered with reset + enable and the motion resumed, within the same bound; the injected
        faults below are checked separately.
        """
        deadline = time.monotonic() + timeout
        while True:
            self.velocity = velocity
            try:
                self.joints.wait_for_message(predicate, min(3.0, max(0.1, deadline - time.monotonic())), what)
                return
            except WaitTimeout:
                if time.monotonic() > deadline:
                    raise
            self.alive()
            last = self.states.last
            if last is not None and last.fault:
                self.recover()

    def _cleared_since(self, before: dict) -> bool:
        now = self.emu(query='status')['stats']
        return now['a_frames'] >= before['a_frames'] + 7 and now['s_frames'] > before['s_frames']

    def fault(self, what: str, predicate=lambda m: True, resume_velocity: float | None = None) -> DriverState:
        """Wait for a latched fault with the brakes on for which ``predicate`` holds; check both alive.

        With ``resume_velocity``, an unrelated fault that this loaded machine causes by itself (reply
        stalls) is recovered and the motion resumed, within the bound, until the expected one comes.
        """
        deadline = time.monotonic() + 40.0
        while True:
            try:
                msg = self.states.wait_for_message(lambda m: m.fault and m.brakes_engaged, 3.0, what)
            except WaitTimeout:
                if time.monotonic() > deadline:
                    raise
                continue
            self.alive()
            if predicate(msg):
                return msg
            if time.monotonic() > deadline:
                raise AssertionError(f'{what}: got fault {msg.fault_message!r}, alarms {list(msg.alarm_codes)}')
            if resume_velocity is not None:
                self.recover()
                self.velocity = resume_velocity

    def brakes_commanded(self) -> bool:
        words = self.emu(query='status')['command_words']
        return all(w & p.SERVO_CMD_BRAKE for w in words)

    def position(self) -> float:
        return self.joints.last.position[0]


def test_driver_moves_the_emulated_arm_and_brakes_on_missed_and_late_replies():
    with RosHarness() as ros:
        rig = Rig(ros)
        rig.recover()  # a start-up stall of this machine may have faulted it already: start clean
        q0 = rig.position()
        rig.move_until(0.25, lambda m: m.position[0] > q0 + 0.05, 'S1 moving in velocity mode')
        # Stopped, joint_states shows the controller's own angle (as decoded from the replies).
        rig.velocity = 0.0
        ros.wait_until(lambda: abs(rig.emu(query='status')['velocity'][0]) < 1e-3, 20.0, 'S1 stopped')
        truth = rig.emu(query='status')
        assert truth['state'] == 'CONTROL'
        rig.joints.wait_for_message(lambda m: abs(m.position[0] - truth['position'][0]) < 1e-3, 20.0,
                                    'joint_states equal to the controller angle')

        # Dropped replies (controller off / cable cut for 50 cycles): fault, brakes, no crash.
        rig.emu(fault='drop', n=50)
        msg = rig.fault('a fault for dropped replies', lambda m: 'missed' in m.fault_message
                        or 'consecutive' in m.fault_message)
        assert msg.backend == 'arcnet'
        ros.wait_until(rig.brakes_commanded, 10.0, 'brakes-on commands reaching the controller')
        rig.recover()
        q1 = rig.position()
        rig.move_until(-0.25, lambda m: m.position[0] < q1 - 0.03, 'moving again after reset')

        # Late replies (60 ms, beyond the 20 ms reply timeout): counted missed, then a fault.
        rig.emu(fault='delay', seconds=0.06, n=40)
        rig.fault('a fault for late replies', lambda m: 'consecutive' in m.fault_message or 'missed' in m.fault_message)
        assert any('delayed' in t for t in rig.emu(query='status')['events'])
        ros.wait_until(rig.brakes_commanded, 10.0, 'brakes-on commands after late replies')
        rig.alive()


def test_driver_reports_alarm_codes_and_a_stuck_axis():
    with RosHarness() as ros:
        rig = Rig(ros)
        rig.recover()

        # A servo alarm on E1 (slot 3): position limit exceeded.
        rig.emu(fault='servo_alarm', axis=3, code=p.ALARM_POSITION_LIMIT)
        msg = rig.fault('the E1 alarm in driver_state', lambda m: len(m.alarm_codes) == 7 and m.alarm_codes[3] == 8)
        assert list(msg.alarm_codes) == [0, 0, 0, 8, 0, 0, 0]
        ros.wait_until(rig.brakes_commanded, 10.0, 'brakes-on commands after the alarm')
        rig.recover()  # alarm clear for every axis, restart control
        assert rig.emu(query='status')['alarms'] == [0] * 7

        # A stuck S1: commanded to move, it does not; the controller raises its speed-deviation alarm.
        rig.emu(fault='stuck', axis=0, on=True)
        rig.velocity = 0.5
        msg = rig.fault('the speed-deviation alarm of the stuck axis', lambda m: m.alarm_codes[0] == 6,
                        resume_velocity=0.5)
        assert 'speed-deviation' in msg.fault_message or msg.alarm_codes[0] == p.ALARM_SPEED_DEVIATION
        ros.wait_until(rig.brakes_commanded, 10.0, 'brakes-on commands after the stuck axis')
        rig.alive()
