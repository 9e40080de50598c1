"""Equations of motion of the PA10, ``τ = B(q) q̈ + C(q, q̇) q̇ + g(q)`` (pa10_model.md section 7).

Two independent implementations of one interface, :class:`Dynamics`:

* :class:`ThesisDynamics`: the thesis's Lagrange formulation in numpy (pa10_model.md 7.1). ``B`` from
  the Jacobians of every link's centre of mass, ``C`` in Christoffel form from the **exact** partial
  derivatives ``∂B/∂q_k`` (derivatives of the Jacobians, no finite differences), ``g`` from the
  centre-of-mass Jacobians. It also offers the thesis's own ``h_ijk`` form of ``C``, which gives the
  same vector ``C q̇`` but a matrix for which ``Ḃ − 2C`` is not skew-symmetric.
* :class:`PinocchioDynamics`: pinocchio's RNEA, CRBA, Coriolis matrix, generalized gravity and ABA on
  a model built by :func:`pa10_kinematics.urdf.pinocchio_model` from the same model data.

Frames and units: every vector is in ``pa10_base_link``; joint order S1 S2 S3 E1 E2 W1 W2; q [rad],
q̇ [rad/s], q̈ [rad/s²], τ [N·m], B [kg·m²], energies [J]. Centres of mass are given in the standard-DH
link frames (pa10_model.md 7.2); a payload is a point mass at ``payload_com`` in the flange frame.

No rclpy here (core module).
"""

from __future__ import annotations

import abc
import dataclasses
import math
from typing import Any

import numpy as np

from pa10_kinematics.errors import InputError
from pa10_kinematics.kinematics import check_q, frames
from pa10_kinematics.model import N_JOINTS, DynamicParameters, Pa10Model, load_dynamic_parameters, load_model

#: Names accepted by :func:`load_dynamics` for the implementation.
IMPLEMENTATIONS = ('pinocchio', 'thesis')

_IDX = np.arange(N_JOINTS)
#: ``_LO[k, j] = min(j, k)``, ``_HI[k, j] = max(j, k)``: index tables of the Jacobian derivative.
_LO = np.minimum.outer(_IDX, _IDX)
_HI = np.maximum.outer(_IDX, _IDX)
#: ``_UPPER[k, j] = k < j``: axis j moves with joint k.
_UPPER = _IDX[:, None] < _IDX[None, :]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis, written out (``np.cross`` costs several times more)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _skew(v: np.ndarray) -> np.ndarray:
    """``(..., 3)`` → ``(..., 3, 3)`` matrices ``[v]×`` with ``[v]× w = v × w``."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def check_vector(v: object, name: str) -> np.ndarray:
    """Return ``v`` as a finite ``(7,)`` float array.

    Raises:
        InputError: wrong shape or a non-finite value (a ``ValueError`` whose message names ``name``).
    """
    if type(v) is np.ndarray and v.shape == (N_JOINTS,) and v.dtype == np.float64 and math.isfinite(v.sum()):
        return v  # fast path for the control loop: already a finite float vector
    return check_q(v, name)


def scaled_parameters(params: DynamicParameters, mass_factor: float) -> DynamicParameters:
    """Return ``params`` with every link mass and inertia scaled by ``mass_factor`` (a density error).

    Centres of mass and the payload are unchanged; the name and provenance record the scaling. Used
    to give a controller a deliberately wrong model (E4 robustness).

    Raises:
        InputError: ``mass_factor`` not finite and > 0.
    """
    f = float(mass_factor)
    if not math.isfinite(f) or f <= 0:
        raise InputError(f'mass_factor must be finite and > 0, got {mass_factor!r}')
    return dataclasses.replace(
        params,
        name=f'{params.name}*{f:g}',
        provenance=f'{params.provenance} Masses and inertias scaled by {f:g}.',
        masses=params.masses * f,
        inertia_perp=params.inertia_perp * f,
        inertia_par=params.inertia_par * f,
    )


class Dynamics(abc.ABC):
    """Joint-space equations of motion ``τ = B(q) q̈ + C(q, q̇) q̇ + g(q)`` of one PA10 model.

    Every public method validates its arrays (shape ``(7,)``, finite) and raises
    :class:`pa10_kinematics.errors.InputError` (a ``ValueError``) with a message naming the bad
    argument. ``_``-prefixed twins skip the checks for callers that validated already (control loop).

    Attributes:
        model: The :class:`Pa10Model` (lengths, limits, gravity, the dynamic parameter set).
    """

    #: Implementation name (``'thesis'`` or ``'pinocchio'``).
    implementation: str = ''

    def __init__(self, model: Pa10Model | None = None) -> None:
        self.model = model if model is not None else load_model()
        self.gravity_vector = np.asarray(self.model.gravity, dtype=float)

    # --- parameter set ------------------------------------------------------------------------

    @property
    def parameters(self) -> DynamicParameters:
        """The dynamic parameter set in use (name, provenance, warnings, masses, payload)."""
        return self.model.dynamics

    @property
    def parameter_set(self) -> str:
        """Name of the parameter set (e.g. ``'thesis'``)."""
        return self.model.dynamics.name

    @property
    def provenance(self) -> str:
        """Where the parameter set's numbers come from."""
        return self.model.dynamics.provenance

    @property
    def warnings(self) -> tuple[str, ...]:
        """Known defects of the parameter set."""
        return self.model.dynamics.warnings

    def describe(self) -> dict[str, Any]:
        """A JSON-friendly summary: implementation, preset, parameter set, provenance, payload."""
        p = self.parameters
        return {
            'implementation': self.implementation,
            'preset': self.model.name,
            'parameter_set': p.name,
            'provenance': p.provenance,
            'warnings': list(p.warnings),
            'payload_mass': p.payload_mass,
            'payload_com': [float(v) for v in p.payload_com],
        }

    # --- checked public interface ----------------------------------------------------------------

    def mass_matrix(self, q: object) -> np.ndarray:
        """Joint-space inertia matrix ``B(q)``, ``(7, 7)`` symmetric [kg·m²]."""
        return self._mass_matrix(check_vector(q, 'q'))

    def coriolis_matrix(self, q: object, qd: object) -> np.ndarray:
        """Coriolis and centrifugal matrix ``C(q, q̇)``, ``(7, 7)`` [N·m·s/rad], with ``Ḃ − 2C`` skew."""
        return self._coriolis_matrix(check_vector(q, 'q'), check_vector(qd, 'qd'))

    def coriolis_vector(self, q: object, qd: object) -> np.ndarray:
        """``C(q, q̇) q̇``, ``(7,)`` [N·m]."""
        return self._coriolis_vector(check_vector(q, 'q'), check_vector(qd, 'qd'))

    def gravity(self, q: object) -> np.ndarray:
        """Gravity torques ``g(q)``, ``(7,)`` [N·m] (the torques that hold the arm still at ``q``)."""
        return self._gravity(check_vector(q, 'q'))

    def inverse_dynamics(self, q: object, qd: object, qdd: object) -> np.ndarray:
        """Joint torques ``τ = B q̈ + C q̇ + g``, ``(7,)`` [N·m]."""
        return self._inverse_dynamics(check_vector(q, 'q'), check_vector(qd, 'qd'), check_vector(qdd, 'qdd'))

    def forward_dynamics(self, q: object, qd: object, tau: object) -> np.ndarray:
        """Joint accelerations ``q̈ = B⁻¹ (τ − C q̇ − g)``, ``(7,)`` [rad/s²]."""
        return self._forward_dynamics(check_vector(q, 'q'), check_vector(qd, 'qd'), check_vector(tau, 'tau'))

    def kinetic_energy(self, q: object, qd: object) -> float:
        """Kinetic energy ``½ q̇ᵀ B(q) q̇`` [J]."""
        qd = check_vector(qd, 'qd')
        return 0.5 * float(qd @ self._mass_matrix(check_vector(q, 'q')) @ qd)

    def potential_energy(self, q: object) -> float:
        """Gravitational potential energy ``−Σ m_i gᵀ p_ci`` [J], zero level at the base frame origin."""
        return self._potential_energy(check_vector(q, 'q'))

    def total_energy(self, q: object, qd: object) -> float:
        """Kinetic plus potential energy [J]."""
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

    # --- implementation hooks -----------------------------------------------------------------------

    @abc.abstractmethod
    def _mass_matrix(self, q: np.ndarray) -> np.ndarray: ...

    @abc.abstractmethod
    def _coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...

    @abc.abstractmethod
    def _gravity(self, q: np.ndarray) -> np.ndarray: ...

    @abc.abstractmethod
    def _potential_energy(self, q: np.ndarray) -> float: ...

    def _coriolis_vector(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return self._coriolis_matrix(q, qd) @ qd

    def _inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        return self._mass_matrix(q) @ qdd + self._coriolis_vector(q, qd) + self._gravity(q)

    def _forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        rhs = tau - self._coriolis_vector(q, qd) - self._gravity(q)
        return np.linalg.solve(self._mass_matrix(q), rhs)


@dataclasses.dataclass(frozen=True)
class _Bodies:
    """Per-body kinematic quantities at one configuration (bodies: links 1..7, then the payload)."""

    z: np.ndarray  # (7, 3) joint axes z_0..z_6 [-]
    jp: np.ndarray  # (nb, 7, 3) linear COM Jacobians, jp[b, j] = column j [m/rad]
    jo: np.ndarray  # (nb, 7, 3) angular Jacobians, jo[b, j] = column j [-]
    inertia: np.ndarray  # (nb, 3, 3) inertia about the COM in the base frame [kg·m²]
    pc: np.ndarray  # (nb, 3) COM positions [m]
    mask: np.ndarray  # (nb, 7) joint j moves body b


class ThesisDynamics(Dynamics):
    """The thesis's Lagrange model (pa10_model.md 7.1) in numpy.

    ``B(q) = Σ_i m_i J_P^(i)ᵀ J_P^(i) + J_O^(i)ᵀ R_i I_i R_iᵀ J_O^(i)`` over the seven links (and the
    payload as a point mass moving with link 7), Christoffel ``C`` from the exact ``∂B/∂q_k``, and
    ``g_i = −Σ_j m_j gᵀ J_P,i^(j)``. The exact derivative of a centre-of-mass Jacobian column uses
    ``∂(z_j × (p − p_j))/∂q_k = z_min(j,k) × J_P,max(j,k)`` and ``∂z_j/∂q_k = z_k × z_j`` (k < j).

    Args:
        model: Robot model (default ``pa10_7c`` with the ``thesis`` set). The raw link tensors are
            used as given (the defective link-1 tensor included; its dynamics equal the valid
            export plus armature).
    """

    implementation = 'thesis'

    def __init__(self, model: Pa10Model | None = None) -> None:
        super().__init__(model)
        dyn = self.model.dynamics
        tensors = dyn.inertia_tensors()
        com = np.asarray(dyn.com, dtype=float)
        masses = list(dyn.masses)
        if dyn.payload_mass > 0:
            # The payload: a point mass rigidly attached to link 7, given in the flange frame.
            masses.append(dyn.payload_mass)
            tensors = np.concatenate((tensors, np.zeros((1, 3, 3))))
            com = np.concatenate((com, np.asarray(dyn.payload_com, dtype=float)[None]))
        self._masses = np.asarray(masses, dtype=float)
        self._tensors = tensors
        self._com = com
        nb = len(masses)
        #: Index of the frame (in :func:`frames`' output) each body's COM is given in.
        self._frame_index = np.array([i + 1 for i in range(N_JOINTS)] + [8] * (nb - N_JOINTS))
        n_moving = np.array([min(i + 1, N_JOINTS) for i in range(nb)])
        self._mask = _IDX[None, :] < n_moving[:, None]

    # --- kinematics ---------------------------------------------------------------------------

    def _bodies(self, q: np.ndarray) -> _Bodies:
        F = frames(q, self.model)
        z = F[:N_JOINTS, :3, 2]
        o = F[:N_JOINTS, :3, 3]
        Fb = F[self._frame_index]
        R = Fb[:, :3, :3]
        pc = np.einsum('bij,bj->bi', R, self._com) + Fb[:, :3, 3]
        mask = self._mask[:, :, None]
        jp = _cross(z[None], pc[:, None, :] - o[None]) * mask
        jo = np.broadcast_to(z[None], jp.shape) * mask
        inertia = R @ self._tensors @ np.swapaxes(R, 1, 2)
        return _Bodies(z=z, jp=jp, jo=jo, inertia=inertia, pc=pc, mask=self._mask)

    def com_jacobians(self, q: object) -> tuple[np.ndarray, np.ndarray]:
        """Centre-of-mass Jacobians of every body, base frame.

        Returns:
            ``(J_P, J_O)``, each ``(nb, 3, 7)`` (nb = 7 links, plus 1 with a payload); column j of
            body i is zero for joints that do not move it.
        """
        b = self._bodies(check_vector(q, 'q'))
        return np.swapaxes(b.jp, 1, 2), np.swapaxes(b.jo, 1, 2)

    def com_positions(self, q: object) -> np.ndarray:
        """``(nb, 3)`` centres of mass of the links (and the payload) in the base frame [m]."""
        return self._bodies(check_vector(q, 'q')).pc

    # --- equations of motion ------------------------------------------------------------------

    def _mass_matrix_from(self, b: _Bodies) -> np.ndarray:
        B = np.einsum('b,bia,bja->ij', self._masses, b.jp, b.jp)
        B += np.einsum('bia,bac,bjc->ij', b.jo, b.inertia, b.jo)
        return 0.5 * (B + B.T)

    def _mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return self._mass_matrix_from(self._bodies(q))

    def _partials_from(self, b: _Bodies) -> np.ndarray:
        z = b.z
        # d jp[b, j] / d q_k = z_min(j,k) × jp[b, max(j,k)]  (zero where the body does not move).
        djp = _cross(z[_LO][None], b.jp[:, _HI])  # (nb, k, j, 3)
        # d jo[b, j] / d q_k = z_k × z_j for k < j (and j moving the body).
        djo = _cross(z[:, None, :], z[None, :, :]) * _UPPER[:, :, None]  # (k, j, 3)
        djo = djo[None] * b.mask[:, None, :, None]
        # d (R I Rᵀ) / d q_k = S_k I − I S_k for joints k that move the body.
        S = _skew(z)  # (k, 3, 3)
        SI = np.einsum('kac,bcd->bkad', S, b.inertia)
        dI = (SI + np.swapaxes(SI, 2, 3)) * b.mask[:, :, None, None]  # S I − I S = S I + (S I)ᵀ (Sᵀ = −S)
        A = np.einsum('b,bia,bkja->kij', self._masses, b.jp, djp)
        A += np.einsum('bia,bac,bkjc->kij', b.jo, b.inertia, djo)
        D = A + np.swapaxes(A, 1, 2)
        D += np.einsum('bia,bkac,bjc->kij', b.jo, dI, b.jo)
        return D

    def mass_matrix_partials(self, q: object) -> np.ndarray:
        """Exact partial derivatives of ``B``: ``D[k, i, j] = ∂b_ij/∂q_k``, ``(7, 7, 7)`` [kg·m²/rad]."""
        return self._partials_from(self._bodies(check_vector(q, 'q')))

    def mass_matrix_derivative(self, q: object, qd: object) -> np.ndarray:
        """Time derivative ``Ḃ = Σ_k ∂B/∂q_k q̇_k``, ``(7, 7)`` [kg·m²/s] (exact)."""
        qd = check_vector(qd, 'qd')
        return np.einsum('kij,k->ij', self.mass_matrix_partials(q), qd)

    @staticmethod
    def _christoffel(D: np.ndarray, qd: np.ndarray) -> np.ndarray:
        # c_ij = Σ_k ½ (∂b_ij/∂q_k + ∂b_ik/∂q_j − ∂b_jk/∂q_i) q̇_k, with D[k, i, j] = ∂b_ij/∂q_k.
        t1 = np.einsum('kij,k->ij', D, qd)
        t2 = np.einsum('jik,k->ij', D, qd)
        t3 = np.einsum('ijk,k->ij', D, qd)
        return 0.5 * (t1 + t2 - t3)

    def _coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return self._christoffel(self._partials_from(self._bodies(q)), qd)

    def coriolis_matrix_thesis(self, q: object, qd: object) -> np.ndarray:
        """The thesis's ``C`` from ``h_ijk = ∂b_ij/∂q_k − ½ ∂b_jk/∂q_i``: ``c_ij = Σ_k h_ijk q̇_k``.

        Same ``C q̇`` as :meth:`coriolis_matrix`, but ``Ḃ − 2C`` is in general **not** skew-symmetric.
        """
        q, qd = check_vector(q, 'q'), check_vector(qd, 'qd')
        D = self._partials_from(self._bodies(q))
        return np.einsum('kij,k->ij', D, qd) - 0.5 * np.einsum('ijk,k->ij', D, qd)

    def _gravity_from(self, b: _Bodies) -> np.ndarray:
        return -np.einsum('b,a,bia->i', self._masses, self.gravity_vector, b.jp)

    def _gravity(self, q: np.ndarray) -> np.ndarray:
        return self._gravity_from(self._bodies(q))

    def _potential_energy(self, q: np.ndarray) -> float:
        pc = self._bodies(q).pc
        return -float(self._masses @ (pc @ self.gravity_vector))

    def _inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        b = self._bodies(q)
        C = self._christoffel(self._partials_from(b), qd)
        return self._mass_matrix_from(b) @ qdd + C @ qd + self._gravity_from(b)

    def _forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        b = self._bodies(q)
        C = self._christoffel(self._partials_from(b), qd)
        return np.linalg.solve(self._mass_matrix_from(b), tau - C @ qd - self._gravity_from(b))


class PinocchioDynamics(Dynamics):
    """pinocchio's rigid-body algorithms on a model built from the same model data.

    ``inverse_dynamics`` is RNEA, ``mass_matrix`` CRBA (symmetrised), ``coriolis_matrix``
    ``computeCoriolisMatrix``, ``gravity`` ``computeGeneralizedGravity``, ``forward_dynamics`` ABA.

    Args:
        model: Robot model (default ``pa10_7c`` with the ``thesis`` set).
        valid_tensors: Build with the physically valid link-1 tensor plus S1 armature instead of the
            raw tensor (identical dynamics; see :func:`pa10_kinematics.urdf.pinocchio_model`).
    """

    implementation = 'pinocchio'

    def __init__(self, model: Pa10Model | None = None, valid_tensors: bool = False) -> None:
        super().__init__(model)
        import pinocchio as pin

        from pa10_kinematics.urdf import pinocchio_model

        self._pin = pin
        self.pin_model = pinocchio_model(self.model, valid_tensors=valid_tensors, with_payload=True)
        self.pin_data = self.pin_model.createData()
        self._lower = np.tril_indices(N_JOINTS, -1)

    def _mass_matrix(self, q: np.ndarray) -> np.ndarray:
        M = self._pin.crba(self.pin_model, self.pin_data, q).copy()
        M[self._lower] = M.T[self._lower]  # crba fills the upper triangle only
        return M

    def _coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return self._pin.computeCoriolisMatrix(self.pin_model, self.pin_data, q, qd).copy()

    def _coriolis_vector(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        pin = self._pin
        h = pin.nonLinearEffects(self.pin_model, self.pin_data, q, qd)
        return h - pin.computeGeneralizedGravity(self.pin_model, self.pin_data, q)

    def _gravity(self, q: np.ndarray) -> np.ndarray:
        return self._pin.computeGeneralizedGravity(self.pin_model, self.pin_data, q).copy()

    def _inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        return self._pin.rnea(self.pin_model, self.pin_data, q, qd, qdd).copy()

    def _forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return self._pin.aba(self.pin_model, self.pin_data, q, qd, tau).copy()

    def nonlinear_effects(self, q: object, qd: object) -> np.ndarray:
        """``C(q, q̇) q̇ + g(q)``, ``(7,)`` [N·m] (pinocchio ``nonLinearEffects``)."""
        q, qd = check_vector(q, 'q'), check_vector(qd, 'qd')
        return self._pin.nonLinearEffects(self.pin_model, self.pin_data, q, qd).copy()

    def _potential_energy(self, q: np.ndarray) -> float:
        return float(self._pin.computePotentialEnergy(self.pin_model, self.pin_data, q))

    def kinetic_energy(self, q: object, qd: object) -> float:
        """Kinetic energy [J] (pinocchio ``computeKineticEnergy``)."""
        q, qd = check_vector(q, 'q'), check_vector(qd, 'qd')
        return float(self._pin.computeKineticEnergy(self.pin_model, self.pin_data, q, qd))


def load_dynamics(
    implementation: str = 'pinocchio',
    parameter_set: str = 'thesis',
    *,
    preset: str = 'pa10_7c',
    model: Pa10Model | None = None,
    payload_mass: float = 0.0,
    payload_com: object = (0.0, 0.0, 0.0),
    parameter_file: str | None = None,
    mass_factor: float = 1.0,
) -> Dynamics:
    """Build one implementation of the equations of motion for a named parameter set.

    Args:
        implementation: ``'pinocchio'`` (fast; the control path) or ``'thesis'`` (numpy Lagrange).
        parameter_set: Name in ``dynamic_parameter_sets`` (default ``'thesis'``).
        preset: Length preset, used when ``model`` is not given.
        model: Use this model's lengths, limits and gravity (its parameter set is replaced by
            ``parameter_set``).
        payload_mass: Point payload at the flange [kg], ≥ 0.
        payload_com: Payload centre of mass in the flange frame [m], ``(3,)``.
        parameter_file: A YAML file with ``dynamic_parameter_sets`` (default the model file).
        mass_factor: Scale every mass and inertia (a deliberately wrong model), default 1.

    Raises:
        InputError: unknown implementation or a bad ``mass_factor``.
        pa10_kinematics.errors.ModelError: unknown parameter set or bad payload (both ``ValueError``).
    """
    if implementation not in IMPLEMENTATIONS:
        raise InputError(f'unknown dynamics implementation {implementation!r}; available: {list(IMPLEMENTATIONS)}')
    base = model if model is not None else load_model(preset)
    params = load_dynamic_parameters(parameter_set, parameter_file, payload_mass=payload_mass,
                                     payload_com=tuple(np.asarray(payload_com, dtype=float).tolist()))
    if mass_factor != 1.0:
        params = scaled_parameters(params, mass_factor)
    m = base.replace(dynamics=params)
    return ThesisDynamics(m) if implementation == 'thesis' else PinocchioDynamics(m)
