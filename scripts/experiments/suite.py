"""The running suite an experiment drives: started here on the simulated arm, or attached to on a lab.

:class:`Suite` wraps a :class:`pa10_msgs_py.testing.RosHarness` (a ROS domain, localhost-only
discovery, bounded waits) with what every experiment needs: the driver's state streams, its mode
and motion services, a move to a joint configuration, and a paced, stamped command stream.

* :meth:`Suite.simulated` starts the nodes as ``ros2 run`` would (driver on the ``sim`` backend, and
  whichever others the session needs), optionally the recorder, and stops them in order at the end.
* :meth:`Suite.attach` joins nodes that are already running on a domain (a lab machine with the
  driver on the ``arcnet`` backend); it starts nothing and stops nothing.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import time
from collections.abc import Callable, Iterator, Mapping, Sequence

import numpy as np
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pa10_kinematics import load_model
from pa10_msgs_py import names
from pa10_msgs_py.conversions import ns_to_time, sec_to_duration
from pa10_msgs_py.msg import DriverState
from pa10_msgs_py.srv import SetMode
from pa10_msgs_py.testing import RosHarness

#: The nodes of a full simulated session, as (package, executable, parameters).
ALL_NODES = (
    ('pa10_driver', 'driver', {'backend': 'sim'}),
    ('pa10_kinematics', 'ik_service', {}),
    ('pa10_kinematics', 'servo', {}),
    ('pa10_dynamics', 'computed_torque', {}),
)
#: A joint is at rest below this speed [rad/s].
REST_SPEED = 1e-3
#: SCHED_FIFO priority of the thread that paces a command stream (where permitted).
STREAM_PRIORITY = 30


class Suite:
    """The nodes of one session and the client side of every experiment (module docstring).

    Attributes:
        ros: The harness (domain, helper node, processes).
        model: The robot model (``pa10_7c``).
        joints: Every ``joint_states`` message (newest 20 000).
        driver: The newest ``driver_state`` messages.
        simulated: The driver runs the simulated arm (the session started it).
        progress: ``progress(fraction, text)``: an experiment reports how far it is (0..1) and what
            it is doing; the runner shows it as a progress bar.
    """

    def __init__(self, ros: RosHarness, simulated: bool) -> None:
        self.ros = ros
        self.model = load_model()
        self.simulated = simulated
        self.progress: Callable[[float, str], None] = lambda fraction, text: None
        self.joints = ros.collect(names.JOINT_STATES, JointState, keep=20000)
        self.driver = ros.collect(names.DRIVER_STATE, DriverState, keep=50)
        self._set_mode = ros.client(SetMode, names.SET_MODE)
        self._trajectory = ros.publisher(names.JOINT_TRAJECTORY, JointTrajectory, names.TRAJECTORY_QOS)

    # --- sessions --------------------------------------------------------------------------------
    @classmethod
    @contextlib.contextmanager
    def simulated_session(cls, nodes: Sequence[tuple[str, str, Mapping]] = ALL_NODES,
                          bag: pathlib.Path | None = None) -> Iterator[Suite]:
        """Start ``nodes`` (and, with ``bag``, the recorder writing there) and yield the suite."""
        with RosHarness() as ros:
            recorder = None
            if bag is not None:
                recorder = ros.run('pa10_msgs_py', 'record', arguments=['-o', str(bag)])
            for pkg, exe, params in nodes:
                ros.run(pkg, exe, parameters=dict(params))
            suite = cls(ros, simulated=True)
            suite.joints.wait_for_count(1, 60.0)
            suite.driver.wait_for_count(1, 60.0)
            if recorder is not None:
                ros.wait_for_publishers(names.JOINT_STATES, 1, 30.0)
            try:
                yield suite
            finally:
                if recorder is not None:
                    recorder.stop()

    @classmethod
    @contextlib.contextmanager
    def attach(cls, domain_id: int) -> Iterator[Suite]:
        """Join the nodes already running on ``domain_id`` (nothing is started or stopped)."""
        with RosHarness(domain_id=domain_id) as ros:
            suite = cls(ros, simulated=False)
            suite.joints.wait_for_count(1, 30.0)
            suite.driver.wait_for_count(1, 30.0)
            yield suite

    # --- the driver ------------------------------------------------------------------------------
    def set_mode(self, mode: int) -> None:
        """Switch the driver to ``mode`` (a ``SetMode.Request`` constant) or raise ``RuntimeError``."""
        res = self.ros.call(self._set_mode, SetMode.Request(mode=mode), 30.0, attempts=5)
        if not res.success:
            raise RuntimeError(f'set_mode({mode}) refused: {res.message}')

    def q(self) -> np.ndarray:
        """The newest measured joint angles ``(7,)`` [rad]."""
        return np.array(self.joints.last.position)

    def wait_at_rest(self, q: np.ndarray | None = None, tol: float = 1e-4, timeout: float = 60.0) -> np.ndarray:
        """Wait until the arm is at rest (at ``q`` within ``tol`` [rad], if given); return its angles."""
        def rest(m: JointState) -> bool:
            at = q is None or float(np.max(np.abs(np.array(m.position) - q))) < tol
            return at and float(np.max(np.abs(m.velocity))) < REST_SPEED

        what = 'the arm at rest' + ('' if q is None else f' at {np.round(q, 4).tolist()}')
        return np.array(self.joints.wait_for_message(rest, timeout, what).position)

    def move_to(self, q: np.ndarray, speed_scale: float = 1.0) -> np.ndarray:
        """Move to ``q`` ``(7,)`` with a jerk-limited ``joint_trajectory``; return the angles reached."""
        self.set_mode(SetMode.Request.TRAJECTORY)
        self.ros.wait_for_subscribers(self._trajectory, 1, 30.0)
        distance = float(np.max(np.abs(np.asarray(q) - self.q()) / np.asarray(self.model.velocity_limits)))
        duration = max(1.0, 4.0 * distance / max(speed_scale, 1e-3))
        traj = JointTrajectory(joint_names=list(self.model.joint_names))
        traj.points = [JointTrajectoryPoint(positions=[float(x) for x in q], time_from_start=sec_to_duration(duration))]
        self._trajectory.publish(traj)
        return self.wait_at_rest(np.asarray(q), tol=1e-4, timeout=duration + 30.0)

    def missed_cycles(self) -> tuple[int, int]:
        """The driver's missed cycles so far and the longest run of them."""
        s = self.driver.last
        return int(s.missed_cycles), int(s.max_consecutive_missed)

    # --- recording -------------------------------------------------------------------------------
    def joint_samples(self, since: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, q, qd)`` of the ``joint_states`` stamped at or after ``since`` [s, wall clock]."""
        msgs = [m for m in self.joints.snapshot() if _stamp(m) >= since]
        t = np.array([_stamp(m) for m in msgs])
        return t, np.array([m.position for m in msgs]), np.array([m.velocity for m in msgs])

    def wait_for_stamp(self, t: float, timeout: float = 30.0) -> None:
        """Wait until a ``joint_states`` message stamped at or after ``t`` [s, wall clock] arrived."""
        self.joints.wait_for_message(lambda m: _stamp(m) >= t, timeout, f'joint_states stamped after {t:.3f}')

    # --- command streams ---------------------------------------------------------------------
    def stream(self, publisher, message: Callable[[int, float], object | None], period: float) -> float:
        """Publish ``message(k, t_k)`` every ``period`` s until it returns ``None``; return ``t_0``.

        ``t_k = t_0 + k · period`` is the wall-clock time [s] the sample is for (stamp it with that);
        the pacing thread runs SCHED_FIFO where permitted, so a loaded machine does not bunch samples.
        """
        self.ros.wait_for_subscribers(publisher, 1, 30.0)
        with _realtime(STREAM_PRIORITY):
            t0 = time.time() + 0.05
            k = 0
            while True:
                t_k = t0 + k * period
                delay = t_k - time.time()
                if delay > 0:
                    time.sleep(delay)  # paces the stream; the samples are stamped with t_k
                msg = message(k, t_k)
                if msg is None:
                    return t0
                publisher.publish(msg)
                k += 1


def stamp_of(t: float):
    """A ``builtin_interfaces/Time`` for wall-clock time ``t`` [s]."""
    return ns_to_time(int(round(t * 1e9)))


def _stamp(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


@contextlib.contextmanager
def _realtime(priority: int) -> Iterator[bool]:
    """Run the calling thread at SCHED_FIFO ``priority`` inside the block, where permitted."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError):
        yield False
        return
    try:
        yield True
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
