"""The PA10 robot model as data: presets, limits and dynamic parameter sets.

Values come from ``config/pa10_model.yaml`` (installed in ``share/pa10_kinematics``), which follows
``pa10_model.md``. Nothing else in the suite writes a length, a limit or a mass as a literal.

Example:
    >>> m = load_model()                       # pa10_7c, thesis dynamics
    >>> m2 = load_model('pa10_choreonoid', d_ew=0.49, velocity_limits=[0.5] * 7)
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np
import yaml

from pa10_kinematics.errors import ModelError

N_JOINTS = 7

#: Names of the scalar length overrides accepted by :func:`load_model` [m].
LENGTH_NAMES = ('d_bs', 'd_se', 'd_ew', 'd_wf')

#: DH twist angles α_i of pa10_model.md 1.1 [rad] (standard, distal DH; a_i = 0).
DH_ALPHA = np.array([-np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, 0.0])


def _model_file() -> str:
    """Return the path of the installed model YAML, falling back to the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = os.path.join(get_package_share_directory('pa10_kinematics'), 'pa10_model.yaml')
        if os.path.isfile(path):
            return path
    except Exception:  # noqa: BLE001 - no ament index (plain pip install or source tree)
        pass
    here = os.path.dirname(os.path.abspath(__file__))
    for candidate in (
        os.path.join(here, 'config', 'pa10_model.yaml'),
        os.path.join(os.path.dirname(here), 'config', 'pa10_model.yaml'),
    ):
        if os.path.isfile(candidate):
            return candidate
    raise ModelError('pa10_model.yaml not found (neither in share/pa10_kinematics nor beside the sources)')


@lru_cache(maxsize=8)
def _read_yaml(path: str) -> dict[str, Any]:
    with open(path, encoding='utf-8') as f:
        data = yaml.safe_load(f)
    if not isinstance(data, dict) or 'presets' not in data:
        raise ModelError(f'{path}: not a PA10 model file (no "presets" section)')
    return data


@dataclasses.dataclass(frozen=True)
class DynamicParameters:
    """One named set of rigid-body parameters of the seven moving links.

    Attributes:
        name: Set name (e.g. ``'thesis'``).
        provenance: Where the numbers come from.
        warnings: Known defects of the set, kept visible.
        masses: ``(7,)`` link masses [kg].
        com: ``(7, 3)`` centres of mass in the standard-DH link frames i [m].
        inertia_perp: ``(7,)`` inertia about the centre of mass, perpendicular to the joint axis [kg·m²].
        inertia_par: ``(7,)`` inertia about the centre of mass, along the link's own joint axis [kg·m²].
        valid_export: Physically valid replacement of a defective link tensor: ``{'link': i (1-based),
            'inertia_par': value, 'armature': value}``, or ``None``.
        payload_mass: Point payload at the flange [kg].
        payload_com: Payload centre of mass in the flange frame [m].
    """

    name: str
    provenance: str
    warnings: tuple[str, ...]
    masses: np.ndarray
    com: np.ndarray
    inertia_perp: np.ndarray
    inertia_par: np.ndarray
    valid_export: Mapping[str, float] | None = None
    payload_mass: float = 0.0
    payload_com: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    def inertia_tensors(self) -> np.ndarray:
        """Return the ``(7, 3, 3)`` inertia tensors about each centre of mass, in DH link frame i.

        The symmetry axis u of link i is its own joint axis, z of frame i-1, which in frame i is
        ``[0, sin α_i, cos α_i]``.
        """
        out = np.empty((N_JOINTS, 3, 3))
        for i in range(N_JOINTS):
            u = np.array([0.0, math.sin(DH_ALPHA[i]), math.cos(DH_ALPHA[i])])
            u[np.abs(u) < 1e-15] = 0.0
            uu = np.outer(u, u)
            out[i] = self.inertia_perp[i] * (np.eye(3) - uu) + self.inertia_par[i] * uu
        return out


@dataclasses.dataclass(frozen=True)
class Pa10Model:
    """Kinematic and dynamic description of one PA10 (see pa10_model.md).

    Attributes:
        name: Preset name.
        d_bs, d_se, d_ew, d_wf: Base→shoulder, shoulder→elbow, elbow→wrist, wrist→flange [m].
        joint_names: ROS joint names, in DH order.
        q_min, q_max: ``(7,)`` joint position limits [rad].
        velocity_limits, acceleration_limits, jerk_limits: ``(7,)`` per-joint limits [rad/s, rad/s², rad/s³].
        effort_limits: ``(7,)`` joint torque limits [N·m].
        rated_motor_torques: ``(7,)`` rated motor torques (ARCNET scaling) [N·m].
        ready_pose: ``(7,)`` a named bent pose away from singularities [rad].
        tool: ``(4, 4)`` fixed transform flange → tool centre point.
        gravity: ``(3,)`` gravity in the base frame [m/s²].
        dynamics: The active dynamic parameter set.
    """

    name: str
    d_bs: float
    d_se: float
    d_ew: float
    d_wf: float
    joint_names: tuple[str, ...]
    base_frame: str
    flange_frame: str
    q_min: np.ndarray
    q_max: np.ndarray
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    jerk_limits: np.ndarray
    effort_limits: np.ndarray
    rated_motor_torques: np.ndarray
    ready_pose: np.ndarray
    tool: np.ndarray
    gravity: np.ndarray
    dynamics: DynamicParameters
    description: str = ''

    @property
    def dh_d(self) -> np.ndarray:
        """``(7,)`` DH offsets d_i [m] (pa10_model.md 1.1)."""
        return np.array([0.0, 0.0, self.d_se, 0.0, self.d_ew, 0.0, 0.0])

    @property
    def dh_alpha(self) -> np.ndarray:
        """``(7,)`` DH twists α_i [rad]."""
        return DH_ALPHA.copy()

    @property
    def reach(self) -> float:
        """Largest shoulder→wrist distance d_se + d_ew [m]."""
        return self.d_se + self.d_ew

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Return a boolean ``(7,)`` mask of joints inside ``[q_min + margin, q_max - margin]``."""
        q = np.asarray(q, dtype=float)
        return (q >= self.q_min + margin) & (q <= self.q_max - margin)

    def replace(self, **changes: Any) -> Pa10Model:
        """Return a copy with some fields replaced (lengths, limits, tool, ...)."""
        return dataclasses.replace(self, **changes)


def _vector(name: str, value: Any, n: int = N_JOINTS, positive: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelError(f'{name}: expected {n} numbers, got {value!r}') from exc
    if arr.shape != (n,):
        raise ModelError(f'{name}: expected shape ({n},), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ModelError(f'{name}: values must be finite, got {arr.tolist()}')
    if positive and np.any(arr <= 0):
        raise ModelError(f'{name}: values must be > 0, got {arr.tolist()}')
    arr.setflags(write=False)
    return arr


def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ModelError(f'{name}: expected a number, got {value!r}') from exc
    if not math.isfinite(v) or v <= 0:
        raise ModelError(f'{name}: must be a finite number > 0, got {value!r}')
    return v


def pose_matrix(xyz: Sequence[float], quat_xyzw: Sequence[float]) -> np.ndarray:
    """Return the 4×4 homogeneous transform of a translation and a unit quaternion (x, y, z, w)."""
    p = _vector('xyz', xyz, 3)
    qv = _vector('quat_xyzw', quat_xyzw, 4)
    norm = float(np.linalg.norm(qv))
    if abs(norm - 1.0) > 1e-6:
        raise ModelError(f'quat_xyzw must be a unit quaternion, got norm {norm:.6g}')
    x, y, z, w = qv / norm
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = p
    return T


def available_presets(path: str | None = None) -> tuple[str, ...]:
    """Names of the presets in the model file."""
    return tuple(_read_yaml(path or _model_file())['presets'])


def available_dynamic_sets(path: str | None = None) -> tuple[str, ...]:
    """Names of the dynamic parameter sets in the model file."""
    return tuple(_read_yaml(path or _model_file()).get('dynamic_parameter_sets', {}))


def load_dynamic_parameters(
    name: str = 'thesis',
    path: str | None = None,
    payload_mass: float = 0.0,
    payload_com: Sequence[float] = (0.0, 0.0, 0.0),
) -> DynamicParameters:
    """Load a named dynamic parameter set.

    Args:
        name: Set name in the model file's ``dynamic_parameter_sets``.
        path: Model file, default the installed ``pa10_model.yaml``. A file holding only
            ``dynamic_parameter_sets`` is accepted too.
        payload_mass: Point mass at the flange [kg], ≥ 0.
        payload_com: Payload centre of mass in the flange frame [m].

    Raises:
        ModelError: unknown set, missing or malformed values.
    """
    path = path or _model_file()
    with open(path, encoding='utf-8') as f:
        data = yaml.safe_load(f) or {}
    sets = data.get('dynamic_parameter_sets', {})
    if name not in sets:
        raise ModelError(f'unknown dynamic parameter set {name!r}; available: {sorted(sets)}')
    s = sets[name]
    try:
        masses = _vector(f'{name}.masses', s['masses'], positive=True)
        com = np.asarray(s['com'], dtype=float)
        if com.shape != (N_JOINTS, 3) or not np.all(np.isfinite(com)):
            raise ModelError(f'{name}.com: expected 7 finite [x, y, z] rows, got shape {com.shape}')
        com.setflags(write=False)
        perp = _vector(f'{name}.inertia_perp', s['inertia_perp'], positive=True)
        par = _vector(f'{name}.inertia_par', s['inertia_par'], positive=True)
    except KeyError as exc:
        raise ModelError(f'dynamic parameter set {name!r} lacks {exc.args[0]!r}') from exc
    pm = float(payload_mass)
    if not math.isfinite(pm) or pm < 0:
        raise ModelError(f'payload_mass must be finite and >= 0, got {payload_mass!r}')
    return DynamicParameters(
        name=name,
        provenance=str(s.get('provenance', '')).strip(),
        warnings=tuple(str(w).strip() for w in s.get('warnings', [])),
        masses=masses,
        com=com,
        inertia_perp=perp,
        inertia_par=par,
        valid_export=s.get('valid_export'),
        payload_mass=pm,
        payload_com=_vector('payload_com', payload_com, 3),
    )


_OVERRIDABLE = (
    'd_bs', 'd_se', 'd_ew', 'd_wf', 'q_min', 'q_max', 'velocity_limits', 'acceleration_limits',
    'jerk_limits', 'effort_limits', 'rated_motor_torques', 'ready_pose', 'tool', 'gravity',
    'dynamics', 'payload_mass', 'payload_com', 'position_limits_deg',
)


def load_model(preset: str = 'pa10_7c', path: str | None = None, **overrides: Any) -> Pa10Model:
    """Load a PA10 model preset, with per-value overrides.

    Args:
        preset: ``'pa10_7c'`` (default) or ``'pa10_choreonoid'`` (or any preset in ``path``).
        path: Model YAML file; default the installed ``share/pa10_kinematics/pa10_model.yaml``.
        **overrides: Any of ``d_bs, d_se, d_ew, d_wf`` [m]; ``q_min, q_max`` [rad] or
            ``position_limits_deg`` (symmetric, deg); ``velocity_limits, acceleration_limits,
            jerk_limits, effort_limits, rated_motor_torques, ready_pose`` (7 values, SI); ``tool``
            (4×4 flange→TCP transform); ``gravity`` (3 values); ``dynamics`` (set name);
            ``payload_mass`` [kg] and ``payload_com`` [m, flange frame].

    Returns:
        An immutable :class:`Pa10Model`.

    Raises:
        ModelError: unknown preset or override name, or an invalid value (a ``ValueError``).
    """
    path = path or _model_file()
    data = _read_yaml(path)
    presets = data['presets']
    if preset not in presets:
        raise ModelError(f'unknown preset {preset!r}; available: {sorted(presets)}')
    unknown = sorted(set(overrides) - set(_OVERRIDABLE))
    if unknown:
        raise ModelError(f'unknown override(s) {unknown}; allowed: {sorted(_OVERRIDABLE)}')
    p = presets[preset]
    lengths = {k: _positive(k, overrides.get(k, p['lengths'][k])) for k in LENGTH_NAMES}
    lim_deg = _vector('position_limits_deg', overrides.get('position_limits_deg', p['position_limits_deg']),
                      positive=True)
    q_max = _vector('q_max', overrides.get('q_max', np.radians(lim_deg)))
    q_min = _vector('q_min', overrides.get('q_min', -np.radians(lim_deg)))
    if np.any(q_min >= q_max):
        raise ModelError(f'q_min must be < q_max for every joint, got {q_min.tolist()} / {q_max.tolist()}')
    if 'tool' in overrides:
        tool = np.asarray(overrides['tool'], dtype=float)
        if tool.shape != (4, 4) or not np.all(np.isfinite(tool)):
            raise ModelError(f'tool: expected a finite 4x4 transform, got shape {tool.shape}')
        R = tool[:3, :3]
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise ModelError('tool: rotation part is not a proper rotation matrix')
    else:
        t = p.get('tool_offset', {})
        tool = pose_matrix(t.get('xyz', [0, 0, 0]), t.get('quat_xyzw', [0, 0, 0, 1]))
    tool.setflags(write=False)
    ready = overrides.get('ready_pose', np.radians(p['ready_pose_deg']))
    dyn = load_dynamic_parameters(
        overrides.get('dynamics', p.get('dynamics', 'thesis')), path,
        payload_mass=overrides.get('payload_mass', 0.0),
        payload_com=overrides.get('payload_com', (0.0, 0.0, 0.0)),
    )
    return Pa10Model(
        name=preset,
        description=str(p.get('description', '')).strip(),
        joint_names=tuple(p['joint_names']),
        base_frame=p['base_frame'],
        flange_frame=p['flange_frame'],
        q_min=q_min,
        q_max=q_max,
        velocity_limits=_vector('velocity_limits', overrides.get('velocity_limits', p['velocity_limits']),
                                positive=True),
        acceleration_limits=_vector('acceleration_limits',
                                    overrides.get('acceleration_limits', p['acceleration_limits']), positive=True),
        jerk_limits=_vector('jerk_limits', overrides.get('jerk_limits', p['jerk_limits']), positive=True),
        effort_limits=_vector('effort_limits', overrides.get('effort_limits', p['effort_limits']), positive=True),
        rated_motor_torques=_vector('rated_motor_torques',
                                    overrides.get('rated_motor_torques', p['rated_motor_torques']), positive=True),
        ready_pose=_vector('ready_pose', ready),
        tool=tool,
        gravity=_vector('gravity', overrides.get('gravity', p['gravity']), 3),
        dynamics=dyn,
        **lengths,
    )


@lru_cache(maxsize=1)
def default_model() -> Pa10Model:
    """The default model (``pa10_7c``, thesis dynamics), loaded once."""
    return load_model()
