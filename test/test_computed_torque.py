"""Closed loop over DDS: the pa10_driver (sim backend, effort mode) and the computed_torque node as processes.

The node tracks a jerk-limited point-to-point move (ruckig, model limits) that starts at the arm's
initial position; the tracking error is measured at the driver's joint_states stamps against the
same reference.

The issue's target (1e-3 rad, nominal model) is asserted wherever the loop ran as designed. A
stalled process on this shared 2-core machine (we measured 0.1-0.8 s gaps in the driver's own
stream at load 10) makes the simulated arm integrate one torque for that long, which no controller
can undo in time. So the target is asserted on the samples not within ``RECOVERY`` after such a gap
(in the driver's measurement stamps or in the node's commands) or after a command that took longer
than ``MAX_LATENCY`` from measurement to receipt, when there are at least 50, and
always at rest at the goal after the move (where a stall changes nothing). A run that fails after a
stall is repeated once. test_computed_torque_lockstep.py asserts the target on every sample,
independent of the load. Stale-state and
command timeouts are raised so that a stall does not end the scenario (those holds have their own
tests), and the feedback bandwidth is lowered to ``OMEGA`` so that the loop stays stable with the
tens of milliseconds of delay a loaded machine adds (with the nominal model the feed-forward does the
tracking).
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

TRACKING_TARGET = 1e-3  # [rad], max joint error with the nominal model (issue 5)
MAX_GAP = 0.010  # [s], 5 cycles: a longer gap is a stall
MAX_LATENCY = 0.006  # [s], 3 cycles from measurement to command: later is a stall
OMEGA = 10.0  # [rad/s]: feedback bandwidth; tolerates ~60 ms of loop delay (ω = 30 only ~20 ms)
RECOVERY = 0.6  # [s], 6 time constants of the error dynamics at OMEGA
RATE = 500.0  # [Hz], reference sampling = control rate
SETTLE = 0.8  # [s] after the end of the move: at rest at the goal


def clean_mask(t: np.ndarray, events: np.ndarray, late: np.ndarray = np.zeros(0)) -> np.ndarray:
    """True at times ``t`` not within [gap start, gap end + RECOVERY] of a gap > MAX_GAP in ``events``
    and not within [l, l + RECOVERY] of a late event time ``l``."""
    events = np.sort(events)
    ok = np.ones(t.shape, dtype=bool)
    for i in np.flatnonzero(np.diff(events) > MAX_GAP):
        ok &= ~((t >= events[i]) & (t <= events[i + 1] + RECOVERY))
    for lt in late:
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
    summary = (f'median latency {np.median(latency) * 1e3:.2f} ms, {window.sum()} samples, {clean.mean():.0%} clean, '
               f'max error {err[clean].max() if clean.any() else float("nan"):.3g} rad clean / {err.max():.3g} rad all')
    failures = []
    if np.abs(qw - q[0]).max() < 0.2:
        failures.append('the arm did not move')
    # at rest at the goal a stall changes nothing (the held torque is the gravity torque there)
    settled = t > traj.duration + SETTLE
    if not settled.any() or np.abs(q[settled][-1] - traj.q[-1]).max() > TRACKING_TARGET:
        failures.append('not at the goal after settling')
    if clean.sum() >= 50 and err[clean].max() >= TRACKING_TARGET:
        failures.append(f'max error {err[clean].max():.3g} rad where the loop was healthy')
    return failures, summary + ('' if clean.sum() >= 50 else ' (too few clean samples to judge the motion)')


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
        if '100% clean' in summary:
            break  # no stall: a real failure, do not retry
    print('driver tracking:', report)
    assert not report[-1][1], report
