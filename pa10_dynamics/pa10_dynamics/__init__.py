"""pa10_dynamics: equations of motion, trajectories and computed-torque control of the PA10.

Rule: every module directly in this package is ROS-free (numpy, pinocchio, ruckig; no ``rclpy``
import); the ROS layer lives in :mod:`pa10_dynamics.nodes` and only converts messages, declares
parameters and calls the core.

* :mod:`pa10_dynamics.dynamics`: :class:`Dynamics` with :class:`ThesisDynamics` (the thesis's Lagrange
  model: B from COM Jacobians, Christoffel C from exact ∂B/∂q, g) and :class:`PinocchioDynamics`
  (RNEA, CRBA, Coriolis matrix, gravity, ABA); :func:`load_dynamics` by implementation and parameter set.
* :mod:`pa10_dynamics.trajectories`: ruckig point-to-point moves within the model's limits, the
  thesis's trapezoidal profile and the E4 test profile.
* :mod:`pa10_dynamics.control`: computed torque, PD + gravity, gravity compensation, reference
  interpolation and blending, and :class:`ComputedTorqueController` (the node's logic, safe hold).
* :mod:`pa10_dynamics.simulation`: RK4 integration, passive swings, offline closed-loop tracking.
"""

from pa10_dynamics.control import (
    ComputedTorqueController,
    ControlLaw,
    Gains,
    Reference,
    Status,
    computed_torque,
    gravity_compensation,
    pd_gravity,
)
from pa10_dynamics.dynamics import Dynamics, PinocchioDynamics, ThesisDynamics, load_dynamics
from pa10_dynamics.trajectories import JointTrajectory, e4_profile, point_to_point, trapezoid

__all__ = [
    'ComputedTorqueController', 'ControlLaw', 'Dynamics', 'Gains', 'JointTrajectory', 'PinocchioDynamics',
    'Reference', 'Status', 'ThesisDynamics', 'computed_torque', 'e4_profile', 'gravity_compensation',
    'load_dynamics', 'pd_gravity', 'point_to_point', 'trapezoid',
]
