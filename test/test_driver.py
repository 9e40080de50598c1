"""The ``driver`` executable (sim backend) over real DDS, started as ``ros2 run`` would.

Mode switching, each command type moving the simulated arm, limit clamping, stale-stream hold, e-stop
latch and reset, invalid input refused with the counter rising and the node alive, joint_states rate,
robot_description for a late transient-local subscriber, and the parameter surface (in-process).
"""

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pa10_kinematics import load_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import sec_to_duration
from pa10_msgs_py.msg import DriverState
from pa10_msgs_py.srv import SetMode
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration

MODEL = load_model()
READY = MODEL.ready_pose
WAIT = 30.0  # [s] bound of every wait (the CI machine is shared)


class Driver:
    """A driver process, collectors, service clients and streaming command publishers."""

    def __init__(self, ros: RosHarness, **params) -> None:
        self.ros = ros
        self.states = ros.collect(names.DRIVER_STATE, DriverState, keep=20)
        self.joints = ros.collect(names.JOINT_STATES, JointState, keep=50)
        self.proc = ros.run('pa10_driver', 'driver', parameters={'driver_state_rate': 20.0, **params})
        self.clients = {n: ros.client(Trigger, n) for n in (names.ENABLE, names.DISABLE, names.ESTOP, names.RESET)}
        self.set_mode_client = ros.client(SetMode, names.SET_MODE)
        self.pubs = {t: ros.publisher(t, JointState, names.COMMAND_PUB_QOS)
                     for t in (names.COMMAND_POSITION, names.COMMAND_VELOCITY, names.COMMAND_EFFORT)}
        self.traj_pub = ros.publisher(names.JOINT_TRAJECTORY, JointTrajectory, names.TRAJECTORY_QOS)
        self.stream: tuple[str, JointState] | None = None
        self.timer = ros.node.create_timer(0.01, self._publish_stream)  # 100 Hz command stream
        self.joints.wait_for_count(5, WAIT)
        self.states.wait_for_count(1, WAIT)
        for pub in [*self.pubs.values(), self.traj_pub]:
            ros.wait_for_subscribers(pub, 1, WAIT)

    def _publish_stream(self) -> None:
        if self.stream is not None:
            self.pubs[self.stream[0]].publish(self.stream[1])

    def q(self) -> np.ndarray:
        return np.array(self.joints.last.position)

    def state(self) -> DriverState:
        return self.states.last

    def trigger(self, name: str) -> Trigger.Response:
        return self.ros.call(self.clients[name], Trigger.Request(), timeout=WAIT)

    def set_mode(self, mode: int) -> SetMode.Response:
        return self.ros.call(self.set_mode_client, SetMode.Request(mode=mode), timeout=WAIT)

    def wait_q(self, pred, what: str) -> None:
        self.joints.wait_for_message(lambda m: pred(np.array(m.position), np.array(m.velocity)), WAIT, what)

    def wait_state(self, pred, what: str) -> DriverState:
        return self.states.wait_for_message(pred, WAIT, what)

    def alive(self) -> None:
        assert self.proc.alive(), self.proc.report()


def js(field: str, values, joints=None) -> JointState:
    msg = JointState(name=list(joints if joints is not None else MODEL.joint_names))
    setattr(msg, field, [float(v) for v in values])
    return msg


def test_position_trajectory_modes_limits_and_wrong_mode():
    with RosHarness() as ros:
        d = Driver(ros)
        # --- mode switching ---
        r = d.set_mode(SetMode.Request.POSITION)
        assert r.success and r.mode == SetMode.Request.POSITION
        d.wait_state(lambda s: s.mode == DriverState.MODE_POSITION, 'mode POSITION')
        # --- wrong mode refused and counted ---
        d.pubs[names.COMMAND_VELOCITY].publish(js('velocity', [0.1] * 7))
        d.wait_state(lambda s: s.commands_wrong_mode >= 1, 'a wrong-mode count')
        # --- position: move S1 by 0.5 rad ---
        target = READY.copy()
        target[0] += 0.5
        d.pubs[names.COMMAND_POSITION].publish(js('position', [target[0]], ['pa10_s1']))
        d.wait_q(lambda q, v: abs(q[0] - target[0]) < 1e-3 and abs(v[0]) < 1e-2, 'S1 at its target')
        assert np.max(np.abs(d.q()[1:] - READY[1:])) < 1e-3
        # --- a target beyond the limit is clamped to the limit minus the margin (default 0.05 rad) ---
        d.pubs[names.COMMAND_POSITION].publish(js('position', [10.0], ['pa10_w1']))
        hi = MODEL.q_max[5] - 0.05
        d.wait_q(lambda q, v: abs(q[5] - hi) < 1e-3, 'W1 at its limit minus the margin')
        d.wait_state(lambda s: s.commands_clamped >= 1, 'the clamped count')
        assert d.q()[5] <= MODEL.q_max[5]
        # --- trajectory: two points on S2 and E1, then hold ---
        assert d.set_mode(SetMode.Request.TRAJECTORY).success
        traj = JointTrajectory(joint_names=['pa10_s2', 'pa10_e1'])
        for t, (a, b) in ((0.5, (READY[1] + 0.1, READY[3] - 0.1)), (1.0, (READY[1] + 0.2, READY[3] - 0.2))):
            traj.points.append(JointTrajectoryPoint(positions=[a, b], time_from_start=sec_to_duration(t)))
        d.wait_state(lambda s: s.mode == DriverState.MODE_TRAJECTORY, 'mode TRAJECTORY')
        d.traj_pub.publish(traj)
        d.wait_state(lambda s: s.trajectory_active, 'trajectory running')
        d.wait_q(lambda q, v: abs(q[1] - READY[1] - 0.2) < 1e-3 and abs(q[3] - READY[3] + 0.2) < 1e-3,
                 'the trajectory end point')
        d.wait_state(lambda s: not s.trajectory_active, 'trajectory done')
        d.alive()


def test_velocity_and_effort_streams_and_timeout_hold():
    with RosHarness() as ros:
        d = Driver(ros, command_timeout=0.1)
        assert d.set_mode(SetMode.Request.VELOCITY).success
        d.wait_state(lambda s: s.mode == DriverState.MODE_VELOCITY, 'mode VELOCITY')
        d.stream = (names.COMMAND_VELOCITY, js('velocity', [0.2], ['pa10_s1']))
        d.wait_q(lambda q, v: abs(v[0] - 0.2) < 0.01, 'S1 at 0.2 rad/s')
        # a velocity beyond the limit is clamped (S3: 2 rad/s)
        d.stream = (names.COMMAND_VELOCITY, js('velocity', [0.2, 50.0], ['pa10_s1', 'pa10_s3']))
        d.wait_state(lambda s: s.commands_clamped >= 1, 'clamped count')
        d.stream = (names.COMMAND_VELOCITY, js('velocity', [0.0, -0.3], ['pa10_s1', 'pa10_s3']))
        d.wait_q(lambda q, v: abs(v[2] + 0.3) < 0.01, 'S3 at -0.3 rad/s')
        # --- stale stream: stop and hold, reported in driver_state ---
        d.stream = None
        s = d.wait_state(lambda s: s.command_timed_out and s.command_timeouts >= 1, 'the timeout')
        assert s.mode == DriverState.MODE_VELOCITY
        d.wait_q(lambda q, v: np.all(np.abs(v) < 1e-3), 'the arm at rest')
        q_hold = d.q()
        d.joints.wait_for_count(50, WAIT)
        assert np.max(np.abs(d.q() - q_hold)) < 1e-3  # holds
        # --- effort: gravity holding torque (the effort of the resting arm) plus 2 N·m on S1 ---
        assert d.set_mode(SetMode.Request.EFFORT).success
        d.wait_state(lambda s: s.mode == DriverState.MODE_EFFORT, 'mode EFFORT')
        tau = np.array(d.joints.last.effort)
        tau[0] += 2.0  # [N·m]; S1's axis is vertical, so this accelerates it
        d.stream = (names.COMMAND_EFFORT, js('effort', tau))
        q0 = d.q()[0]
        d.wait_q(lambda q, v: v[0] > 0.05 and q[0] > q0 + 0.01, 'S1 accelerated by the torque')
        d.stream = None
        d.wait_state(lambda s: s.command_timed_out and s.command_timeouts >= 2, 'the effort timeout')
        d.wait_q(lambda q, v: np.all(np.abs(v) < 1e-3), 'the arm stopped after the effort stream')
        d.alive()


def test_position_and_velocity_commands_servo_the_arm_and_bad_positions_are_refused():
    with RosHarness() as ros:
        d = Driver(ros, velocity_position_tolerance=0.05)
        assert d.set_mode(SetMode.Request.VELOCITY).success
        d.wait_state(lambda s: s.mode == DriverState.MODE_VELOCITY, 'mode VELOCITY')
        q0 = d.q()
        # Zero speed with a position 0.01 rad ahead on S1: the position part alone moves the arm there.
        cmd = js('velocity', np.zeros(7))
        cmd.position = [float(x) for x in q0 + np.array([0.01, 0, 0, 0, 0, 0, 0])]
        d.stream = (names.COMMAND_VELOCITY, cmd)
        d.wait_q(lambda q, v: abs(q[0] - (q0[0] + 0.01)) < 5e-4 and abs(v[0]) < 1e-3, 'S1 servoed to the position')
        assert d.state().commands_clamped == 0
        # A position far from the arm is not followed: the speed only (zero), counted as clamped.
        far = js('velocity', np.zeros(7))
        far.position = [float(x) for x in q0 + 0.5]
        d.stream = (names.COMMAND_VELOCITY, far)
        s = d.wait_state(lambda s: s.commands_clamped >= 5, 'far positions counted')
        assert 'followed as a speed only' in s.last_rejection
        assert abs(d.q()[0] - (q0[0] + 0.01)) < 1e-3  # held where it was, no pull towards q0 + 0.5
        # A non-finite position refuses the command (counted), and the node lives on.
        bad = js('velocity', np.zeros(7))
        bad.position = [math.nan] * 7
        rejected = d.state().commands_rejected
        d.stream = (names.COMMAND_VELOCITY, bad)
        s = d.wait_state(lambda s: s.commands_rejected > rejected, 'NaN position refused')
        assert 'position' in s.last_rejection
        d.stream = None
        d.alive()


def test_estop_latch_reset_and_invalid_input():
    with RosHarness() as ros:
        d = Driver(ros)
        assert d.set_mode(SetMode.Request.VELOCITY).success
        d.stream = (names.COMMAND_VELOCITY, js('velocity', [0.3], ['pa10_s1']))
        d.wait_q(lambda q, v: v[0] > 0.2, 'S1 moving')
        # --- e-stop: stops at once and stays latched ---
        assert d.trigger(names.ESTOP).success
        d.wait_q(lambda q, v: np.all(v == 0.0), 'the arm braked')
        s = d.wait_state(lambda s: s.estop_latched and s.brakes_engaged and not s.enabled, 'the e-stop latch')
        rejected = s.commands_rejected
        d.wait_state(lambda s: s.commands_rejected > rejected + 3, 'commands refused while latched')
        assert not d.set_mode(SetMode.Request.POSITION).success
        r = d.trigger(names.ENABLE)
        assert not r.success and 'e-stop' in r.message
        q_stop = d.q()
        d.joints.wait_for_count(50, WAIT)
        np.testing.assert_array_equal(d.q(), q_stop)
        # --- reset, enable: moves again ---
        assert d.trigger(names.RESET).success
        d.wait_state(lambda s: not s.estop_latched, 'latch cleared')
        assert d.trigger(names.ENABLE).success
        assert d.set_mode(SetMode.Request.VELOCITY).success
        d.wait_q(lambda q, v: v[0] > 0.2, 'S1 moving after reset')
        d.stream = None
        # --- invalid input: refused, counted, node alive ---
        before = d.wait_state(lambda s: True, 'a state').commands_rejected
        bad = [js('velocity', [math.nan], ['pa10_s1']), js('velocity', [math.inf] * 7),
               js('velocity', [0.1, 0.2], ['pa10_s1']), js('velocity', [0.1], ['elbow']),
               JointState(velocity=[0.1] * 3)]
        # COMMAND_QOS keeps only the newest command: send one, wait for it to be counted, then the next
        traj = JointTrajectory(joint_names=['pa10_s1', 'nope'],
                               points=[JointTrajectoryPoint(positions=[0.0, 0.0])])
        sends = [(d.pubs[names.COMMAND_VELOCITY], m) for m in bad]
        sends += [(d.pubs[names.COMMAND_POSITION], js('position', [math.nan] * 7)), (d.traj_pub, traj)]
        for k, (pub, m) in enumerate(sends):
            pub.publish(m)
            s = d.wait_state(lambda s, k=k: s.commands_rejected >= before + k + 1, f'bad command {k} counted')
        assert s.last_rejection
        n = len(d.joints.snapshot())
        d.joints.wait_for(lambda msgs: len(msgs) >= min(n + 20, 50), WAIT, 'joint_states still flowing')
        d.alive()
        assert d.trigger(names.DISABLE).success
        d.wait_state(lambda s: s.brakes_engaged and not s.enabled, 'disabled')


def test_joint_states_rate_names_and_late_robot_description():
    rate = 200.0  # [Hz]
    with RosHarness() as ros:
        # one lean subscriber in this process (no other traffic), so the count measures the driver
        states = ros.collect(names.JOINT_STATES, JointState)
        # SCHED_FIFO for the loop thread where permitted (the CI machine is shared; refused = normal)
        proc = ros.run('pa10_driver', 'driver', parameters={'state_rate': rate, 'realtime_priority': 50})
        msg = states.wait_for_count(10, WAIT)[-1]
        assert list(msg.name) == list(MODEL.joint_names)
        assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 7
        assert msg.header.stamp.sec > 0
        np.testing.assert_allclose(msg.position, READY, atol=1e-3)
        # rate: messages over a 2 s window of their stamps
        n0 = len(states.snapshot())
        t0 = time.monotonic()
        states.wait_for(lambda m: time.monotonic() - t0 >= 2.0, WAIT, 'two seconds of joint_states')
        got = states.snapshot()[n0:]
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in got]
        measured = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        assert abs(measured - rate) <= 0.1 * rate, f'joint_states at {measured:.1f} Hz, set {rate} Hz'
        # /diagnostics at ~1 Hz with the servo-loop figures
        diag = ros.collect(names.DIAGNOSTICS, DiagnosticArray)
        d_msg = diag.wait_for_message(lambda m: any(st.name == 'pa10_driver: arm' for st in m.status), WAIT)
        keys = {kv.key for kv in d_msg.status[0].values}
        assert {'missed_cycles', 'period_p99_ms', 'commands_rejected'} <= keys
        # a late transient-local subscriber still gets the URDF
        desc = ros.collect(names.ROBOT_DESCRIPTION, String, qos=names.LATCHED_QOS)
        text = desc.wait_for_count(1, WAIT)[0].data
        assert '<robot' in text and 'pa10_flange' in text
        assert proc.alive(), proc.report()


def test_parameter_surface_in_process():
    from pa10_driver.nodes.driver import SCHEMA, DriverNode

    with RosHarness() as ros:
        node = ros.add_node(DriverNode(context=ros.context))
        for p in SCHEMA:
            assert node.has_parameter(p.name)
            value = node.get_parameter(p.name).value
            default = list(p.default) if isinstance(p.default, (list, tuple)) else p.default
            assert (list(value) if hasattr(value, '__len__') and not isinstance(value, str) else value) == default
            desc = node.describe_parameter(p.name)
            assert desc.read_only == p.read_only and p.description in desc.description
        client = ros.client(SetParameters, '/pa10_driver/set_parameters')

        def set_(name, value):
            v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
            res = ros.call(client, SetParameters.Request(parameters=[Parameter(name=name, value=v)]), WAIT)
            return res.results[0]

        assert set_('command_timeout', 0.25).successful
        assert node.get_parameter('command_timeout').value == 0.25
        ros.wait_until(lambda: node.loop.status().controller.config.command_timeout == 0.25, WAIT,
                       'the live change applied')
        assert not set_('command_timeout', 100.0).successful  # out of range
        assert not set_('cycle_period', 0.001).successful  # read-only
        assert node.loop.running
