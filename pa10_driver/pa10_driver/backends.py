"""Backend factory: ``make_backend(name, model, params)`` for the driver's ``backend`` parameter.

The ``sim`` branch lives here; the ``arcnet`` branch is added by the ARCNET part of issue 4.
No rclpy (core module).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pa10_driver.backend import Backend, BackendError

#: Backend names the driver accepts.
BACKEND_NAMES: tuple[str, ...] = ('sim', 'arcnet')


def make_backend(name: str, model, params: Mapping[str, Any]) -> Backend:
    """Create the backend ``name`` for ``model`` from the driver's parameter values.

    Args:
        name: ``'sim'`` or ``'arcnet'``.
        model: The :class:`pa10_kinematics.Pa10Model`.
        params: The driver's parameters (``initial_positions``, ``sim.*``, ``arcnet.*``, ...).

    Raises:
        BackendError: unknown name, or settings the backend refuses.
    """
    if name == 'sim':
        from pa10_driver.sim import SimBackend

        q0 = params.get('initial_positions') or list(model.ready_pose)
        if len(q0) != len(model.joint_names):
            raise BackendError(f'initial_positions: expected {len(model.joint_names)} values, got {len(q0)}')
        friction = params.get('sim.viscous_friction') or [0.0] * len(model.joint_names)
        if len(friction) == 1:
            friction = list(friction) * len(model.joint_names)
        try:
            return SimBackend(
                model,
                np.asarray(q0, dtype=float),
                integration_dt=float(params.get('sim.integration_dt', 0.001)),
                velocity_loop_gain=float(params.get('sim.velocity_loop_gain', 300.0)),
                viscous_friction=np.asarray(friction, dtype=float),
                position_noise_std=float(params.get('sim.position_noise_std', 0.0)),
                velocity_noise_std=float(params.get('sim.velocity_noise_std', 0.0)),
                seed=int(params.get('sim.seed', 0)),
            )
        except ValueError as exc:
            raise BackendError(f'sim backend: {exc}') from exc
    # --- arcnet: added by the ARCNET engineer (ArcnetBackend from pa10_driver.arcnet) ---------
    if name == 'arcnet':
        from pa10_driver.arcnet.backend import ArcnetBackend, ArcnetConfig

        try:
            return ArcnetBackend(model, ArcnetConfig.from_params(params))
        except ValueError as exc:
            raise BackendError(f'arcnet backend: {exc}') from exc
    raise BackendError(f'unknown backend {name!r}; expected one of {list(BACKEND_NAMES)}')
