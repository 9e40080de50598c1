"""Declare a node's parameters from one schema table (style.md 5).

Each node keeps a tuple of :class:`Param` rows: name, default, description with units, range,
``read_only``. :func:`declare` declares them all with proper descriptors (rclpy then rejects
out-of-range values and writes to read-only parameters), :func:`values` reads them back as a dict,
and :func:`markdown_table` renders the same table for the README, so the documentation cannot drift
from the code.

Example:
    >>> SCHEMA = (
    ...     Param('state_rate', 500.0, 'joint_states publish rate', 'Hz', (1.0, 1000.0)),
    ...     Param('backend', 'sim', 'arm backend: sim or arcnet', read_only=True, choices=('sim', 'arcnet')),
    ... )
    >>> declare(node, SCHEMA)
    >>> cfg = values(node, SCHEMA)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)


@dataclasses.dataclass(frozen=True)
class Param:
    """One parameter of a node.

    Attributes:
        name: Parameter name (dots allowed for groups).
        default: Default value; its type is the parameter's type (float, int, bool, str, or a list
            of one of them). Use ``float`` defaults (``1.0``) for floating parameters.
        description: What it does, for humans.
        unit: SI unit, or '' for dimensionless.
        range: ``(lo, hi)`` inclusive bounds for a scalar number, or for every element of a list
            (element bounds are checked by :func:`check_lists`).
        read_only: Structural parameter that cannot change after start.
        choices: Allowed values of a string parameter.
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    range: tuple[float, float] | None = None
    read_only: bool = False
    choices: tuple[str, ...] | None = None

    def descriptor(self) -> ParameterDescriptor:
        """The rclpy descriptor of this row."""
        text = self.description + (f' [{self.unit}]' if self.unit else '')
        constraints = ''
        if self.choices:
            constraints = 'one of: ' + ', '.join(self.choices)
        d = ParameterDescriptor(description=text, read_only=self.read_only, additional_constraints=constraints)
        if self.range is not None and not isinstance(self.default, (list, tuple)):
            lo, hi = self.range
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        elif self.range is not None:
            d.additional_constraints = f'every element in [{self.range[0]}, {self.range[1]}]'
        return d


def declare(node, schema: Iterable[Param], overrides: dict[str, Any] | None = None) -> None:
    """Declare every parameter of ``schema`` on ``node`` and install a validating callback.

    The callback refuses string values outside ``choices`` and list elements outside ``range``
    (rclpy itself enforces scalar ranges and ``read_only``).
    """
    schema = tuple(schema)
    for p in schema:
        default = p.default if overrides is None or p.name not in overrides else overrides[p.name]
        if isinstance(default, tuple):
            default = list(default)
        node.declare_parameter(p.name, default, p.descriptor())
    check_lists(schema, {p.name: node.get_parameter(p.name).value for p in schema})
    by_name = {p.name: p for p in schema}

    def _validate(params) -> SetParametersResult:
        try:
            check_lists(schema, {q.name: q.value for q in params if q.name in by_name})
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(_validate)


def check_lists(schema: Sequence[Param], vals: dict[str, Any]) -> None:
    """Raise ``ValueError`` for a string outside ``choices`` or a list element outside ``range``."""
    for p in schema:
        if p.name not in vals:
            continue
        v = vals[p.name]
        if p.choices and v not in p.choices:
            raise ValueError(f'{p.name}: {v!r} is not one of {list(p.choices)}')
        if p.range is not None and isinstance(v, (list, tuple)) and v and not isinstance(v[0], str):
            lo, hi = p.range
            bad = [x for x in v if not lo <= x <= hi]
            if bad:
                raise ValueError(f'{p.name}: elements {bad} outside [{lo}, {hi}]')


def values(node, schema: Iterable[Param]) -> dict[str, Any]:
    """Return ``{name: value}`` of every parameter of ``schema`` (lists as lists)."""
    out = {}
    for p in schema:
        v = node.get_parameter(p.name).value
        out[p.name] = list(v) if isinstance(v, (list, tuple)) or hasattr(v, 'tolist') else v
    return out


def markdown_table(schema: Iterable[Param]) -> str:
    """Render the schema as a Markdown table (name, default, unit, range, description)."""
    rows = ['| parameter | default | unit | range | description |', '|---|---|---|---|---|']
    for p in schema:
        rng = ''
        if p.range is not None:
            rng = f'[{p.range[0]}, {p.range[1]}]'
        elif p.choices:
            rng = ', '.join(p.choices)
        ro = ' (read-only)' if p.read_only else ''
        default = p.default if p.default != '' else "''"
        rows.append(f'| `{p.name}` | `{default}` | {p.unit} | {rng} | {p.description}{ro} |')
    return '\n'.join(rows)
