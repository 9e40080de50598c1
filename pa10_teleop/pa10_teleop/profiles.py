"""The Omni drivers' topic families (docs/phantom_omni.md, "Driver families"), ROS-free.

One :class:`Profile` per family says which topics carry what, in which frame and unit, at which
rate and with which stamps. The simulator publishes through a profile and the bridge reads through
the same one, so the conversions below exist once:

* :func:`to_profile` / :func:`from_profile`: a stylus pose in ``omni_base`` (m) ↔ what the family
  publishes (its axes, its unit, the omni_msgs orientation quirk);
* :func:`vector_to_profile` / :func:`vector_from_profile`: a linear velocity or a force.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pa10_teleop.omni_model import C_BASE_HD, R_BASE_DRV, rot_z

#: The omni_msgs family publishes R_hd · Rz(-90°) as the pose orientation (docs/phantom_omni.md).
OMNI_MSGS_ORIENTATION_CORRECTION = rot_z(-0.5 * np.pi)


@dataclasses.dataclass(frozen=True)
class Profile:
    """One driver family's conventions (its topic names are in ``pa10_msgs_py.names.OMNI_PROFILE_TOPICS``).

    Attributes:
        name: ``crtk``, ``saw``, ``omni_msgs`` or ``geomagic_control``.
        frame_id: ``header.frame_id`` of the pose.
        axes: ``R_profile←base`` (3, 3).
        length_unit: Metres per published length unit (1e-3 for mm).
        velocity_unit: Metres per published velocity unit per second.
        rate: The driver's publish rate [Hz].
        sample_stamps: True when stamps are the servo sample time, false when they are the
            publish time.
        force_frame: ``header.frame_id`` of the force for the device (its axes are ``axes``).
    """

    name: str
    frame_id: str
    axes: np.ndarray
    length_unit: float
    velocity_unit: float
    rate: float
    sample_stamps: bool
    force_frame: str


_HD = C_BASE_HD.T
_DRV = R_BASE_DRV.T
PROFILES: dict[str, Profile] = {
    'crtk': Profile('crtk', 'omni_base', np.eye(3), 1.0, 1.0, 500.0, True, 'omni_base'),
    'saw': Profile('saw', 'base', _HD, 1.0, 1.0, 500.0, True, 'omni_hd'),
    'omni_msgs': Profile('omni_msgs', 'map', _DRV, 1.0, 1e-3, 1000.0, False, 'omni_drv'),
    'geomagic_control': Profile('geomagic_control', 'world', _HD, 1e-3, 1e-3, 100.0, False, 'omni_hd'),
}


def profile(name: str) -> Profile:
    """The profile called ``name``.

    Raises:
        ValueError: unknown name (the message lists the known ones).
    """
    if name not in PROFILES:
        raise ValueError(f'unknown input profile {name!r}; known: {sorted(PROFILES)}')
    return PROFILES[name]


def to_profile(prof: Profile, p_base: np.ndarray, R_base: np.ndarray,
               length_unit: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Stylus pose in ``omni_base`` [m] → the profile's published position and rotation.

    Args:
        length_unit: Override of ``prof.length_unit`` (the omni_msgs ``units: m`` trap publishes km).
    """
    unit = prof.length_unit if length_unit is None else length_unit
    A = prof.axes
    if prof.name == 'omni_msgs':  # the quirk: orientation in omni_hd axes, turned by -90° about z
        R = C_BASE_HD.T @ R_base @ C_BASE_HD @ OMNI_MSGS_ORIENTATION_CORRECTION
    else:
        R = A @ R_base @ A.T
    return A @ np.asarray(p_base, dtype=float) / unit, R


#: Metres per unit of a pose unit name (the bridge's ``pose_unit``).
LENGTH_UNITS = {'m': 1.0, 'mm': 1e-3, 'km': 1e3}


def from_profile(prof: Profile, p: np.ndarray, R: np.ndarray,
                 length_unit: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The profile's published pose → stylus pose in ``omni_base`` [m] (inverse of :func:`to_profile`).

    Args:
        length_unit: Override of ``prof.length_unit`` [m per published unit] (an omni_msgs driver set
            to ``units: m`` publishes km).
    """
    A = prof.axes
    if prof.name == 'omni_msgs':
        R_hd = R @ OMNI_MSGS_ORIENTATION_CORRECTION.T
        R_base = C_BASE_HD @ R_hd @ C_BASE_HD.T
    else:
        R_base = A.T @ R @ A
    unit = prof.length_unit if length_unit is None else length_unit
    return A.T @ np.asarray(p, dtype=float) * unit, R_base


def vector_to_profile(prof: Profile, v_base: np.ndarray, unit: float = 1.0) -> np.ndarray:
    """A vector in ``omni_base`` → the profile's axes, divided by ``unit`` (e.g. ``velocity_unit``)."""
    return prof.axes @ np.asarray(v_base, dtype=float) / unit


def vector_from_profile(prof: Profile, v: np.ndarray, unit: float = 1.0) -> np.ndarray:
    """A vector in the profile's axes, times ``unit`` → ``omni_base``."""
    return prof.axes.T @ np.asarray(v, dtype=float) * unit
