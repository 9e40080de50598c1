"""What an experiment returns: its checks against targets, tables, figures and raw series (no ROS).

An experiment function returns one :class:`Result`; the report (:mod:`experiments.report`) renders
any number of them the same way, and ``summary.json`` is :meth:`Result.to_json` of each.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any


@dataclasses.dataclass(frozen=True)
class Check:
    """One figure held against its target.

    Attributes:
        name: What is measured (``'path error max, ψ = 30°'``).
        value: The measured figure.
        target: The bound it must meet.
        unit: Unit of both (``'mm'``).
        at_most: ``True``: pass when ``value <= target``; ``False``: when ``value >= target``.
    """

    name: str
    value: float
    target: float
    unit: str = ''
    at_most: bool = True

    @property
    def ok(self) -> bool:
        """The figure is finite and meets its target."""
        if not math.isfinite(self.value):
            return False
        return self.value <= self.target if self.at_most else self.value >= self.target

    def describe(self) -> str:
        """``'0.41 mm ≤ 1 mm'``."""
        op = '≤' if self.at_most else '≥'
        return f'{_fmt(self.value)} {self.unit} {op} {_fmt(self.target)} {self.unit}'.replace('  ', ' ')


@dataclasses.dataclass(frozen=True)
class Table:
    """A table of the report: a title, column headers, rows of cells (numbers are formatted)."""

    title: str
    columns: Sequence[str]
    rows: Sequence[Sequence[Any]]


@dataclasses.dataclass(frozen=True)
class Figure:
    """A PNG written by the experiment: its file name inside the report folder and a caption."""

    file: str
    caption: str


@dataclasses.dataclass
class Result:
    """Everything one experiment run produced.

    Attributes:
        key: Short name (``'e3'``).
        title: Heading (``'E3: velocity-level control (thesis 4.2)'``).
        summary: One paragraph: what ran and what it shows.
        params: The parameters it ran with.
        checks: The figures held against targets; the run passes when all do.
        tables: Tables for the report.
        figures: Figures for the report.
        data: Raw figures for ``summary.json`` (JSON-serialisable).
        seconds: Wall time of the run [s].
    """

    key: str
    title: str
    summary: str = ''
    params: dict = dataclasses.field(default_factory=dict)
    checks: list[Check] = dataclasses.field(default_factory=list)
    tables: list[Table] = dataclasses.field(default_factory=list)
    figures: list[Figure] = dataclasses.field(default_factory=list)
    data: dict = dataclasses.field(default_factory=dict)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        """Every check met its target (and there is at least one)."""
        return bool(self.checks) and all(c.ok for c in self.checks)

    def to_json(self) -> dict:
        """The result as plain JSON data."""
        return {
            'key': self.key, 'title': self.title, 'ok': self.ok, 'seconds': round(self.seconds, 2),
            'params': self.params,
            'checks': [{'name': c.name, 'value': _json_number(c.value), 'target': c.target, 'unit': c.unit,
                        'at_most': c.at_most, 'ok': c.ok} for c in self.checks],
            'tables': [{'title': t.title, 'columns': list(t.columns), 'rows': [list(r) for r in t.rows]}
                       for t in self.tables],
            'figures': [dataclasses.asdict(f) for f in self.figures],
            'data': self.data,
        }


def _json_number(x: float) -> float | str:
    return x if math.isfinite(x) else str(x)


def _fmt(x: Any) -> str:
    """A number as a person reads it: 3 significant digits, no exponent for everyday sizes."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return str(x)
    if isinstance(x, int):
        return str(x)
    if not math.isfinite(x):
        return str(x)
    a = abs(x)
    if a == 0.0:
        return '0'
    if a < 1e-3 or a >= 1e5:
        return f'{x:.2e}'
    return f'{x:.3g}' if a < 100 else f'{x:.0f}'


fmt = _fmt
