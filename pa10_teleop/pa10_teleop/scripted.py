"""Scripted operator motions for the simulated Omni (docs/phantom_omni.md, "Scripts"), ROS-free.

A script is what the operator's hand does: a target pose of the stylus over time (gimbal centre in
``omni_base`` [m], orientation ``R_base←stylus``) and the buttons it holds. The simulator's hand
follows it through a spring-damper coupling; tests and the bridge can sample the same function to
know the intended path exactly. Every script has ``position(t)``, ``rotation(t)``, ``buttons(t)``
and ``duration`` (after which it holds its last pose). Times in s from the script's start.
"""

from __future__ import annotations

import dataclasses
import math
import random
from collections.abc import Sequence

import numpy as np

from pa10_teleop.omni_model import OmniGeometry, fk, rot_x, rot_y, rot_z

#: A button press: ``(button 1 or 2, start [s], duration [s])``.
Press = tuple[int, float, float]
_I3 = np.eye(3)
_I3.setflags(write=False)


def min_jerk(tau: float) -> float:
    """Minimum-jerk blend 0 → 1 over ``tau`` ∈ [0, 1] (clamped outside)."""
    tau = min(1.0, max(0.0, tau))
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


def buttons_at(presses: Sequence[Press], t: float) -> tuple[bool, bool]:
    """Button states ``(button1, button2)`` at ``t`` from a list of presses."""
    b = [False, False]
    for button, start, duration in presses:
        if start <= t < start + duration:
            b[button - 1] = True
    return b[0], b[1]


@dataclasses.dataclass(frozen=True)
class Script:
    """Base: a constant pose at ``centre`` with identity orientation, and scripted presses."""

    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    presses: tuple[Press, ...] = ()

    duration = 0.0

    def position(self, t: float) -> np.ndarray:  # noqa: ARG002 - the same signature as the others
        """Gimbal-centre target at ``t`` [m], (3,)."""
        return np.array(self.centre, dtype=float)

    def rotation(self, t: float) -> np.ndarray:  # noqa: ARG002
        """Stylus orientation target at ``t`` (3, 3)."""
        return _I3

    def buttons(self, t: float) -> tuple[bool, bool]:
        """``(button1, button2)`` held at ``t``."""
        return buttons_at(self.presses, t)


@dataclasses.dataclass(frozen=True)
class HoldScript(Script):
    """``hold``: stationary at ``centre`` (the noise floor; the bridge must not drift)."""


@dataclasses.dataclass(frozen=True)
class CircleScript(Script):
    """``pa10_circle``: a circle in the y-z plane, counter-clockwise seen from +x, from ``centre + (0, r, 0)``.

    Attributes:
        radius: [m], default 50 mm (maps onto the E1 circle with scale 4).
        period: One turn [s].
        turns: Turns to draw, then hold at the end point; 0 = forever.
    """

    radius: float = 0.050
    period: float = 10.0
    turns: float = 0.0

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Time of the drawn turns [s] (0: forever)."""
        return self.turns * self.period

    def position(self, t: float) -> np.ndarray:
        """Point of the circle at ``t``."""
        if self.turns > 0:
            t = min(t, self.duration)
        a = 2.0 * math.pi * t / self.period
        cx, cy, cz = self.centre
        return np.array([cx, cy + self.radius * math.cos(a), cz + self.radius * math.sin(a)])


@dataclasses.dataclass(frozen=True)
class AxisSinesScript(Script):
    """``axis_sines``: along x, then y, then z: 0 → +2·amplitude → 0 as amplitude·(1 − cos(2πt/period))."""

    amplitude: float = 0.020
    period: float = 3.0

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Three axes, one period each [s]."""
        return 3.0 * self.period

    def position(self, t: float) -> np.ndarray:
        """The offset on the active axis."""
        p = np.array(self.centre, dtype=float)
        if 0.0 <= t < self.duration:
            axis = int(t // self.period)
            p[axis] += self.amplitude * (1.0 - math.cos(2.0 * math.pi * (t - axis * self.period) / self.period))
        return p


@dataclasses.dataclass(frozen=True)
class Figure8Script(Script):
    """``figure8``: x = a sin(0.5πt), y = a sin(πt) (the tracking and latency path)."""

    amplitude: float = 0.040

    def position(self, t: float) -> np.ndarray:
        """The point of the figure of eight."""
        cx, cy, cz = self.centre
        return np.array([cx + self.amplitude * math.sin(0.5 * math.pi * t),
                         cy + self.amplitude * math.sin(math.pi * t), cz])


@dataclasses.dataclass(frozen=True)
class ClutchRatchetScript(Script):
    """``clutch_ratchet``: engage (button 2 for 0.4 s), then ``strokes`` times: +stroke along x in
    ``move_time``, clutch (button 1 held), return, release. Expected robot travel:
    strokes · stroke · scale, and none while clutched."""

    stroke: float = 0.060
    move_time: float = 2.0
    strokes: int = 3
    engage_at: float = 0.5
    #: Start of the first stroke.
    first: float = 1.5

    @property
    def cycle(self) -> float:
        """One stroke: out, 0.2 s, clutch, 0.3 s, back, 0.3 s, release, 0.4 s [s]."""
        return 2.0 * self.move_time + 1.2

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Until the last release [s]."""
        return self.first + self.strokes * self.cycle

    def _phase(self, t: float) -> tuple[int, float]:
        k = int((t - self.first) // self.cycle)
        return k, t - self.first - k * self.cycle

    def position(self, t: float) -> np.ndarray:
        """Out along +x while engaged, back while clutched."""
        p = np.array(self.centre, dtype=float)
        if t < self.first or t >= self.duration:
            return p
        _, u = self._phase(t)
        back = u - (self.move_time + 0.5)  # the return starts 0.3 s after the clutch
        p[0] += self.stroke * (min_jerk(u / self.move_time) - min_jerk(back / self.move_time))
        return p

    def buttons(self, t: float) -> tuple[bool, bool]:
        """Button 2 pressed to engage; button 1 held over each return stroke."""
        b1, b2 = buttons_at(self.presses, t)
        if self.engage_at <= t < self.engage_at + 0.4:
            b2 = True
        if self.first <= t < self.duration:
            _, u = self._phase(t)
            if self.move_time + 0.2 <= u < 2.0 * self.move_time + 0.8:  # released 0.4 s before the next
                b1 = True
        return b1, b2


@dataclasses.dataclass(frozen=True)
class BoundaryProbeScript(Script):
    """``boundary_probe``: from the centre along +x, -x, +y, -y, +z, -z at ``speed`` to ``beyond`` past
    the workspace box (half extents ``extent``), and back."""

    extent: tuple[float, float, float] = (0.035, 0.080, 0.060)
    beyond: float = 0.020
    speed: float = 0.050

    def _legs(self) -> list[tuple[int, float, float]]:
        legs = []
        for axis in range(3):
            for sign in (1.0, -1.0):
                d = self.extent[axis] + self.beyond
                legs.append((axis, sign * d, 2.0 * d / self.speed))
        return legs

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Six legs out and back [s]."""
        return sum(leg[2] for leg in self._legs())

    def position(self, t: float) -> np.ndarray:
        """Triangle profile (out at ``speed``, back at ``speed``) on the active axis."""
        p = np.array(self.centre, dtype=float)
        for axis, d, length in self._legs():
            if t < length:
                frac = 1.0 - abs(2.0 * t / length - 1.0)
                p[axis] += d * frac
                return p
            t -= length
        return p


@dataclasses.dataclass(frozen=True)
class OrientationSweepScript(Script):
    """``orientation_sweep``: yaw (z), pitch (y), roll (x) in turn, ±amplitude at ``frequency``."""

    amplitude: float = math.radians(30.0)
    frequency: float = 0.2

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Three axes, one period each [s]."""
        return 3.0 / self.frequency

    def rotation(self, t: float) -> np.ndarray:
        """Rotation about the active axis."""
        if not 0.0 <= t < self.duration:
            return _I3
        period = 1.0 / self.frequency
        axis = int(t // period)
        a = self.amplitude * math.sin(2.0 * math.pi * self.frequency * (t - axis * period))
        return (rot_z, rot_y, rot_x)[axis](a)


@dataclasses.dataclass(frozen=True)
class FreeformScript(Script):
    """``freeform``: minimum-jerk moves between random waypoints (position in the box ``extent``,
    orientation within ``max_angle`` of identity), each at most ``max_speed`` on average, plus a
    physiological tremor (8-12 Hz, 0.1-0.3 mm). Deterministic from ``seed``."""

    extent: tuple[float, float, float] = (0.030, 0.060, 0.050)
    max_speed: float = 0.05
    max_angle: float = math.radians(15.0)
    waypoints: int = 8
    seed: int = 1
    tremor: bool = True

    def __post_init__(self) -> None:
        rng = random.Random(self.seed)
        pts = [np.array(self.centre, dtype=float)]
        angles = [np.zeros(3)]
        times = [0.0]
        for _ in range(self.waypoints):
            p = np.array(self.centre) + np.array([rng.uniform(-e, e) for e in self.extent])
            a = np.array([rng.uniform(-self.max_angle, self.max_angle) for _ in range(3)])
            # minimum jerk peaks at 1.875 × the mean speed
            dt = max(0.5, 1.875 * float(np.linalg.norm(p - pts[-1])) / self.max_speed)
            pts.append(p)
            angles.append(a)
            times.append(times[-1] + dt)
        tremor = (rng.uniform(8.0, 12.0), rng.uniform(1e-4, 3e-4), rng.uniform(0, 2 * math.pi))
        object.__setattr__(self, '_pts', pts)
        object.__setattr__(self, '_angles', angles)
        object.__setattr__(self, '_times', times)
        object.__setattr__(self, '_tremor', tremor)

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Time of the last waypoint [s]."""
        return self._times[-1]  # type: ignore[attr-defined]

    def _blend(self, t: float, values: list) -> np.ndarray:
        times = self._times  # type: ignore[attr-defined]
        if t >= times[-1]:
            return values[-1]
        k = max(0, int(np.searchsorted(times, t, side='right')) - 1)
        s = min_jerk((t - times[k]) / (times[k + 1] - times[k]))
        return values[k] + s * (values[k + 1] - values[k])

    def position(self, t: float) -> np.ndarray:
        """Waypoint path plus tremor on y and z."""
        p = self._blend(t, self._pts).copy()  # type: ignore[attr-defined]
        if self.tremor:
            f, a, ph = self._tremor  # type: ignore[attr-defined]
            p[1] += a * math.sin(2 * math.pi * f * t + ph)
            p[2] += a * math.cos(2 * math.pi * 1.13 * f * t + ph)
        return p

    def rotation(self, t: float) -> np.ndarray:
        """Blended ZYX angles (yaw, pitch, roll) of the waypoints."""
        a = self._blend(t, self._angles)  # type: ignore[attr-defined]
        return rot_z(a[0]) @ rot_y(a[1]) @ rot_x(a[2])


@dataclasses.dataclass(frozen=True)
class InkwellStartScript(Script):
    """``inkwell_start``: in the inkwell (q = 0, 15°, -36°, 0, 45°, 0) for ``rest`` s, then a 2 s
    minimum-jerk lift-off to ``centre`` (the simulator reports homed after 1 s in the inkwell)."""

    rest: float = 1.5
    lift: float = 2.0
    geometry: OmniGeometry = OmniGeometry()

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Rest plus lift-off [s]."""
        return self.rest + self.lift

    def _inkwell(self) -> tuple[np.ndarray, np.ndarray]:
        q = np.radians([0.0, 15.0, -36.0, 0.0, 45.0, 0.0])
        return fk(q, self.geometry)

    def position(self, t: float) -> np.ndarray:
        """From the inkwell to the centre."""
        p0, _ = self._inkwell()
        s = min_jerk((t - self.rest) / self.lift)
        return p0 + s * (np.array(self.centre) - p0)

    def rotation(self, t: float) -> np.ndarray:
        """The inkwell orientation, blended to identity about the pitch axis."""
        s = min_jerk((t - self.rest) / self.lift)
        _, R0 = self._inkwell()
        pitch = math.atan2(-R0[2, 0], R0[0, 0])
        return rot_y((1.0 - s) * pitch)


@dataclasses.dataclass(frozen=True)
class ReplayScript(Script):
    """``replay``: recorded stylus poses at their sample times (a CSV of 4×4 transforms or a bag),
    linearly interpolated in position, nearest sample in orientation."""

    times: tuple[float, ...] = (0.0,)
    positions: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0),)
    rotations: tuple[np.ndarray, ...] = (_I3,)

    @property
    def duration(self) -> float:  # type: ignore[override]
        """Last sample time [s]."""
        return self.times[-1]

    def position(self, t: float) -> np.ndarray:
        """Interpolated recorded position."""
        p = np.asarray(self.positions)
        return np.array([np.interp(t, self.times, p[:, i]) for i in range(3)])

    def rotation(self, t: float) -> np.ndarray:
        """The recorded orientation nearest in time."""
        k = int(np.clip(np.searchsorted(self.times, t), 0, len(self.times) - 1))
        return np.asarray(self.rotations[k])


def load_replay_csv(path: str) -> ReplayScript:
    """Read a replay CSV: one row per sample, ``t`` [s] then the 16 values of the 4×4 transform
    (row major, metres) of the stylus in ``omni_base``; a header row is skipped. Times restart at 0.

    Raises:
        ValueError: a row without 17 numbers, or times that do not increase.
    """
    rows = []
    with open(path, encoding='utf-8') as f:
        for n, line in enumerate(f):
            parts = [x for x in line.replace(',', ' ').split() if x]
            if not parts:
                continue
            try:
                vals = [float(x) for x in parts]
            except ValueError:
                if n == 0:
                    continue  # header
                raise ValueError(f'{path}:{n + 1}: not a number') from None
            if len(vals) != 17:
                raise ValueError(f'{path}:{n + 1}: expected t and 16 transform values, got {len(vals)} values')
            rows.append(vals)
    if not rows:
        raise ValueError(f'{path}: no samples')
    data = np.array(rows)
    t = data[:, 0] - data[0, 0]
    if np.any(np.diff(t) <= 0):
        raise ValueError(f'{path}: sample times must increase')
    T = data[:, 1:].reshape(-1, 4, 4)
    return ReplayScript(times=tuple(t), positions=tuple(map(tuple, T[:, :3, 3])), rotations=tuple(T[:, :3, :3]))


SCRIPTS = {
    'hold': HoldScript, 'pa10_circle': CircleScript, 'axis_sines': AxisSinesScript, 'figure8': Figure8Script,
    'clutch_ratchet': ClutchRatchetScript, 'boundary_probe': BoundaryProbeScript,
    'orientation_sweep': OrientationSweepScript, 'freeform': FreeformScript, 'inkwell_start': InkwellStartScript,
    'replay': ReplayScript,
}


def make_script(name: str, **kwargs) -> Script:
    """Return the script called ``name`` with its fields from ``kwargs`` (unknown fields are ignored).

    Raises:
        ValueError: unknown name (the message lists the known ones).
    """
    if name not in SCRIPTS:
        raise ValueError(f'unknown script {name!r}; known: {sorted(SCRIPTS)}')
    cls = SCRIPTS[name]
    fields = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in kwargs.items() if k in fields})
