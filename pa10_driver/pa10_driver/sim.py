"""Simulated PA10: rigid-body dynamics (pinocchio) plus the servo controller's per-axis behaviour.

:class:`ArmPhysics` is the arm and its servo cabinet as the controller documentation describes them
(``pa10_arcnet_protocol.md`` 6.3): per axis, servo off or brake on locks the joint; speed mode runs
the servo's own velocity loop (a stiff velocity controller with gravity feed-forward, whose torque
saturates at the model's effort limits); torque mode applies the commanded joint torque. Joint
position limits are hard stops. It is shared by :class:`SimBackend` (the ``sim`` backend) and the
ARCNET controller emulator.

Integration: fixed substeps of at most ``integration_dt`` (default 0.5 ms, 2 kHz), semi-implicit
(symplectic) Euler. With every axis free the accelerations come from pinocchio's ABA; with some axes
locked, from the joint-space equation restricted to the free axes,
``M_ff q̈_f = τ_f − h_f`` (q̈ = 0 on locked axes), whose locked rows give the holding torques
``τ_l = M_lf q̈_f + h_l``.

No rclpy here (core module). Units: rad, rad/s, N·m, s. Axis order S1 S2 S3 E1 E2 W1 W2.
"""

from __future__ import annotations

import math

import numpy as np

from pa10_driver.backend import N_AXES, ArmState, AxisCommand, AxisMode, Backend, BackendError

#: Default bandwidth of the simulated servo velocity loop [1/s] (time constant 1/ω ≈ 3.3 ms).
DEFAULT_VELOCITY_LOOP_GAIN = 300.0

#: An axis closer than this to a position limit reports ``at_limit`` [rad].
AT_LIMIT_TOLERANCE = 1e-6


def _vec(name: str, value: object, n: int = N_AXES) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name}: values must be finite, got {arr.tolist()}')
    return arr


class ArmPhysics:
    """Rigid-body simulation of the 7 joints with the servo controller's per-axis rules.

    Args:
        model: The :class:`pa10_kinematics.Pa10Model` (lengths, limits, dynamic parameter set).
        q0: ``(7,)`` initial joint angles [rad] (clipped into the position limits).
        integration_dt: Largest internal substep [s] (≤ 1e-3, i.e. ≥ 1 kHz).
        velocity_loop_gain: Bandwidth ω of the servo velocity loop [1/s], scalar or ``(7,)``; the
            loop torque is ``τ = g(q) + ω M_ii(q) e + ω²/4 M_ii(q) ∫e``, ``e = q̇_cmd − q̇``, saturated
            at the effort limits (a PI velocity servo with gravity feed-forward).
        viscous_friction: ``(7,)`` viscous friction coefficients [N·m·s/rad] (default zero).
        position_noise_std, velocity_noise_std: Standard deviation of the Gaussian noise added to
            the *reported* angle [rad] and speed [rad/s] (the true state is noise-free).
        seed: Seed of the noise generator (a fresh start with the same seed is deterministic).

    Raises:
        ValueError: Bad shapes, non-finite values, or ``integration_dt`` outside ``(0, 1e-3]``.
    """

    def __init__(
        self,
        model,
        q0: object,
        *,
        integration_dt: float = 0.0005,
        velocity_loop_gain: float | np.ndarray = DEFAULT_VELOCITY_LOOP_GAIN,
        viscous_friction: object = None,
        position_noise_std: float = 0.0,
        velocity_noise_std: float = 0.0,
        seed: int = 0,
    ) -> None:
        import pinocchio as pin

        from pa10_kinematics.urdf import pinocchio_model

        if not (0.0 < float(integration_dt) <= 1e-3):
            raise ValueError(f'integration_dt must be in (0, 1e-3] s, got {integration_dt!r}')
        if position_noise_std < 0 or velocity_noise_std < 0:
            raise ValueError('noise standard deviations must be >= 0')
        self._pin = pin
        self.model = model
        self.pmodel = pinocchio_model(model)
        self.pdata = self.pmodel.createData()
        self.integration_dt = float(integration_dt)
        self.velocity_loop_gain = _vec('velocity_loop_gain', velocity_loop_gain)
        if np.any(self.velocity_loop_gain <= 0):
            raise ValueError('velocity_loop_gain must be > 0')
        self.viscous_friction = _vec('viscous_friction', 0.0 if viscous_friction is None else viscous_friction)
        if np.any(self.viscous_friction < 0):
            raise ValueError('viscous_friction must be >= 0')
        self.position_noise_std = float(position_noise_std)
        self.velocity_noise_std = float(velocity_noise_std)
        self.seed = int(seed)
        self._q_min = np.asarray(model.q_min, dtype=float)
        self._q_max = np.asarray(model.q_max, dtype=float)
        self._v_max = np.asarray(model.velocity_limits, dtype=float)
        self._tau_max = np.asarray(model.effort_limits, dtype=float)
        self.reset(q0)

    # ----------------------------------------------------------------------------------- state
    def reset(self, q0: object) -> ArmState:
        """Restart at rest at ``q0`` ``(7,)`` [rad], time 0, brakes on, noise generator re-seeded."""
        q = _vec('q0', q0)
        self.q = np.clip(q, self._q_min, self._q_max)
        self.qd = np.zeros(N_AXES)
        self.tau = self._gravity(self.q)
        self.time = 0.0
        self._integral = np.zeros(N_AXES)
        self._rng = np.random.default_rng(self.seed)
        self._powered = np.zeros(N_AXES, dtype=bool)
        self._brake = np.ones(N_AXES, dtype=bool)
        self._state = self._make_state()
        return self._state

    @property
    def state(self) -> ArmState:
        """The last reported :class:`ArmState` (with noise if configured)."""
        return self._state

    # ----------------------------------------------------------------------------------- dynamics
    def _gravity(self, q: np.ndarray) -> np.ndarray:
        return np.array(self._pin.computeGeneralizedGravity(self.pmodel, self.pdata, q))

    def step(self, command: AxisCommand, dt: float) -> ArmState:
        """Apply ``command`` for ``dt`` seconds and return the state at the end.

        Args:
            command: Per-axis mode, value (speed [rad/s] or torque [N·m]), servo power and brake.
            dt: Duration [s], > 0; split into ``ceil(dt / integration_dt)`` equal substeps.

        Returns:
            The :class:`ArmState` at the end of the interval (``effort`` = applied joint torque, or
            the holding torque on locked axes).

        Raises:
            ValueError: ``dt`` not a finite number > 0.
        """
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f'dt must be a finite number > 0, got {dt!r}')
        pin = self._pin
        mode = np.asarray(command.mode, dtype=int).reshape(N_AXES)
        value = np.asarray(command.value, dtype=float).reshape(N_AXES)
        if not np.isfinite(value).all():
            value = np.nan_to_num(value, nan=0.0, posinf=0.0, neginf=0.0)
        servo_on = np.asarray(command.servo_on, dtype=bool).reshape(N_AXES)
        brake_on = np.asarray(command.brake_on, dtype=bool).reshape(N_AXES)
        locked = brake_on | ~servo_on
        free = ~locked
        speed = free & (mode == int(AxisMode.SPEED))
        torque = free & ~speed
        any_speed, any_locked = bool(speed.any()), bool(locked.any())
        v_cmd = np.minimum(np.maximum(value, -self._v_max), self._v_max)
        tau_cmd = np.where(torque, np.minimum(np.maximum(value, -self._tau_max), self._tau_max), 0.0)
        n = max(1, math.ceil(dt / self.integration_dt - 1e-9))
        h = dt / n
        self.qd[locked] = 0.0
        self._integral[~speed] = 0.0
        # The inertia matrix and the servo gains change little within one call (a few ms): computed
        # once per call; the dynamics themselves (ABA or bias forces) every substep.
        M = pin.crba(self.pmodel, self.pdata, self.q)  # upper triangle filled (the diagonal is right)
        # PI velocity loop with gravity feed-forward; gains scale with the axis inertia M_ii
        # (K_p = ω M_ii, K_i = ω² M_ii / 4: a critically damped double pole at ω/2).
        kp = self.velocity_loop_gain * np.diag(M)
        ki = 0.25 * self.velocity_loop_gain * kp
        i_lim = self._tau_max / ki  # anti-windup: the integral part alone stays within the limit
        speed_f = speed.astype(float)
        M = np.triu(M) + np.triu(M, 1).T  # symmetric, for the restricted equations
        tau_max, fric, v_max = self._tau_max, self.viscous_friction, self._v_max
        q, qd, integral = self.q, self.qd, self._integral
        tau = tau_cmd
        for _ in range(n):
            if any_speed:
                g = pin.computeGeneralizedGravity(self.pmodel, self.pdata, q)
                err = (v_cmd - qd) * speed_f
                integral = np.minimum(np.maximum(integral + h * err, -i_lim), i_lim)
                loop = np.minimum(np.maximum(g + kp * err + ki * integral, -tau_max), tau_max)
                tau = np.where(speed, loop, tau_cmd)
            applied = tau - fric * qd
            if not any_locked:
                qdd = pin.aba(self.pmodel, self.pdata, q, qd, applied)
                held = locked
            else:
                held = locked
                qdd = self._restricted(M, q, qd, applied, held)
            if any_speed:
                # The servo's speed limiter: a speed-mode axis at its maximum speed is held at that
                # speed (q̈ = 0, a constraint like a brake), even when a saturated neighbour's
                # coupling torque drives it; the others see the constraint's reaction.
                sat = speed & (np.abs(qd + h * qdd) > v_max) & (qdd * qd > 0)
                if sat.any():
                    held = locked | sat
                    qdd = self._restricted(M, q, qd, applied, held)
                    qd = np.where(sat, np.clip(qd, -v_max, v_max), qd)
            if held.any():
                # Torque the locked / speed-limited axes actually carry (reported as effort).
                free_now = ~held
                nle = self._nle
                tau = np.array(tau, dtype=float)
                tau[held] = M[np.ix_(held, free_now)] @ qdd[free_now] + nle[held]
            qd = qd + h * qdd
            if any_locked:
                qd[locked] = 0.0
            q = q + h * qd
            # Hard stops: clip the angle and remove the velocity into the limit.
            if ((q > self._q_max) | (q < self._q_min)).any():
                stop = ((q >= self._q_max) & (qd > 0)) | ((q <= self._q_min) & (qd < 0))
                qd[stop] = 0.0
                integral = np.where(stop, 0.0, integral)  # no wind-up against the stop
                q = np.minimum(np.maximum(q, self._q_min), self._q_max)
        self.q, self.qd, self.tau, self._integral = q, qd, np.array(tau, dtype=float), integral
        self.time += dt
        self._powered = servo_on.copy()
        self._brake = locked.copy()
        self._state = self._make_state()
        return self._state

    def _restricted(self, M: np.ndarray, q: np.ndarray, qd: np.ndarray, applied: np.ndarray,
                    held: np.ndarray) -> np.ndarray:
        """Accelerations with q̈ = 0 on the ``held`` axes: ``M_ff q̈_f = τ_f − h_f`` (sets ``_nle``)."""
        self._nle = nle = np.array(self._pin.nonLinearEffects(self.pmodel, self.pdata, q, qd))
        qdd = np.zeros(N_AXES)
        free = ~held
        if free.any():
            qdd[free] = np.linalg.solve(M[np.ix_(free, free)], applied[free] - nle[free])
        return qdd

    def _make_state(self) -> ArmState:
        pos = self.q.copy()
        vel = self.qd.copy()
        if self.position_noise_std > 0:
            pos += self._rng.normal(0.0, self.position_noise_std, N_AXES)
        if self.velocity_noise_std > 0:
            vel += self._rng.normal(0.0, self.velocity_noise_std, N_AXES)
        at_limit = (self.q >= self._q_max - AT_LIMIT_TOLERANCE) | (self.q <= self._q_min + AT_LIMIT_TOLERANCE)
        return ArmState(
            position=pos,
            velocity=vel,
            effort=self.tau.copy(),
            stamp=self.time,
            powered=self._powered.copy(),
            brake_on=self._brake.copy(),
            at_limit=at_limit,
        )


class SimBackend(Backend):
    """The ``sim`` backend: :class:`ArmPhysics` advanced by the servo loop's ``dt`` each cycle.

    Args:
        model: The :class:`pa10_kinematics.Pa10Model`.
        q0: ``(7,)`` initial joint angles [rad] (default the model's ready pose).
        **physics: Keyword arguments of :class:`ArmPhysics` (friction, noise, seed, ...).
    """

    name = 'sim'

    def __init__(self, model, q0: object = None, **physics: object) -> None:
        self.model = model
        self.q0 = np.asarray(model.ready_pose if q0 is None else q0, dtype=float)
        self._physics_kwargs = physics
        self.physics: ArmPhysics | None = None
        self._open = False

    def open(self) -> ArmState:
        """Create (or restart) the physics at ``q0``; servos off, brakes on."""
        try:
            self.physics = ArmPhysics(self.model, self.q0, **self._physics_kwargs)  # type: ignore[arg-type]
        except (ValueError, ImportError) as exc:
            raise BackendError(f'sim backend: {exc}') from exc
        self._open = True
        return self.physics.state

    def exchange(self, command: AxisCommand, dt: float) -> ArmState:
        """Advance the physics by ``dt`` [s] under ``command``; never raises for a bad ``dt``."""
        if self.physics is None or not self._open:
            raise BackendError('sim backend: exchange() before open()')
        if not math.isfinite(dt) or dt <= 0.0:
            return self.physics.state
        return self.physics.step(command, dt)

    def close(self) -> None:
        """Engage the brakes and stop; safe to call twice."""
        if self.physics is not None and self._open:
            cmd = AxisCommand.hold(brakes=True)
            cmd.servo_on[:] = False
            self.physics.step(cmd, self.physics.integration_dt)
        self._open = False
