"""Scripted operator motions for the simulated Omni (phantom_omni.md 5.7), ROS-free.

Every script is a pure function of time returning the gimbal-centre position in ``omni_base`` [m]
(x toward the operator's right is not assumed: the frames are those of phantom_omni.md 2.1) and a
constant orientation. The simulator samples it; tests and the teleop bridge can sample the same
function to know the expected path exactly.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class CircleScript:
    """``pa10_circle``: a circle in the y-z plane of omni_base, counter-clockwise seen from +x.

    Attributes:
        radius: [m], default 50 mm (maps onto the E1 circle with scale 4).
        period: One turn [s].
        centre: Circle centre in omni_base [m].
    """

    radius: float = 0.050
    period: float = 10.0
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def position(self, t: float) -> np.ndarray:
        """Gimbal-centre position at time ``t`` [s] from the start point ``centre + (0, r, 0)``."""
        a = 2.0 * math.pi * t / self.period
        cx, cy, cz = self.centre
        return np.array([cx, cy + self.radius * math.cos(a), cz + self.radius * math.sin(a)])


@dataclasses.dataclass(frozen=True)
class HoldScript:
    """``hold``: stationary at ``centre``."""

    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def position(self, t: float) -> np.ndarray:  # noqa: ARG002 - same signature as the others
        """Always the centre."""
        return np.array(self.centre, dtype=float)


SCRIPTS = {'pa10_circle': CircleScript, 'hold': HoldScript}


def make_script(name: str, **kwargs):
    """Return the script called ``name`` (``pa10_circle`` or ``hold``).

    Raises:
        ValueError: unknown name (the message lists the known ones).
    """
    if name not in SCRIPTS:
        raise ValueError(f'unknown script {name!r}; known: {sorted(SCRIPTS)}')
    return SCRIPTS[name](**kwargs)
