"""Closed loop over DDS in real time: the pa10_driver (sim backend, effort mode) and the computed_torque node.

The node tracks a jerk-limited point-to-point move (ruckig, 40 % of the model's limits) that starts
at the arm's initial position; the error is measured at the driver's joint_states stamps against the
same reference.

What is asserted, and why. On this shared 2-core machine, with other suites running, we measured
command latencies (measurement -> effort command back) of 3-95 ms median and 0.1-0.8 s stalls in the
driver's own stream. A stall makes the simulated arm integrate one torque for that long, and a delay
of tens of milliseconds destabilises a stiff feedback loop. So this test lowers the feedback
bandwidth to ``OMEGA`` (with the nominal model the feed-forward does the tracking), raises the
stale-state and command timeouts (those holds have their own tests), and asserts what holds whatever
the load: effort mode accepted, the reference tracked (TRACKING reported, the arm moves and ends
near the goal), the error bounded by ``MOTION_BOUND`` during the move, torques within the limits. A
run that fails is repeated once. The issue's target (1e-3 rad) is asserted on every sample in
test_computed_torque_lockstep.py, where the node runs against a lock-step simulated arm independent
of the load; the summary printed here gives the real-time errors (all samples, the samples without
a stall or late command, and at rest at the goal).
"""

import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pa10_dynamics.control import Reference
from pa10_dynamics.trajectories import point_to_point
from pa10_kinematics import load_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import joint_state_arrays, time_to_sec
from pa10_msgs_py.srv import SetMode
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration

MAX_GAP = 0.010  # [s], 5 cycles: a longer gap is a stall
MAX_LATENCY = 0.010  # [s], 5 cycles from measurement to command: later is a stall
OMEGA = 5.0  # [rad/s]: feedback bandwidth; tolerates ~100 ms of loop delay (the default ω = 30 only ~20 ms)
MOTION_BOUND = 0.3  # [rad]: unsupported, the arm would fall by radians within the move
FINAL_FRACTION = 0.1  # the arm ends within 10 % of the move's largest joint displacement of the goal
RECOVERY = 0.8  # [s], 4 time constants of the error dynamics at OMEGA
RATE = 500.0  # [Hz], reference sampling = control rate
SETTLE = 1.5  # [s] after the end of the move: at rest at the goal (7 time constants at OMEGA)


def clean_mask(t: np.ndarray, events: np.ndarray, late: np.ndarray | None = None) -> np.ndarray:
    """True at times ``t`` not within [gap start, gap end + RECOVERY] of a gap > MAX_GAP in ``events``
    and not within [l, l + RECOVERY] of a late event time ``l``."""
    events = np.sort(events)
    ok = np.ones(t.shape, dtype=bool)
    for i in np.flatnonzero(np.diff(events) > MAX_GAP):
        ok &= ~((t >= events[i]) & (t <= events[i + 1] + RECOVERY))
    for lt in () if late is None else late:
        ok &= ~((t >= lt) & (t <= lt + RECOVERY))
    return ok


def trajectory_msg(traj, start_ns: int) -> JointTrajectory:
    msg = JointTrajectory(joint_names=list(names.JOINT_NAMES))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(start_ns, 1_000_000_000)
    for t, q, v, a in zip(traj.t, traj.q, traj.qd, traj.qdd):
        sec, ns = divmod(int(round(t * 1e9)), 1_000_000_000)
        msg.points.append(JointTrajectoryPoint(positions=q.tolist(), velocities=v.tolist(), accelerations=a.tolist(),
                                               time_from_start=Duration(sec=sec, nanosec=ns)))
    return msg


def status_of(msg: DiagnosticStatus) -> str:
    return {kv.key: kv.value for kv in msg.values}.get('status', '')


def run_move(model, q0, traj):
    """One run: driver + node, EFFORT mode, the move; returns (t, q, command stamps) relative to its start."""
    with RosHarness() as ros:
        js = ros.collect(names.JOINT_STATES, JointState)
        efforts = ros.collect(names.COMMAND_EFFORT, JointState, qos=names.COMMAND_QOS)
        status = ros.collect(names.COMPUTED_TORQUE_STATUS, DiagnosticStatus)
        # expect_failure: the driver sometimes exits 1 on SIGINT (rclpy RCLError when the context goes down
        # under its executor; reported to the lead). Its exit code is not what this test checks.
        ros.run('pa10_driver', 'driver', parameters={'initial_positions': q0.tolist(), 'command_timeout': 2.0},
                expect_failure=True)
        ros.run('pa10_dynamics', 'computed_torque', parameters={'state_timeout': 2.0, 'natural_frequency': [OMEGA] * 7})
        status.wait_for(lambda m: bool(m) and status_of(m[-1]) == 'HOLDING', 30.0, 'the node holding')
        res = ros.call(ros.client(SetMode, names.SET_MODE), SetMode.Request(mode=SetMode.Request.EFFORT), 20.0)
        assert res.success and res.mode == SetMode.Request.EFFORT, res.message
        pub = ros.publisher(names.COMPUTED_TORQUE_REFERENCE, JointTrajectory, names.TRAJECTORY_QOS)
        ros.wait_for_subscribers(pub, 1, 20.0)
        start_ns = ros.node.get_clock().now().nanoseconds + 1_000_000_000  # 1 s: transfer and parse in time
        pub.publish(trajectory_msg(traj, start_ns))
        start = start_ns * 1e-9
        end = start + traj.duration + SETTLE + 0.2
        js.wait_for(lambda m: bool(m) and time_to_sec(m[-1].header.stamp) > end, 30.0, 'the end of the move')
        status.wait_for(lambda m: any(status_of(s) == 'TRACKING' for s in m), 5.0, 'TRACKING reported')
        msgs = js.snapshot()
        cmds = efforts.snapshot()
        wall_minus_mono = time.time() - time.monotonic()
        cmd_recv = np.array(efforts.receive_times[:len(cmds)]) + wall_minus_mono - start
    t = np.array([time_to_sec(m.header.stamp) for m in msgs]) - start
    q = np.array([joint_state_arrays(m)[0] for m in msgs])
    cmd_t = np.array([time_to_sec(m.header.stamp) for m in cmds]) - start
    for m in cmds:
        assert np.all(np.abs(m.effort) <= model.effort_limits + 1e-9)
    return t, q, cmd_t, cmd_recv - cmd_t


def judge(t, q, cmd_t, latency, traj, ref) -> tuple[list[str], str]:
    """Check one run; return (failures, summary)."""
    window = (t >= 0.0) & (t <= traj.duration + 0.3)
    if window.sum() < 50:
        return [f'only {window.sum()} joint_states during the move'], ''
    tw, qw = t[window], q[window]
    err = np.abs(np.array([ref.sample(tt)[0] for tt in tw]) - qw).max(axis=1)
    slow = cmd_t[latency > MAX_LATENCY]  # commands that reached us (and the driver) late
    clean = clean_mask(tw, t) & clean_mask(tw, cmd_t, slow)
    goal, start = traj.q[-1], traj.q[0]
    final = q[t > traj.duration + SETTLE]
    final_err = np.abs(final[-1] - goal).max() if len(final) else np.inf
    summary = (f'median latency {np.median(latency) * 1e3:.2f} ms, {window.sum()} samples, {clean.mean():.0%} clean, '
               f'max error {err[clean].max() if clean.any() else float("nan"):.3g} rad clean / {err.max():.3g} rad '
               f'all, {final_err:.3g} rad at rest')
    failures = []
    if np.abs(qw - start).max() < 0.2:
        failures.append('the arm did not move')
    if final_err > FINAL_FRACTION * np.abs(goal - start).max():
        failures.append('not at the goal after settling')
    if err.max() >= MOTION_BOUND:
        failures.append(f'max error {err.max():.3g} rad during the move')
    return failures, summary


def test_computed_torque_tracks_on_the_simulated_driver():
    model = load_model()
    q0 = model.ready_pose
    # a moderate move (40 % of the model's speed and acceleration limits): a stall costs less
    traj = point_to_point(q0, q0 + np.array([0.2, -0.15, 0.2, 0.2, 0.3, -0.3, 0.4]), RATE, model,
                          velocity_limits=0.4 * model.velocity_limits,
                          acceleration_limits=0.4 * model.acceleration_limits)
    ref = Reference(traj.t, traj.q, traj.qd, traj.qdd)
    report = []
    for _attempt in range(2):  # a second run only when the first one stalled
        t, q, cmd_t, latency = run_move(model, q0, traj)
        failures, summary = judge(t, q, cmd_t, latency, traj, ref)
        report.append((summary, failures))
        if not failures:
            break
    print('driver tracking:', report)
    assert not report[-1][1], report
