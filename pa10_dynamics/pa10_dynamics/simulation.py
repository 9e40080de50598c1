"""Offline simulation of the arm: RK4 integration of the forward dynamics, passive swings, tracking.

For checks and experiments (energy conservation, controller tracking without ROS). The plant is any
:class:`pa10_dynamics.dynamics.Dynamics` (use :class:`PinocchioDynamics`: ABA is fast). Units: rad,
rad/s, N·m, s, J. No rclpy here (core module).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from pa10_dynamics.control import ComputedTorqueController, Reference
from pa10_dynamics.dynamics import Dynamics, check_vector
from pa10_dynamics.trajectories import JointTrajectory
from pa10_kinematics.errors import InputError
from pa10_kinematics.model import N_JOINTS


def rk4_step(plant: Dynamics, q: np.ndarray, qd: np.ndarray, tau: np.ndarray,
             dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of ``q̈ = FD(q, q̇, τ)`` with ``τ`` held constant over ``dt`` [s]."""
    fd = plant._forward_dynamics
    k1v = fd(q, qd, tau)
    k1q = qd
    k2q = qd + 0.5 * dt * k1v
    k2v = fd(q + 0.5 * dt * k1q, k2q, tau)
    k3q = qd + 0.5 * dt * k2v
    k3v = fd(q + 0.5 * dt * k2q, k3q, tau)
    k4q = qd + dt * k3v
    k4v = fd(q + dt * k3q, k4q, tau)
    q_next = q + dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
    qd_next = qd + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q_next, qd_next


@dataclasses.dataclass(frozen=True)
class SwingResult:
    """A torque-free simulation.

    Attributes:
        t: ``(N,)`` times [s]; q, qd: ``(N, 7)`` states; energy: ``(N,)`` total energy [J].
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    energy: np.ndarray

    @property
    def drift(self) -> float:
        """Largest ``|E(t) − E(0)|`` over the run [J]."""
        return float(np.max(np.abs(self.energy - self.energy[0])))


def passive_swing(plant: Dynamics, q0: object, qd0: object = None, duration: float = 5.0,
                  dt: float = 1e-3) -> SwingResult:
    """Integrate the torque-free arm (no joint limits, no friction) with RK4 and record its energy.

    Args:
        plant: The equations of motion.
        q0, qd0: ``(7,)`` initial state [rad, rad/s] (default at rest).
        duration: Simulated time [s]. dt: RK4 step [s].

    Raises:
        InputError: bad state, duration or step.
    """
    q = check_vector(q0, 'q0').copy()
    qd = np.zeros(N_JOINTS) if qd0 is None else check_vector(qd0, 'qd0').copy()
    if not (math.isfinite(duration) and duration > 0 and math.isfinite(dt) and 0 < dt <= duration):
        raise InputError(f'need 0 < dt <= duration, got dt={dt!r}, duration={duration!r}')
    n = int(round(duration / dt))
    zero = np.zeros(N_JOINTS)
    qs = np.empty((n + 1, N_JOINTS))
    qds = np.empty_like(qs)
    qs[0], qds[0] = q, qd
    for k in range(n):
        q, qd = rk4_step(plant, q, qd, zero, dt)
        qs[k + 1], qds[k + 1] = q, qd
    energy = np.array([plant.total_energy(a, b) for a, b in zip(qs, qds)])
    return SwingResult(np.arange(n + 1) * dt, qs, qds, energy)


@dataclasses.dataclass(frozen=True)
class TrackingResult:
    """A closed-loop run.

    Attributes:
        t: ``(N,)`` control-cycle times [s]; q, qd: ``(N, 7)`` plant state at those times;
        q_ref: ``(N, 7)`` the trajectory's position at those times; tau: ``(N, 7)`` commanded torques.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    tau: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """``(N, 7)`` tracking error ``q_ref − q`` [rad]."""
        return self.q_ref - self.q

    def max_error(self) -> np.ndarray:
        """``(7,)`` largest absolute error per joint [rad]."""
        return np.max(np.abs(self.error), axis=0)

    def rms_error(self) -> np.ndarray:
        """``(7,)`` RMS error per joint [rad]."""
        return np.sqrt(np.mean(self.error**2, axis=0))


def simulate_tracking(plant: Dynamics, controller: ComputedTorqueController, traj: JointTrajectory,
                      control_rate: float = 500.0, substeps: int = 4, settle: float = 0.0,
                      delay_cycles: int = 0,
                      torque_hook: Callable[[np.ndarray], np.ndarray] | None = None) -> TrackingResult:
    """Run ``controller`` against ``plant`` on ``traj``: torque held over each control period (ZOH).

    The plant starts at the trajectory's first sample, at rest. Each cycle the controller gets the
    exact state, computes a torque, and the plant integrates it (RK4, ``substeps`` per period).

    Args:
        control_rate: Control rate [Hz]. substeps: RK4 steps per control period.
        settle: Extra time after the trajectory's end [s].
        delay_cycles: Apply each torque this many cycles late (a transport delay).
        torque_hook: Optional map of the commanded torque (e.g. a disturbance).
    """
    dt = 1.0 / control_rate
    n = int(round((traj.duration + settle) * control_rate)) + 1
    q = traj.q[0].copy()
    qd = np.zeros(N_JOINTS)
    ref = Reference(traj.t, traj.q, traj.qd, traj.qdd, start=0.0)
    controller.update_state(q, qd, 0.0, 0.0)
    controller.set_reference(ref, 0.0)
    out_t = np.arange(n) * dt
    qs = np.empty((n, N_JOINTS))
    qds = np.empty_like(qs)
    q_ref = np.empty_like(qs)
    taus = np.empty_like(qs)
    pending = [controller.dyn._gravity(q)] * delay_cycles
    for k in range(n):
        t = out_t[k]
        controller.update_state(q, qd, t, t)
        out = controller.step(t)
        tau = np.asarray(out.tau)
        if torque_hook is not None:
            tau = torque_hook(tau)
        qs[k], qds[k], q_ref[k], taus[k] = q, qd, ref.sample(t)[0], tau
        pending.append(tau)
        applied = pending.pop(0)
        h = dt / substeps
        for _ in range(substeps):
            q, qd = rk4_step(plant, q, qd, applied, h)
    return TrackingResult(out_t, qs, qds, q_ref, taus)
