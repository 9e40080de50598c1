"""One exception tree for the kinematics package.

Every leaf inherits the matching builtin, so that "raises a ``ValueError`` that says what is wrong"
holds while callers can still catch :class:`Pa10Error` for everything the suite raises.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from typing import Any


class Pa10Error(Exception):
    """Base class of every error the PA10 suite raises on purpose."""


class ModelError(Pa10Error, ValueError):
    """The robot model configuration is invalid (unknown preset, bad override, bad file)."""


class InputError(Pa10Error, ValueError):
    """An argument has the wrong shape, is not finite, or is otherwise unusable."""


class SingularityError(Pa10Error, ValueError):
    """A quantity is undefined at this configuration.

    Attributes:
        kind: Which singular set, one of :data:`SINGULARITY_KINDS`.
    """

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


#: The singular sets of the S-R-S arm (pa10_model.md sections 3-5).
SINGULARITY_KINDS = (
    'elbow',  # sin q4 = 0: elbow stretched or folded; the elbow circle collapses.
    'wrist',  # sin q6 = 0: E2 and W2 axes aligned; only q5 + q7 is determined at fixed psi.
    'shoulder',  # wrist centre on the S1 axis: the arm-angle reference plane is undefined.
    'elbow_on_axis',  # elbow on the S1 axis: only q1 + q3 is determined.
)


class IKCode(enum.IntEnum):
    """Outcome of an inverse-kinematics solve; the values equal the ``SolveIK.srv`` constants."""

    OK = 0
    UNREACHABLE = 1  # the wrist centre is outside the annulus |d_se - d_ew| <= |p_w| <= d_se + d_ew
    JOINT_LIMITS = 2  # a solution exists but some joint is outside its range (see IKError.joints)
    SINGULAR = 3  # the fixed-psi problem is singular here (see IKError.kind)
    INVALID_INPUT = 4  # malformed pose, arm angle, configuration or seed


class IKError(Pa10Error, ValueError):
    """An inverse-kinematics solve failed; ``code`` says why.

    Attributes:
        code: An :class:`IKCode` (never ``OK``).
        message: Human-readable reason (also ``str(error)``).
        joints: For ``JOINT_LIMITS``: the 0-based indices of the joints outside their range.
        kind: For ``SINGULAR``: one of :data:`SINGULARITY_KINDS`.
        data: Further numbers the caller may want (e.g. ``{'q': ..., 'distance': ...}``).
    """

    def __init__(self, code: IKCode | int, message: str, *, joints: Sequence[int] = (), kind: str | None = None,
                 data: Mapping[str, Any] | None = None) -> None:
        super().__init__(message)
        self.code = IKCode(code)
        self.message = message
        self.joints = tuple(int(j) for j in joints)
        self.kind = kind
        self.data = dict(data or {})

    def __repr__(self) -> str:
        extra = f', joints={self.joints}' if self.joints else ''
        extra += f', kind={self.kind!r}' if self.kind else ''
        return f'IKError({self.code.name}, {self.message!r}{extra})'
