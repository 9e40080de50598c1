"""What the simulated Omni publishes, per output profile and with its faults (ROS-free).

:class:`SimOutput` turns each device :class:`~pa10_teleop.omni_device.Reading` into one
:class:`Frame`: the pose, velocity and joints in the profile's axes and units, the button events
(edges, optional bounce, the omni_msgs toggles), and the faults of docs/phantom_omni.md ("The
simulator": ``encoders_zero``, ``uncalibrated``, ``stream_stop``, ``dropout``, ``nan_sample``,
``button_stuck``, ``glitch``, ``millimetres``, ``duplicate_stamp``). The node converts frames to messages.
"""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np

from pa10_teleop.mapping import log_so3
from pa10_teleop.omni_device import Reading
from pa10_teleop.omni_model import OmniGeometry, driver_joint_positions, position_jacobian
from pa10_teleop.profiles import Profile, to_profile, vector_to_profile

FAULTS = ('none', 'encoders_zero', 'uncalibrated', 'stream_stop', 'dropout', 'nan_sample', 'button_stuck', 'glitch',
          'millimetres', 'duplicate_stamp')


@dataclasses.dataclass(frozen=True)
class Fault:
    """One injected fault: ``name`` (one of :data:`FAULTS`) from script time ``time`` [s] for
    ``duration`` [s] (0: until the end; for ``nan_sample``, ``glitch`` and ``duplicate_stamp`` one sample)."""

    name: str
    time: float = 0.0
    duration: float = 0.0

    def active(self, t: float) -> bool:
        """The fault is active at script time ``t``."""
        return t >= self.time and (self.duration <= 0.0 or t < self.time + self.duration)


def parse_faults(items: list[str]) -> tuple[Fault, ...]:
    """``['glitch@2', 'stream_stop@5+0.3']`` → faults (``name@time+duration``, duration optional).

    Raises:
        ValueError: a malformed item or an unknown fault (the message lists the known ones).
    """
    out = []
    for item in items:
        if not item or item == 'none':
            continue
        name, _, when = item.partition('@')
        t, _, d = when.partition('+')
        if name not in FAULTS:
            raise ValueError(f'faults: unknown fault {name!r}; known: {list(FAULTS)}')
        try:
            out.append(Fault(name, float(t or 0.0), float(d or 0.0)))
        except ValueError:
            raise ValueError(f'faults: {item!r} is not "name@time+duration"') from None
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Output options (the node's parameters).

    Attributes:
        faults: The injected faults.
        fault_button: The button ``button_stuck`` holds down.
        glitch_probability: Per sample, a one-sample jump of 10-50 mm on one axis.
        bounce: 1-3 extra toggles at every button edge.
        omni_msgs_toggle: omni_msgs state flags toggle on each press (fsuarez6) instead of following
            the buttons (stevens).
        omni_msgs_units_m: the omni_msgs ``units: m`` trap (the pose comes out in km).
        seed: Random seed.
    """

    faults: tuple[Fault, ...] = ()
    fault_button: int = 2
    glitch_probability: float = 0.0
    bounce: bool = False
    omni_msgs_toggle: bool = True
    omni_msgs_units_m: bool = False
    seed: int = 0


@dataclasses.dataclass
class Frame:
    """One publication in the profile's axes and units.

    Attributes:
        position, rotation: The stylus pose (3,), (3, 3).
        velocity, angular: Linear velocity (profile velocity unit) and angular velocity [rad/s], (3,).
        joints: (6,) [rad] in the profile's convention; effort (6,) [mN·m] (saw) or None.
        buttons: Button events to publish now, each ``(index, state)`` (index 1/2) or, for a combined
            topic, ``(0, (b1, b2))``.
        flags: omni_msgs ``(locked, close_gripper)`` when they changed, else None.
        duplicate_stamp: Publish with the previous sample's stamp.
        homed: The device reports itself calibrated.
    """

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular: np.ndarray
    joints: np.ndarray
    effort: np.ndarray | None
    buttons: list
    flags: tuple[bool, bool] | None
    duplicate_stamp: bool
    homed: bool


class SimOutput:
    """Per-profile publication with faults (module docstring)."""

    def __init__(self, prof: Profile, cfg: SimConfig, geometry: OmniGeometry) -> None:
        self.prof, self.cfg, self.geo = prof, cfg, geometry
        self.rng = random.Random(cfg.seed + 17)
        self.buttons = (False, False)
        self.flags = (False, False)
        self.R_prev: np.ndarray | None = None
        self.t_prev = 0.0
        self.last_position: np.ndarray | None = None
        self.done: set[Fault] = set()
        self.homed = not any(f.name == 'uncalibrated' for f in cfg.faults)

    def fault_active(self, t: float, name: str) -> bool:
        """A fault called ``name`` is active at script time ``t``."""
        return any(f.name == name and f.active(t) for f in self.cfg.faults)

    def publishing(self, t: float) -> bool:
        """False while ``stream_stop`` or ``dropout`` holds the stream."""
        return not (self.fault_active(t, 'stream_stop') or self.fault_active(t, 'dropout'))

    def encoders_zero(self, t: float) -> bool:
        """``encoders_zero`` is active (the device model reads its actuated joints as zero)."""
        return self.fault_active(t, 'encoders_zero')

    def _one_shot(self, t: float, name: str) -> bool:
        """A one-sample fault fires once at its time (or every sample of its duration)."""
        for f in self.cfg.faults:
            if f.name != name or t < f.time:
                continue
            if f.duration > 0:
                if f.active(t):
                    return True
            elif f not in self.done:
                self.done.add(f)
                return True
        return False

    def _button_events(self, t: float, b: tuple[bool, bool]) -> list:
        """Events for a change of the held buttons: ``(i, state)`` per button, or ``(0, (b1, b2))`` on a
        combined topic; with ``bounce``, the change flickers 1-3 times before it settles."""
        c = self.cfg
        if self.fault_active(t, 'button_stuck'):
            b = (True, b[1]) if c.fault_button == 1 else (b[0], True)
        if b == self.buttons:
            return []
        prev, self.buttons = self.buttons, b
        changed = [i for i in (1, 2) if b[i - 1] != prev[i - 1]]
        seq = [b]
        if c.bounce:
            seq = [b, prev] * self.rng.randint(1, 3) + [b]
        if self.prof.name == 'omni_msgs':
            self._omni_msgs_flags([i for i in changed if b[i - 1]])
        if self.prof.name in ('omni_msgs', 'geomagic_control'):
            return [(0, s) for s in seq]
        return [(i, s[i - 1]) for s in seq for i in changed]

    def _omni_msgs_flags(self, pressed: list[int]) -> None:
        """fsuarez6: a grey press toggles close_gripper, a white press toggles locked; stevens: momentary."""
        if self.cfg.omni_msgs_toggle:
            locked, close = self.flags
            if 2 in pressed:
                locked = not locked
            if 1 in pressed:
                close = not close
            self.flags = (locked, close)
        else:
            self.flags = (self.buttons[1], self.buttons[0])

    def frame(self, t: float, r: Reading, script_buttons: tuple[bool, bool]) -> Frame:
        """The publication for reading ``r`` at script time ``t`` [s]."""
        prof = self.prof
        p = r.position.copy()
        if self.rng.random() < self.cfg.glitch_probability or self._one_shot(t, 'glitch'):
            p[self.rng.randrange(3)] += self.rng.choice((-1.0, 1.0)) * self.rng.uniform(0.010, 0.050)
        unit = 1e3 if prof.name == 'omni_msgs' and self.cfg.omni_msgs_units_m else None
        if self.fault_active(t, 'millimetres'):
            unit = prof.length_unit * 1e-3
        pos, rot = to_profile(prof, p, r.rotation, unit)
        if prof.name == 'geomagic_control' and self.last_position is not None \
                and np.max(np.abs(pos - self.last_position)) > 5.0:
            pos = self.last_position  # the driver's own glitch filter (mm)
        self.last_position = pos
        if self._one_shot(t, 'nan_sample'):
            pos = np.full(3, math.nan)
        v_base = r.driver_velocity if prof.name in ('omni_msgs', 'geomagic_control') else r.velocity
        angular = np.zeros(3)
        if self.R_prev is not None and r.t > self.t_prev:
            angular = prof.axes @ log_so3(r.rotation @ self.R_prev.T) / (r.t - self.t_prev)
        self.R_prev, self.t_prev = r.rotation, r.t
        family = 'saw' if prof.name in ('crtk', 'saw') else prof.name
        effort = None
        if prof.name == 'saw':  # OpenHaptics joint torques τ = Jᵀ F, in mN·m
            effort = np.concatenate([position_jacobian(r.q, self.geo).T @ r.force * 1e3, np.zeros(3)])
        flags_before = self.flags
        events = self._button_events(t, script_buttons)
        return Frame(pos, rot, vector_to_profile(prof, v_base, prof.velocity_unit), angular,
                     driver_joint_positions(r.q, family), effort, events,
                     self.flags if self.flags != flags_before else None, self._one_shot(t, 'duplicate_stamp'),
                     self.homed)
