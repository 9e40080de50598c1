"""Joint-space control laws, reference interpolation and the computed-torque controller core.

Pure functions over ``(7,)`` arrays (units rad, rad/s, rad/s², N·m; joint order S1 … W2):

* :func:`computed_torque`: ``τ = B(q) (q̈_d + K_d ė + K_p e) + C(q, q̇) q̇ + g(q)``, one RNEA call.
* :func:`pd_gravity`: ``τ = K_P e + K_D ė + g(q)`` with torque gains ``K_P = diag(B_0) K_p`` and
  ``K_D = diag(B_0) K_d`` (``B_0`` the mass matrix at a nominal pose), so both laws take the same
  acceleration-level gains ``K_p`` [1/s²], ``K_d`` [1/s].
* :func:`gravity_compensation`: ``τ = g(q)``.

:class:`Reference` is a piecewise quintic (positions, velocities, accelerations given), cubic
(positions, velocities) Hermite interpolant of sampled points; :class:`BlendedReference` replaces one
reference by another smoothly (a C² quintic blend). :class:`ComputedTorqueController` is the node's
whole control logic without ROS: state intake with validation and staleness, the safe hold, torque
limits, status and counters.

No rclpy here (core module).
"""

from __future__ import annotations

import bisect
import dataclasses
import enum
import math

import numpy as np

from pa10_dynamics.dynamics import Dynamics, check_vector
from pa10_kinematics.errors import InputError
from pa10_kinematics.model import N_JOINTS

# --- control laws ----------------------------------------------------------------------------------


class ControlLaw(str, enum.Enum):  # noqa: UP042 - str() must stay the member name in logs
    """The control laws of the ``computed_torque`` node (parameter ``law``)."""

    COMPUTED_TORQUE = 'computed_torque'
    PD_GRAVITY = 'pd_gravity'
    GRAVITY = 'gravity'


@dataclasses.dataclass(frozen=True)
class Gains:
    """Acceleration-level joint gains.

    Attributes:
        kp: ``(7,)`` position gains [1/s²] (the squared natural frequency of the error dynamics).
        kd: ``(7,)`` velocity gains [1/s] (``2 ζ ω``).
    """

    kp: np.ndarray
    kd: np.ndarray

    def __post_init__(self) -> None:
        for name in ('kp', 'kd'):
            v = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (N_JOINTS,)).copy()
            if not np.all(np.isfinite(v)) or np.any(v < 0):
                raise InputError(f'gains.{name}: expected 7 finite values >= 0, got {v.tolist()}')
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @classmethod
    def from_natural_frequency(cls, omega: object, zeta: object = 1.0) -> Gains:
        """Gains for error dynamics ``ë + 2ζω ė + ω² e = 0``.

        Args:
            omega: Natural frequency per joint [rad/s], scalar or ``(7,)``, > 0.
            zeta: Damping ratio per joint, scalar or ``(7,)``, ≥ 0 (1 = critical damping).
        """
        w = np.broadcast_to(np.asarray(omega, dtype=float), (N_JOINTS,))
        z = np.broadcast_to(np.asarray(zeta, dtype=float), (N_JOINTS,))
        if not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise InputError(f'natural frequency: expected 7 finite values > 0 [rad/s], got {w.tolist()}')
        if not np.all(np.isfinite(z)) or np.any(z < 0):
            raise InputError(f'damping ratio: expected 7 finite values >= 0, got {z.tolist()}')
        return cls(kp=w * w, kd=2.0 * z * w)


def computed_torque(dyn: Dynamics, q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray,
                    qdd_ref: np.ndarray, gains: Gains) -> np.ndarray:
    """Computed-torque law ``τ = B(q)(q̈_d + K_d ė + K_p e) + C(q, q̇) q̇ + g(q)``, ``e = q_d − q``.

    One inverse-dynamics call (RNEA for :class:`PinocchioDynamics`). Arrays ``(7,)``, assumed
    validated (use :func:`pa10_dynamics.dynamics.check_vector`). Returns τ [N·m], unsaturated.
    """
    a = qdd_ref + gains.kd * (qd_ref - qd) + gains.kp * (q_ref - q)
    return dyn._inverse_dynamics(q, qd, a)


def pd_gravity(dyn: Dynamics, q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray,
               gains: Gains, inertia_diag: np.ndarray) -> np.ndarray:
    """PD plus gravity compensation ``τ = diag(B_0)(K_p e + K_d ė) + g(q)`` [N·m].

    Args:
        inertia_diag: ``(7,)`` the diagonal of ``B`` at a nominal pose [kg·m²], mapping the
            acceleration-level gains to torque gains.
    """
    return inertia_diag * (gains.kp * (q_ref - q) + gains.kd * (qd_ref - qd)) + dyn._gravity(q)


def gravity_compensation(dyn: Dynamics, q: np.ndarray) -> np.ndarray:
    """Gravity compensation only, ``τ = g(q)`` [N·m]."""
    return dyn._gravity(q)


def saturate(tau: np.ndarray, limits: np.ndarray) -> tuple[np.ndarray, bool]:
    """Clip ``τ`` to ``±limits`` [N·m]; return the clipped torque and whether any joint was clipped."""
    clipped = np.minimum(np.maximum(tau, -limits), limits)
    return clipped, bool(np.any(clipped != tau))


# --- references ------------------------------------------------------------------------------------


def _quintic_coefficients(h: np.ndarray, p0, v0, a0, p1, v1, a1) -> np.ndarray:
    """Coefficients ``(N, 6, 7)`` of ``Σ c_k τ^k`` matching position, velocity, acceleration at both ends."""
    h = h[:, None]
    dp = p1 - p0
    c = np.empty((h.shape[0], 6, p0.shape[1]))
    c[:, 0], c[:, 1], c[:, 2] = p0, v0, 0.5 * a0
    c[:, 3] = (20 * dp - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h**2) / (2 * h**3)
    c[:, 4] = (-30 * dp + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h**2) / (2 * h**4)
    c[:, 5] = (12 * dp - 6 * (v1 + v0) * h + (a1 - a0) * h**2) / (2 * h**5)
    return c


def _cubic_coefficients(h: np.ndarray, p0, v0, p1, v1) -> np.ndarray:
    """Coefficients ``(N, 6, 7)`` (the top two zero) matching position and velocity at both ends."""
    h = h[:, None]
    dp = p1 - p0
    c = np.zeros((h.shape[0], 6, p0.shape[1]))
    c[:, 0], c[:, 1] = p0, v0
    c[:, 2] = (3 * dp / h - 2 * v0 - v1) / h
    c[:, 3] = (-2 * dp / h + v0 + v1) / h**2
    return c


class Reference:
    """A joint reference interpolated between sampled points, on an absolute time axis.

    Between points: quintic Hermite when accelerations are given, cubic Hermite when only
    velocities are, and cubic Hermite with central-difference velocities when only positions are.
    Before the first point it holds the first position, after the last it holds the last position
    (velocity and acceleration zero).

    Args:
        t: ``(N,)`` strictly increasing point times [s] relative to ``start``.
        q: ``(N, 7)`` positions [rad].
        qd: ``(N, 7)`` velocities [rad/s] or ``None``.
        qdd: ``(N, 7)`` accelerations [rad/s²] or ``None`` (needs ``qd``).
        start: Absolute time of ``t = 0`` [s] (the caller's clock).

    Raises:
        InputError: empty, non-increasing times, wrong shapes, non-finite values.
    """

    def __init__(self, t: object, q: object, qd: object = None, qdd: object = None, start: float = 0.0) -> None:
        t = np.asarray(t, dtype=float).ravel()
        q = np.asarray(q, dtype=float)
        n = t.size
        if n == 0:
            raise InputError('reference: no points')
        if q.shape != (n, N_JOINTS):
            raise InputError(f'reference: positions must have shape ({n}, 7), got {q.shape}')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise InputError('reference: non-finite time or position')
        if n > 1 and np.any(np.diff(t) <= 0):
            raise InputError('reference: point times must be strictly increasing')
        if not math.isfinite(start):
            raise InputError('reference: non-finite start time')
        if qdd is not None and qd is None:
            raise InputError('reference: accelerations need velocities')
        for name, arr in (('velocities', qd), ('accelerations', qdd)):
            if arr is not None:
                a = np.asarray(arr, dtype=float)
                if a.shape != (n, N_JOINTS):
                    raise InputError(f'reference: {name} must have shape ({n}, 7), got {a.shape}')
                if not np.all(np.isfinite(a)):
                    raise InputError(f'reference: non-finite {name}')
        self.start = float(start)
        self.t = t
        self.q = q
        self._times = (t + self.start).tolist()
        self.end = self._times[-1]
        if qd is None:
            # positions only: central-difference velocities, at rest at both ends
            qd = np.gradient(q, t, axis=0) if n > 1 else np.zeros_like(q)
            qd[0] = 0.0
            qd[-1] = 0.0
        qd = np.asarray(qd, dtype=float)
        self.qd = qd
        self.qdd = None if qdd is None else np.asarray(qdd, dtype=float)
        if n > 1:
            h = np.diff(t)
            if self.qdd is not None:
                self._c = _quintic_coefficients(h, q[:-1], qd[:-1], self.qdd[:-1], q[1:], qd[1:], self.qdd[1:])
            else:
                self._c = _cubic_coefficients(h, q[:-1], qd[:-1], q[1:], qd[1:])
        else:
            self._c = np.zeros((0, 6, N_JOINTS))
        self._first = np.stack((q[0], np.zeros(N_JOINTS), np.zeros(N_JOINTS)))
        self._last = np.stack((q[-1], np.zeros(N_JOINTS), np.zeros(N_JOINTS)))

    @classmethod
    def hold(cls, q: object, start: float = 0.0) -> Reference:
        """A reference that holds ``q`` [rad] forever."""
        return cls([0.0], np.asarray(q, dtype=float)[None], start=start)

    @property
    def duration(self) -> float:
        """Time from the first to the last point [s]."""
        return float(self.t[-1] - self.t[0])

    def finished(self, t: float) -> bool:
        """True from the time of the last point on."""
        return t >= self.end

    def sample(self, t: float) -> np.ndarray:
        """Return ``(3, 7)``: rows position [rad], velocity [rad/s], acceleration [rad/s²] at absolute ``t``."""
        times = self._times
        if t >= times[-1]:
            return self._last
        if t < times[0]:
            return self._first
        i = bisect.bisect_right(times, t) - 1
        tau = t - times[i]
        t2 = tau * tau
        t3 = t2 * tau
        t4 = t3 * tau
        P = np.array(((1.0, tau, t2, t3, t4, t4 * tau),
                      (0.0, 1.0, 2 * tau, 3 * t2, 4 * t3, 5 * t4),
                      (0.0, 0.0, 2.0, 6 * tau, 12 * t2, 20 * t3)))
        return P @ self._c[i]


class BlendedReference:
    """Switch from ``old`` to ``new`` over ``blend_time`` with a quintic smoothstep (C² in time).

    ``x(t) = (1 − s) x_old + s x_new`` with ``s = 10σ³ − 15σ⁴ + 6σ⁵``, ``σ = (t − t_switch)/T``;
    velocities and accelerations include the derivatives of ``s``. After the blend it is ``new``.
    """

    def __init__(self, old: Reference | BlendedReference, new: Reference, t_switch: float,
                 blend_time: float) -> None:
        if not (math.isfinite(blend_time) and blend_time > 0):
            raise InputError(f'blend_time must be > 0 [s], got {blend_time!r}')
        self.old, self.new = old, new
        self.t_switch = float(t_switch)
        self.blend_time = float(blend_time)
        self.end = max(new.end, self.t_switch + self.blend_time)

    def finished(self, t: float) -> bool:
        """True once the blend is over and ``new`` has finished."""
        return t >= self.end

    def sample(self, t: float) -> np.ndarray:
        """As :meth:`Reference.sample`."""
        sig = (t - self.t_switch) / self.blend_time
        if sig >= 1.0:
            return self.new.sample(t)
        a = self.old.sample(t)
        if sig <= 0.0:
            return a
        b = self.new.sample(t)
        T = self.blend_time
        s = sig**3 * (10 - 15 * sig + 6 * sig * sig)
        ds = 30 * sig * sig * (1 - sig) ** 2 / T
        dds = 60 * sig * (1 - sig) * (1 - 2 * sig) / (T * T)
        d = b - a
        out = a + s * d
        out[1] += ds * d[0]
        out[2] += 2 * ds * d[1] + dds * d[0]
        return out

    def collapse(self, t: float) -> Reference | BlendedReference:
        """Return ``new`` once the blend is over (keeps chains of blends short)."""
        return self.new if t >= self.t_switch + self.blend_time else self


# --- the controller core -----------------------------------------------------------------------------


class Status(enum.IntEnum):
    """What the controller does this cycle (published on ``computed_torque/status``)."""

    NO_STATE = 0  # no valid joint state received yet: nothing is commanded
    HOLDING = 1  # valid state, no active reference (or it ended): holding the last reference position
    TRACKING = 2  # following a reference
    STALE_HOLD = 3  # joint_states stale: gravity hold at the last good position, reference dropped
    INVALID_HOLD = 4  # an invalid joint_states (NaN, wrong size): PD + gravity hold at the last good position


STATUS_MESSAGES = {
    Status.NO_STATE: 'waiting for a valid joint_states message; no torque commanded',
    Status.HOLDING: 'holding position',
    Status.TRACKING: 'tracking the reference',
    Status.STALE_HOLD: 'joint_states stale: holding the last good position; a new reference is needed',
    Status.INVALID_HOLD: 'invalid joint_states: holding the last good position; a new reference is needed',
}

#: Statuses that are fault holds (the node asks the driver to HOLD when entering one).
FAULT_STATUSES = (Status.STALE_HOLD, Status.INVALID_HOLD)


@dataclasses.dataclass
class ControlOutput:
    """One cycle's result.

    Attributes:
        tau: 7 saturated torques [N·m] as a list of floats (what a message needs), or ``None`` when
            nothing must be commanded.
        status: The :class:`Status`.
        saturated: Some joint was clipped to its torque limit.
        error: ``(7,)`` position error ``q_d − q`` [rad] (zeros without a state).
        entered_fault: This cycle entered a fault hold (the node then asks the driver to HOLD).
    """

    tau: list[float] | None
    status: Status
    saturated: bool = False
    error: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(N_JOINTS))
    entered_fault: bool = False


@dataclasses.dataclass
class Counters:
    """Event counters since start (published in the status)."""

    cycles: int = 0
    states_accepted: int = 0
    states_rejected: int = 0
    stale_events: int = 0
    fault_holds: int = 0
    references_accepted: int = 0
    references_rejected: int = 0
    saturated_cycles: int = 0


class ComputedTorqueController:
    """The ``computed_torque`` node's logic, ROS-free.

    Feed it joint states (:meth:`update_state`, or :meth:`reject_state` for a message that failed
    validation) and references (:meth:`set_reference`); call :meth:`step` once per control cycle.

    Safe hold. A stale state stream (no valid state for ``state_timeout``) or an invalid one makes
    the controller drop the reference and command PD plus gravity about the last good position,
    evaluated at the last good state with zero velocity (with a stale state this is the gravity
    torque of the last known pose: it keeps the arm up rather than letting it fall, which zero
    effort in effort mode would do). The node also asks the driver to HOLD, since only the driver has
    fresh measurements. When valid states return, it holds that position with feedback
    (``HOLDING``) until a new reference arrives; it never resumes the old reference, which would
    jump.

    Args:
        dyn: The controller's model (the control path uses :class:`PinocchioDynamics`).
        law: Which :class:`ControlLaw`.
        gains: Acceleration-level gains.
        effort_limits: ``(7,)`` torque limits [N·m] (default the model's).
        state_timeout: Age of the newest valid state after which it is stale [s].
        blend_time: Duration of the blend when a new reference does not start where the current
            reference is [s].
        blend_tolerance: A new reference whose position at the switch differs from the current
            reference by more than this [rad] (or velocity by this [rad/s]) is blended in.
        inertia_pose: ``(7,)`` pose whose mass-matrix diagonal maps gains to torque gains in the
            PD laws [rad] (default the model's ready pose).
        prediction_horizon: Delay from the measurement to the torque acting on the arm [s] (the
            DDS round trip, the wait for the driver's next cycle, half a cycle of application). The
            feedback laws then use the state predicted that far ahead (``q + q̇ h + q̈_d h²/2``,
            ``q̇ + q̈_d h``, with the reference acceleration as the arm's) against the reference at
            ``t + h``. 0 (default): no prediction, right for a plant that applies each torque at
            the state's own time (the lock-step simulation).
    """

    def __init__(self, dyn: Dynamics, law: ControlLaw | str = ControlLaw.COMPUTED_TORQUE,
                 gains: Gains | None = None, effort_limits: object = None, state_timeout: float = 0.1,
                 blend_time: float = 0.2, blend_tolerance: float = 1e-3, inertia_pose: object = None,
                 prediction_horizon: float = 0.0) -> None:
        self.dyn = dyn
        self.law = ControlLaw(law)
        self.gains = gains or Gains.from_natural_frequency(30.0, 1.0)
        limits = dyn.model.effort_limits if effort_limits is None else effort_limits
        self.effort_limits = np.broadcast_to(np.asarray(limits, dtype=float), (N_JOINTS,)).copy()
        if not np.all(np.isfinite(self.effort_limits)) or np.any(self.effort_limits <= 0):
            raise InputError(f'effort_limits: expected 7 finite values > 0, got {self.effort_limits.tolist()}')
        if not (math.isfinite(state_timeout) and state_timeout > 0):
            raise InputError(f'state_timeout must be > 0 [s], got {state_timeout!r}')
        self.state_timeout = float(state_timeout)
        self._limits_list = self.effort_limits.tolist()
        self.blend_time = float(blend_time)
        self.blend_tolerance = float(blend_tolerance)
        if not (math.isfinite(prediction_horizon) and prediction_horizon >= 0):
            raise InputError(f'prediction_horizon must be >= 0 [s], got {prediction_horizon!r}')
        self.prediction_horizon = float(prediction_horizon)
        pose = dyn.model.ready_pose if inertia_pose is None else check_vector(inertia_pose, 'inertia_pose')
        self.inertia_diag = np.diag(dyn.mass_matrix(pose)).copy()
        self.counters = Counters()
        self.status = Status.NO_STATE
        self._q: np.ndarray | None = None
        self._qd = np.zeros(N_JOINTS)
        self._t_meas = 0.0
        self._t_recv = -math.inf
        self._reference: Reference | BlendedReference | None = None
        self._fault: Status | None = None
        self._fault_pending = False
        self._zeros = np.zeros(N_JOINTS)

    # --- inputs ---------------------------------------------------------------------------------

    def update_state(self, q: object, qd: object, t_meas: float, t_recv: float) -> None:
        """Take a joint state.

        Args:
            q, qd: ``(7,)`` measured positions [rad] and velocities [rad/s].
            t_meas: Time the state describes, on the reference's clock [s] (the message stamp).
            t_recv: Receipt time on the staleness clock (monotonic) [s].

        Raises:
            InputError: bad shapes or a non-finite value; the controller then enters the invalid hold.
        """
        try:
            qa, qda = check_vector(q, 'joint_states.position'), check_vector(qd, 'joint_states.velocity')
        except InputError as exc:
            self.reject_state(str(exc))
            raise
        self._q, self._qd = qa, qda
        self._t_meas, self._t_recv = float(t_meas), float(t_recv)
        self.counters.states_accepted += 1
        if self._fault is not None:
            # Valid states again: hold the last good position with feedback until a new reference.
            self._fault = None

    def reject_state(self, reason: str = '') -> None:
        """Count a joint state that failed validation and enter the invalid-state hold."""
        self.counters.states_rejected += 1
        if self._q is not None and self._fault is None:
            self._enter_fault(Status.INVALID_HOLD)

    @property
    def measurement_time(self) -> float | None:
        """Stamp of the newest valid state on the reference clock [s] (``None`` before the first).

        The controller's notion of "now": references are evaluated at the time the state describes.
        """
        return None if self._q is None else self._t_meas

    def current_reference(self, t: float) -> np.ndarray | None:
        """``(3, 7)`` reference (position, velocity, acceleration) at ``t``, or ``None``."""
        return None if self._reference is None else self._reference.sample(t)

    def set_reference(self, ref: Reference, t_now: float) -> str:
        """Replace the reference; blend when it does not start where the current one is.

        Args:
            ref: The new reference (absolute times on the reference clock).
            t_now: Current time on the reference clock [s].

        Returns:
            ``'direct'`` (switched at once: it starts where the current reference is),
            ``'blended'`` (blended in over ``blend_time``), or ``'refused'`` (a fault hold is
            active: a reference is accepted again once valid states return).
        """
        if self._fault is not None:
            self.counters.references_rejected += 1
            return 'refused'
        self.counters.references_accepted += 1
        t_switch = max(t_now, ref.start + float(ref.t[0]))
        if self._reference is None:
            base: Reference | BlendedReference = Reference.hold(
                self._q if self._q is not None else ref.q[0], start=t_now)
        else:
            base = self._reference
        old = base.sample(t_switch)
        new = ref.sample(t_switch)
        mismatch = (np.max(np.abs(old[0] - new[0])) > self.blend_tolerance
                    or np.max(np.abs(old[1] - new[1])) > self.blend_tolerance)
        if mismatch and self.blend_time > 0:
            if isinstance(base, BlendedReference):
                base = base.collapse(t_switch)
            self._reference = BlendedReference(base, ref, t_switch, self.blend_time)
            return 'blended'
        self._reference = ref
        return 'direct'

    def _enter_fault(self, status: Status) -> None:
        self._fault = status
        self.counters.fault_holds += 1
        if status == Status.STALE_HOLD:
            self.counters.stale_events += 1
        assert self._q is not None
        self._reference = Reference.hold(self._q, start=self._t_meas)
        self._fault_pending = True

    # --- the cycle ------------------------------------------------------------------------------

    def step(self, t_mono: float) -> ControlOutput:
        """Compute one cycle's torque.

        Args:
            t_mono: Current time on the staleness clock (monotonic) [s].

        Returns:
            The saturated torque (``None`` before the first valid state) and the status.
        """
        c = self.counters
        c.cycles += 1
        q = self._q
        if q is None:
            self.status = Status.NO_STATE
            return ControlOutput(None, Status.NO_STATE)
        if self._fault is None and t_mono - self._t_recv > self.state_timeout:
            self._enter_fault(Status.STALE_HOLD)
        t = self._t_meas
        if self._reference is None:
            self._reference = Reference.hold(q, start=t)
        ref = self._reference.sample(t)
        error = ref[0] - q  # the measured tracking error (reported), before any prediction
        g = self.gains
        if self._fault is not None:
            status = self._fault
            tau = pd_gravity(self.dyn, q, self._zeros, ref[0], self._zeros, g, self.inertia_diag)
        else:
            qd = self._qd
            status = Status.HOLDING if self._reference.finished(t) else Status.TRACKING
            h = self.prediction_horizon
            if h > 0.0 and self.law is not ControlLaw.GRAVITY:
                a = ref[2]  # the arm's acceleration, as commanded
                q, qd = q + h * qd + (0.5 * h * h) * a, qd + h * a
                ref = self._reference.sample(t + h)
            if self.law is ControlLaw.COMPUTED_TORQUE:
                tau = computed_torque(self.dyn, q, qd, ref[0], ref[1], ref[2], g)
            elif self.law is ControlLaw.PD_GRAVITY:
                tau = pd_gravity(self.dyn, q, qd, ref[0], ref[1], g, self.inertia_diag)
            else:
                tau = gravity_compensation(self.dyn, q)
            if isinstance(self._reference, BlendedReference):
                self._reference = self._reference.collapse(t)
        # Saturate and check in plain Python on the list the message needs anyway (numpy reductions
        # on 7 elements cost more than the loop).
        tl = tau.tolist()
        sat = False
        finite = True
        for i, lim in enumerate(self._limits_list):
            v = tl[i]
            if v > lim:
                tl[i], sat = lim, True
            elif v < -lim:
                tl[i], sat = -lim, True
            elif v != v:  # NaN; cannot happen with finite inputs, but never command one
                finite = False
        if not finite:
            self._enter_fault(Status.INVALID_HOLD)
            status = Status.INVALID_HOLD
            tl, sat = saturate(self.dyn._gravity(q), self.effort_limits)[0].tolist(), False
        c.saturated_cycles += sat
        self.status = status
        entered, self._fault_pending = self._fault_pending, False
        return ControlOutput(tl, status, sat, error, entered)


# --- loop statistics ---------------------------------------------------------------------------------


class LoopStats:
    """Ring buffers of cycle periods and compute times, for the status and the benchmark.

    Args:
        period: Nominal cycle period [s]; a period longer than 2x this counts as a missed cycle.
        size: Number of recent cycles kept.
    """

    def __init__(self, period: float, size: int = 5000) -> None:
        self.period = float(period)
        self._periods = np.zeros(size)
        self._compute = np.zeros(size)
        self._busy = np.zeros(size)
        self._n = 0
        self._np = 0
        self._last: float | None = None
        self.missed = 0
        self.max_consecutive_missed = 0
        self._run = 0

    def record(self, t_start: float, compute: float, busy: float | None = None) -> None:
        """Record one cycle.

        Args:
            t_start: Start of the cycle [s] (monotonic).
            compute: Controller compute time [s].
            busy: Whole cycle, compute plus publishing [s] (default ``compute``).
        """
        size = self._compute.size
        self._compute[self._n % size] = compute
        self._busy[self._n % size] = compute if busy is None else busy
        self._n += 1
        if self._last is not None:
            p = t_start - self._last
            self._periods[self._np % size] = p
            self._np += 1
            missed = int(p / self.period + 0.5) - 1 if p > 2.0 * self.period else 0
            if missed:
                self.missed += missed
                self._run += missed
                self.max_consecutive_missed = max(self.max_consecutive_missed, self._run)
            else:
                self._run = 0
        self._last = t_start

    @staticmethod
    def _summary(values: np.ndarray) -> dict[str, float]:
        if values.size == 0:
            return {'median': 0.0, 'p99': 0.0, 'max': 0.0, 'mean': 0.0}
        return {'median': float(np.median(values)), 'p99': float(np.percentile(values, 99)),
                'max': float(values.max()), 'mean': float(values.mean())}

    def busy_summary(self) -> dict[str, float]:
        """Whole-cycle (compute plus publishing) statistics of the kept cycles [s]."""
        return self._summary(self._busy[:min(self._n, self._busy.size)])

    def compute_summary(self) -> dict[str, float]:
        """Compute-time statistics of the kept cycles [s]."""
        return self._summary(self._compute[:min(self._n, self._compute.size)])

    def period_summary(self) -> dict[str, float]:
        """Period statistics of the kept cycles [s]."""
        return self._summary(self._periods[:min(self._np, self._periods.size)])

