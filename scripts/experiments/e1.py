"""E1: inverse kinematics along a circle, played on the arm through the position interface (thesis 4.1).

The circle lies in the plane x = 0.60 m, centre c = (0.60, 0, 0.60) m, radius 0.200 m, one
counter-clockwise turn (seen from +x) from c + (0, 0.2, 0), flange orientation "forward", global
configuration (+, +, +). Every 10 ms sample goes through the ``ik_service`` at a fixed arm angle
(seeded by the previous solution, so the joint trajectory is continuous); the arm moves to the first
solution with a jerk-limited ``joint_trajectory`` and then follows the samples streamed on
``command/position``, stamped with their times, as the thesis did. The measured flange is the FK
of the driver's ``joint_states``.

Figures per arm angle: FK(IK) error against the circle (the method's own error, at round-off), the
measured flange's path error (its distance from the circle) and orientation error, the largest
joint step between samples against what the joint's speed limit allows in one sample, and the
driver's missed cycles. See ``docs/experiments.md``.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
from sensor_msgs.msg import JointState

from experiments import figures, metrics
from experiments.result import Check, Figure, Result, Table
from experiments.suite import Suite, stamp_of
from pa10_kinematics import frames
from pa10_kinematics.ik import wrap_to_limits
from pa10_kinematics.paths import FORWARD_ROTATION, WORKSPACE_CENTRE, circle_yz
from pa10_msgs_py import names
from pa10_msgs_py.conversions import matrix_to_pose
from pa10_msgs_py.srv import SetMode, SolveIK

TITLE = 'E1: inverse kinematics along a circle (thesis 4.1, first part)'
#: The measured flange stays within this distance of the circle [mm].
PATH_TARGET_MM = 1.0
#: FK(IK) reproduces the circle to round-off [mm].
IK_TARGET_MM = 1e-6


@dataclasses.dataclass(frozen=True)
class Params:
    """E1's parameters (the thesis's values by default).

    Attributes:
        arm_angles_deg: Arm angles to run at [deg].
        radius: Circle radius [m] (0.100 is the optional "diameter 200 mm" run).
        period: Time for one turn [s] (longer on a real arm: slower).
        sample: Sample time of the IK stream [s].
        tail: Recording after the last sample [s].
    """

    arm_angles_deg: tuple[float, ...] = (0.0, 30.0, 60.0, 90.0)
    radius: float = 0.200
    period: float = 10.0
    sample: float = 0.010
    tail: float = 1.0


SHORT = Params(arm_angles_deg=(30.0,))
#: The nodes E1 needs besides the driver.
NODES = (('pa10_kinematics', 'ik_service', {}),)


def slowed(p: Params, scale: float) -> Params:
    """E1 at ``scale`` of its speed (the same circle, a longer period)."""
    return dataclasses.replace(p, period=p.period / scale)


def ik_samples(suite: Suite, T: np.ndarray, psi: float, in_flight: int = 8) -> np.ndarray:
    """Joint angles ``(N, 7)`` of the poses ``T`` ``(N, 4, 4)`` from the ``solve_ik`` service at ``psi``.

    The requests are pipelined, ``in_flight`` at a time (fewer than the 10 requests a service's queue
    keeps), each seeded with the measured state; the answers are then put on their 2π representatives
    nearest the previous sample (``wrap_to_limits``), which makes the trajectory continuous as a
    sequentially seeded IK would.
    """
    client = suite.ros.client(SolveIK, names.SOLVE_IK)
    seed = [float(x) for x in suite.q()]
    requests = [SolveIK.Request(target=matrix_to_pose(pose), arm_angle=psi, arm_angle_mode=SolveIK.Request.FIXED,
                                configuration=0, seed=seed) for pose in T]
    suite.ros.call(client, requests[0], 30.0, attempts=6)  # answered once: the response path is matched
    answers = []
    for start in range(0, len(requests), in_flight):
        futures = [client.call_async(r) for r in requests[start:start + in_flight]]
        suite.ros.wait_until(lambda f=futures: all(x.done() for x in f), 30.0, 'solve_ik answers')
        answers += [f.result() for f in futures]
    q = np.empty((len(T), 7))
    previous = np.asarray(seed)
    for k, res in enumerate(answers):
        if not res.success:
            raise RuntimeError(f'solve_ik failed at sample {k} (psi = {math.degrees(psi):g} deg): {res.message}')
        q[k] = previous = wrap_to_limits(res.positions, previous, suite.model)
    return q


def play(suite: Suite, t: np.ndarray, q: np.ndarray, tail: float) -> tuple[np.ndarray, np.ndarray]:
    """Stream ``q`` on ``command/position`` at the times ``t``; return the measured ``(t − t0, q)``."""
    suite.move_to(q[0])
    suite.set_mode(SetMode.Request.POSITION)
    pub = suite.ros.publisher(names.COMMAND_POSITION, JointState, names.COMMAND_PUB_QOS)
    joint_names = list(suite.model.joint_names)

    def sample(k: int, t_k: float) -> JointState | None:
        if k >= len(t):
            return None
        msg = JointState(name=joint_names, position=q[k].tolist())
        msg.header.stamp = stamp_of(t_k)
        return msg

    t0 = suite.stream(pub, sample, float(t[1] - t[0]))
    suite.wait_for_stamp(t0 + t[-1] + tail)
    ts, qs, _ = suite.joint_samples(t0)
    keep = ts <= t0 + t[-1] + tail
    return ts[keep] - t0, qs[keep]


def run(suite: Suite, p: Params, out: pathlib.Path) -> Result:
    """Run E1 on ``suite`` and write its figures into ``out``."""
    model = suite.model
    centre, normal = np.asarray(WORKSPACE_CENTRE), np.array([1.0, 0.0, 0.0])
    t, T = circle_yz(WORKSPACE_CENTRE, p.radius, p.period, p.sample)
    result = Result('e1', TITLE, params=dataclasses.asdict(p))
    rows, curves, series = [], [], []
    n = len(p.arm_angles_deg)
    for i, psi_deg in enumerate(p.arm_angles_deg):
        psi = math.radians(psi_deg)
        suite.progress(i / n, f'IK samples at ψ = {psi_deg:g}°')
        q_ik = ik_samples(suite, T, psi)
        missed0, _ = suite.missed_cycles()
        suite.progress((i + 0.2) / n, f'circle at ψ = {psi_deg:g}°')
        ts, qs = play(suite, t, q_ik, p.tail)
        missed1, run_max = suite.missed_cycles()
        F_ik, F = frames(q_ik, model)[:, 8], frames(qs, model)[:, 8]
        ik_err = np.linalg.norm(F_ik[:, :3, 3] - T[:, :3, 3], axis=1) * 1e3
        path = metrics.distance_to_circle(F[:, :3, 3], centre, p.radius, normal) * 1e3
        rot = np.degrees(metrics.rotation_angle(F[:, :3, :3], FORWARD_ROTATION))
        step = np.max(np.abs(np.diff(q_ik, axis=0)) / (np.asarray(model.velocity_limits) * p.sample))
        label = f'ψ = {psi_deg:g}°'
        result.checks += [Check(f'FK(IK) error max, {label}', float(ik_err.max()), IK_TARGET_MM, 'mm'),
                          Check(f'measured path error max, {label}', float(path.max()), PATH_TARGET_MM, 'mm'),
                          Check(f'largest joint step / speed limit, {label}', float(step), 1.0),
                          Check(f'driver: longest run of missed cycles, {label}', float(run_max), 2)]
        rows.append((psi_deg, float(ik_err.max()), float(path.max()), metrics.rms(path), float(rot.max()),
                     float(np.max(np.abs(np.diff(q_ik, axis=0)))), missed1 - missed0))
        curves.append((label, F[:, :3, 3], figures.arm_angle_colour(i)))
        series.append((label, ts, path, figures.arm_angle_colour(i)))
        result.data[f'psi_{psi_deg:g}'] = {'path_max_mm': float(path.max()), 'path_rms_mm': metrics.rms(path),
                                           'orientation_max_deg': float(rot.max()), 'ik_max_mm': float(ik_err.max())}
        if i == 0:
            figures.joints_against_limits(out / 'e1_joints.png', f'E1 joint angles at {label}', t, q_ik,
                                          np.asarray(model.q_min), np.asarray(model.q_max), model.joint_names)
    figures.path_3d(out / 'e1_paths.png', 'E1: the circle and the measured flange', T[:, :3, 3], curves)
    figures.over_time(out / 'e1_path_error.png', 'E1: distance of the measured flange from the circle',
                      'path error [mm]', series, target=PATH_TARGET_MM, target_label='1 mm target')
    result.tables.append(Table('E1 per arm angle', ('ψ [deg]', 'FK(IK) max [mm]', 'path max [mm]', 'path RMS [mm]',
                                                    'orientation max [deg]', 'largest joint step [rad]',
                                                    'missed cycles'), rows))
    result.figures += [Figure('e1_paths.png', 'E1: desired circle against the measured flange, per arm angle'),
                       Figure('e1_path_error.png', 'E1: path error over time (distance from the circle)'),
                       Figure('e1_joints.png', 'E1: joint angles along the circle against their limits')]
    result.summary = (f'{len(p.arm_angles_deg)} arm angle(s): one turn of the r = {p.radius * 1e3:.0f} mm circle in '
                      f'{p.period:g} s, a {p.sample * 1e3:.0f} ms IK sample stream through ik_service and the '
                      'driver\'s position interface; the measured flange stays on the circle.')
    return result
