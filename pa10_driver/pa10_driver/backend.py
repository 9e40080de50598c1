"""The hardware boundary: one small interface with simulated, real (ARCNET) and mock implementations.

The servo loop (one thread, 2 ms cycle) calls, every cycle, :meth:`Backend.exchange` with the
per-axis command it computed and receives the arm state back. That matches the PA10 controller,
which takes one motion command per cycle and answers each with angle, speed, torque and status.

Units: rad, rad/s, N·m (joint side). Axis order: S1 S2 S3 E1 E2 W1 W2.
"""

from __future__ import annotations

import abc
import dataclasses
import enum

import numpy as np

N_AXES = 7


class AxisMode(enum.IntEnum):
    """What the controller does with one axis's value (the ARCNET servo command word)."""

    SPEED = 0  # value is a joint speed [rad/s]; the servo's own velocity loop tracks it
    TORQUE = 1  # value is a joint torque [N·m]


@dataclasses.dataclass
class AxisCommand:
    """One cycle's command for all axes.

    Attributes:
        mode: ``(7,)`` of :class:`AxisMode` (speed or torque per axis).
        value: ``(7,)`` speed [rad/s] or torque [N·m] per axis, already limited by the servo loop.
        servo_on: Servo power per axis.
        brake_on: Brake engaged per axis (an engaged brake locks the axis whatever the value).
    """

    mode: np.ndarray
    value: np.ndarray
    servo_on: np.ndarray
    brake_on: np.ndarray

    @classmethod
    def hold(cls, brakes: bool = True) -> AxisCommand:
        """Servos on, speed mode, zero speed; brakes engaged unless ``brakes`` is false."""
        return cls(
            mode=np.full(N_AXES, AxisMode.SPEED, dtype=int),
            value=np.zeros(N_AXES),
            servo_on=np.ones(N_AXES, dtype=bool),
            brake_on=np.full(N_AXES, brakes, dtype=bool),
        )


@dataclasses.dataclass
class ArmState:
    """What the backend measured in one cycle.

    Attributes:
        position, velocity, effort: ``(7,)`` joint angle [rad], speed [rad/s], torque [N·m].
        stamp: Backend time of the measurement [s] (monotonic clock of the backend).
        powered: Servo power on, per axis.
        brake_on: Brake engaged, per axis (as reported, or as commanded where not reported).
        alarm_codes: ``(7,)`` servo alarm code per axis (0 = none), ARCNET encoding.
        comm_alarm_code: Communication-CPU alarm code (0 = none).
        at_limit: ``(7,)`` the axis reports reaching a position limit.
        fault: Text of an active fault (missed replies, alarm, protocol error), or ''.
        missed: The backend did not get a fresh measurement this cycle (values are the last known).
    """

    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    stamp: float = 0.0
    powered: np.ndarray = dataclasses.field(default_factory=lambda: np.ones(N_AXES, dtype=bool))
    brake_on: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(N_AXES, dtype=bool))
    alarm_codes: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(N_AXES, dtype=int))
    comm_alarm_code: int = 0
    at_limit: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(N_AXES, dtype=bool))
    fault: str = ''
    missed: bool = False


class BackendError(RuntimeError):
    """The backend cannot run (cannot open the interface, the controller does not answer at start)."""


class Backend(abc.ABC):
    """A PA10 as the servo loop sees it.

    Lifecycle: :meth:`open` (connect; servos may stay off, brakes on) → :meth:`exchange` once per
    cycle → :meth:`close` (brakes on, servos off, disconnect). :meth:`exchange` must never block
    much longer than one cycle and never raise for a transient fault: it reports faults in
    :attr:`ArmState.fault` and keeps the last known state, so that the loop can brake and report.
    """

    #: Name used in parameters and in driver_state ("sim", "arcnet", "mock").
    name: str = 'backend'

    @abc.abstractmethod
    def open(self) -> ArmState:
        """Connect and return the initial state. Raises :class:`BackendError` if impossible."""

    @abc.abstractmethod
    def exchange(self, command: AxisCommand, dt: float) -> ArmState:
        """Apply ``command`` for this cycle and return the measured state.

        Args:
            command: The per-axis command.
            dt: Time since the previous exchange [s] (the nominal cycle on the first call).
        """

    def clear_alarms(self) -> None:  # noqa: B027 - optional
        """Try to clear latched alarms (ARCNET alarm clear per axis). Default: nothing to clear."""

    @abc.abstractmethod
    def close(self) -> None:
        """Brake, power off and disconnect. Safe to call twice."""
