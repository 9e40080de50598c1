"""One exception tree for the kinematics package.

Every leaf inherits the matching builtin, so that "raises a ``ValueError`` that says what is wrong"
holds while callers can still catch :class:`Pa10Error` for everything the suite raises.
"""

from __future__ import annotations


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
