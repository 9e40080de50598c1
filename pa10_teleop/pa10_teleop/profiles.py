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
    """One driver family's interface.

    Attributes:
        name: ``crtk``, ``saw``, ``omni_msgs`` or ``geomagic_control``.
        pose_topic, twist_topic, joints_topic: Stylus pose (PoseStamped), velocity (TwistStamped;
            '' when the family has none), joint states.
        button_topics: One ``sensor_msgs/Joy`` topic per button (one message per edge,
            ``buttons=[state]``), or a single topic carrying ``buttons=[button1, button2]``.
        force_topic: The force input (``geometry_msgs/WrenchStamped``, N).
        frame_id: ``header.frame_id`` of the pose.
        axes: ``R_profile←base`` (3, 3).
        length_unit: Metres per published length unit (1e-3 for mm).
        velocity_unit: Metres per published velocity unit per second.
        rate: The driver's publish rate [Hz].
        sample_stamps: True when stamps are the servo sample time, false when they are the
            publish time.
        joints_family: Convention of the joint states (``saw``, ``omni_msgs``, ``geomagic_control``).
    """

    name: str
    pose_topic: str
    twist_topic: str
    joints_topic: str
    button_topics: tuple[str, ...]
    force_topic: str
    frame_id: str
    axes: np.ndarray
    length_unit: float
    velocity_unit: float
    rate: float
    sample_stamps: bool
    joints_family: str

    @property
    def combined_buttons(self) -> bool:
        """True when one Joy carries both buttons."""
        return len(self.button_topics) == 1


_HD = C_BASE_HD.T
_DRV = R_BASE_DRV.T
PROFILES: dict[str, Profile] = {
    'crtk': Profile('crtk', 'omni/measured_cp', 'omni/measured_cv', 'omni/measured_js',
                    ('omni/button1', 'omni/button2'), 'omni/servo_cf', 'omni_base', np.eye(3), 1.0, 1.0,
                    500.0, True, 'crtk'),
    'saw': Profile('saw', 'arm/measured_cp', 'arm/measured_cv', 'arm/measured_js', ('arm/button1', 'arm/button2'),
                   'arm/servo_cf', 'base', _HD, 1.0, 1.0, 500.0, True, 'saw'),
    'omni_msgs': Profile('omni_msgs', 'phantom/pose', 'phantom/twist', 'phantom/joint_states',
                         ('phantom/button_joy',), 'phantom/force_feedback_wrench', 'map', _DRV, 1.0, 1e-3,
                         1000.0, False, 'omni_msgs'),
    'geomagic_control': Profile('geomagic_control', 'Geomagic/pose', '', 'Geomagic/joint_states',
                                ('Geomagic/button',), 'Geomagic/force_feedback_wrench', 'world', _HD, 1e-3, 1e-3,
                                100.0, False, 'geomagic_control'),
}
#: saw's button interfaces after their 2025 rename (front = button 1, back = button 2).
SAW_RENAMED_BUTTONS = ('arm/front', 'arm/back')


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


def from_profile(prof: Profile, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The profile's published pose → stylus pose in ``omni_base`` [m] (inverse of :func:`to_profile`)."""
    A = prof.axes
    if prof.name == 'omni_msgs':
        R_hd = R @ OMNI_MSGS_ORIENTATION_CORRECTION.T
        R_base = C_BASE_HD @ R_hd @ C_BASE_HD.T
    else:
        R_base = A.T @ R @ A
    return A.T @ np.asarray(p, dtype=float) * prof.length_unit, R_base


def vector_to_profile(prof: Profile, v_base: np.ndarray, unit: float = 1.0) -> np.ndarray:
    """A vector in ``omni_base`` → the profile's axes, divided by ``unit`` (e.g. ``velocity_unit``)."""
    return prof.axes @ np.asarray(v_base, dtype=float) / unit


def vector_from_profile(prof: Profile, v: np.ndarray, unit: float = 1.0) -> np.ndarray:
    """A vector in the profile's axes, times ``unit`` → ``omni_base``."""
    return prof.axes.T @ np.asarray(v, dtype=float) * unit
