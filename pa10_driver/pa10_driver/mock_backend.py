"""A trivial backend for unit tests of the servo loop and the safety logic (style.md 2).

Speed-mode axes integrate the commanded speed exactly, torque-mode axes stand still, braked axes
stand still; every command is recorded. Faults are injected by setting attributes. No rclpy.
"""

from __future__ import annotations

import numpy as np

from pa10_driver.backend import N_AXES, ArmState, AxisCommand, AxisMode, Backend


class MockBackend(Backend):
    """Ideal arm: ``q += v·dt`` on free speed-mode axes.

    Args:
        q0: ``(7,)`` initial angles [rad].

    Attributes:
        commands: Every :class:`AxisCommand` received, in order.
        fault: Text reported as ``ArmState.fault`` (inject a fault by setting it).
        alarm_codes: ``(7,)`` alarm codes reported.
        missed: Report ``missed=True`` (values unchanged).
    """

    name = 'mock'

    def __init__(self, q0: object = None) -> None:
        self.q = np.zeros(N_AXES) if q0 is None else np.array(q0, dtype=float)
        self.qd = np.zeros(N_AXES)
        self.commands: list[AxisCommand] = []
        self.fault = ''
        self.alarm_codes = np.zeros(N_AXES, dtype=int)
        self.missed = False
        self.cleared = 0
        self.closed = False
        self.time = 0.0

    def _state(self, cmd: AxisCommand | None = None) -> ArmState:
        brake = np.ones(N_AXES, dtype=bool) if cmd is None else np.asarray(cmd.brake_on, dtype=bool)
        return ArmState(position=self.q.copy(), velocity=self.qd.copy(), effort=np.zeros(N_AXES),
                        stamp=self.time, brake_on=brake.copy(), alarm_codes=self.alarm_codes.copy(),
                        fault=self.fault, missed=self.missed)

    def open(self) -> ArmState:
        """Return the initial state."""
        return self._state()

    def exchange(self, command: AxisCommand, dt: float) -> ArmState:
        """Record ``command`` and integrate it for ``dt`` [s]."""
        self.commands.append(command)
        self.time += dt
        if self.missed:
            return self._state(command)
        free = ~np.asarray(command.brake_on, dtype=bool) & np.asarray(command.servo_on, dtype=bool)
        speed = free & (np.asarray(command.mode) == AxisMode.SPEED)
        self.qd = np.where(speed, command.value, 0.0)
        self.q = self.q + self.qd * dt
        return self._state(command)

    def clear_alarms(self) -> None:
        """Clear the injected alarms and fault."""
        self.cleared += 1
        self.alarm_codes[:] = 0
        self.fault = ''

    def close(self) -> None:
        """Mark closed."""
        self.closed = True
