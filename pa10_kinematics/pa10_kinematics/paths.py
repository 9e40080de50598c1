"""Cartesian reference paths of the thesis experiments (thesis_experiments.md), as pose arrays.

Frames: poses of ``pa10_flange`` in ``pa10_base_link``. Units: m, rad, s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Constant "forward" flange orientation of every experiment: flange z along base +x, flange y along
#: base +y (thesis_experiments.md, common setting).
FORWARD_ROTATION = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
FORWARD_ROTATION.setflags(write=False)
#: Workspace centre c of every experiment [m].
WORKSPACE_CENTRE = (0.60, 0.00, 0.60)
#: The four arm angles every experiment runs at [rad].
EXPERIMENT_ARM_ANGLES = (0.0, math.pi / 6, math.pi / 3, math.pi / 2)


def circle_yz(centre: Sequence[float], radius: float, duration: float, dt: float,
              rotation: np.ndarray = FORWARD_ROTATION, turns: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A circle in the plane x = centre_x, counter-clockwise seen from +x, starting at centre + (0, r, 0).

    Args:
        centre: ``(3,)`` circle centre [m], base frame.
        radius: [m].
        duration: Time for ``turns`` turns [s] (constant angular speed).
        dt: Sample period [s]; samples at ``0, dt, ..., duration`` (both ends included).
        rotation: ``(3, 3)`` constant flange orientation.
        turns: Number of turns.

    Returns:
        ``(t, T)``: ``(N,)`` sample times [s] and ``(N, 4, 4)`` flange poses.
    """
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    phi = 2.0 * math.pi * turns * t / duration
    T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    T[:, :3, :3] = rotation
    T[:, 0, 3] = centre[0]
    T[:, 1, 3] = centre[1] + radius * np.cos(phi)
    T[:, 2, 3] = centre[2] + radius * np.sin(phi)
    return t, T


def e1_circle(radius: float = 0.200, duration: float = 10.0, dt: float = 0.010) -> tuple[np.ndarray, np.ndarray]:
    """The E1 circle (thesis_experiments.md): plane x = 0.60 m, centre c = (0.60, 0, 0.60) m, radius
    0.200 m, one counter-clockwise turn (seen from +x) in 10 s from c + (0, 0.2, 0), sampled every
    10 ms (1001 samples, the last equal to the first), flange orientation :data:`FORWARD_ROTATION`.

    Returns:
        ``(t, T)``: ``(N,)`` times [s] and ``(N, 4, 4)`` flange poses in ``pa10_base_link``.
    """
    return circle_yz(WORKSPACE_CENTRE, radius, duration, dt)


def e1_joint_trajectory(psi: float, radius: float = 0.200, gc: Sequence[int] = (1, 1, 1), model=None,
                        seed: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The E1 circle through the batch IK at a fixed arm angle: the joint trajectory to play.

    Args:
        psi: Arm angle [rad] (the experiment uses :data:`EXPERIMENT_ARM_ANGLES`).
        radius: Circle radius [m] (0.200 binding; 0.100 is the optional "diameter 200 mm" run).
        gc: Global configuration (the experiment uses (+1, +1, +1)).
        model: Robot model; default ``pa10_7c``.
        seed: Joint vector the first sample's representatives are chosen near (default zero).

    Returns:
        ``(t, q)``: ``(N,)`` times [s] and ``(N, 7)`` joint angles [rad], continuous (every 2π
        representative follows the previous sample).

    Raises:
        IKError: ``JOINT_LIMITS`` / ``SINGULAR`` / ``UNREACHABLE`` when some sample has no solution
            (``data['samples']`` lists them and ``data['codes']`` their codes).
    """
    from pa10_kinematics.errors import IKCode, IKError
    from pa10_kinematics.ik_batch import ik_path

    t, T = e1_circle(radius)
    res = ik_path(T, psi, gc, seed=seed, model=model)
    if not res.ok.all():
        bad = np.flatnonzero(~res.ok)
        raise IKError(IKCode(int(res.code[bad[0]])), f'E1 circle at psi = {psi:.6g} rad: {bad.size} of {len(t)} '
                      f'samples have no solution (first at t = {t[bad[0]]:.2f} s)',
                      data={'samples': bad, 'codes': res.code[bad]})
    return t, res.q
