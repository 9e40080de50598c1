"""One consistent figure style for every experiment, and the plots they share (matplotlib, no ROS).

Every plot has labelled axes with units. Colours: desired/reference paths in grey, the suite's
method in blue, the thesis's method in orange, targets and limits in red dashes.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: Colours by role.
DESIRED = '0.55'
OURS = '#1f77b4'
THESIS = '#ff7f0e'
LIMIT = '#d62728'
#: Colours of the four arm angles of every experiment.
ARM_ANGLE_COLOURS = ('#1f77b4', '#2ca02c', '#9467bd', '#8c564b')

STYLE = {
    'figure.dpi': 100, 'savefig.dpi': 110, 'font.size': 9, 'axes.titlesize': 10, 'axes.labelsize': 9,
    'legend.fontsize': 8, 'xtick.labelsize': 8, 'ytick.labelsize': 8, 'axes.grid': True,
    'grid.alpha': 0.3, 'axes.spines.top': False, 'axes.spines.right': False, 'lines.linewidth': 1.2,
    'figure.constrained_layout.use': True,
}


def new(rows: int = 1, cols: int = 1, width: float = 7.0, height: float = 3.2, **kw):
    """A figure in the suite's style; returns ``(fig, axes)`` (axes always a 2-D array)."""
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(rows, cols, figsize=(width, height), squeeze=False, **kw)
    return fig, axes


def save(fig, path: pathlib.Path) -> pathlib.Path:
    """Write ``fig`` as PNG and close it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with plt.rc_context(STYLE):
        fig.savefig(path)
    plt.close(fig)
    return path


def arm_angle_colour(i: int) -> str:
    """Colour of the ``i``-th arm angle of a run."""
    return ARM_ANGLE_COLOURS[i % len(ARM_ANGLE_COLOURS)]


def path_3d(path: pathlib.Path, title: str, desired: np.ndarray, curves: Sequence[tuple[str, np.ndarray, str]]):
    """Desired path against measured ones in 3-D (``(N, 3)`` points [m], plotted in mm)."""
    with plt.rc_context(STYLE):
        fig = plt.figure(figsize=(5.0, 4.2))
        ax = fig.add_subplot(projection='3d')
        ax.plot(*(desired.T * 1e3), color=DESIRED, lw=3, alpha=0.6, label='desired')
        for label, p, colour in curves:
            ax.plot(*(p.T * 1e3), color=colour, lw=1.0, label=label)
        _equal_axes(ax, desired * 1e3)
        ax.set_xlabel('x [mm]')
        ax.set_ylabel('y [mm]')
        ax.set_zlabel('z [mm]')
        ax.set_title(title)
        ax.legend(loc='upper left')
    return save(fig, path)


def _equal_axes(ax, points: np.ndarray) -> None:
    """One scale on the three axes of a 3-D plot, spanning ``points`` ``(N, 3)``."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    half = 0.55 * float(np.max(hi - lo))
    for centre, setter in zip((lo + hi) / 2, (ax.set_xlim, ax.set_ylim, ax.set_zlim)):
        setter(centre - half, centre + half)
    ax.set_box_aspect((1, 1, 1))


def per_axis(path: pathlib.Path, title: str, t_desired: np.ndarray, desired: np.ndarray,
             curves: Sequence[tuple[str, np.ndarray, np.ndarray, str]]):
    """x, y, z over time [mm]: desired against measured (``curves``: label, times, ``(N, 3)``, colour)."""
    fig, axes = new(1, 3, width=9.0, height=2.8)
    for j, name in enumerate('xyz'):
        ax = axes[0][j]
        ax.plot(t_desired, desired[:, j] * 1e3, color=DESIRED, lw=3, alpha=0.6, label='desired')
        for label, t, p, colour in curves:
            ax.plot(t, p[:, j] * 1e3, color=colour, lw=1.0, label=label)
        ax.set_xlabel('t [s]')
        ax.set_ylabel(f'{name} [mm]')
    axes[0][0].legend()
    fig.suptitle(title)
    return save(fig, path)


def over_time(path: pathlib.Path, title: str, ylabel: str, curves: Sequence[tuple[str, np.ndarray, np.ndarray, str]],
              target: float | None = None, target_label: str = 'target', log: bool = False):
    """Curves over time (``curves``: label, times [s], values, colour), with an optional target line."""
    fig, axes = new(width=7.0, height=3.0)
    ax = axes[0][0]
    for label, t, y, colour in curves:
        ax.plot(t, y, color=colour, lw=1.0, label=label)
    if target is not None:
        ax.axhline(target, color=LIMIT, lw=1.0, ls='--', label=target_label)
    if log:
        ax.set_yscale('log')
    ax.set_xlabel('t [s]')
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(ncol=2)
    return save(fig, path)


def joints_against_limits(path: pathlib.Path, title: str, t: np.ndarray, q: np.ndarray, q_min: np.ndarray,
                          q_max: np.ndarray, names: Sequence[str]):
    """Each joint's angle over time [deg] in its own panel, with its position limits."""
    n = q.shape[1]
    fig, axes = new(1, n, width=1.6 * n, height=2.6, sharex=True)
    for j in range(n):
        ax = axes[0][j]
        ax.plot(t, np.degrees(q[:, j]), color=OURS)
        for lim in (q_min[j], q_max[j]):
            ax.axhline(math.degrees(lim), color=LIMIT, ls='--', lw=0.9)
        ax.set_title(names[j])
        ax.set_xlabel('t [s]')
    axes[0][0].set_ylabel('angle [deg]')
    fig.suptitle(title)
    return save(fig, path)


def histogram(path: pathlib.Path, title: str, xlabel: str, series: Sequence[tuple[str, np.ndarray, str]],
              target: float | None = None):
    """Histograms of one quantity for several methods (``series``: label, values, colour)."""
    fig, axes = new(width=6.0, height=3.0)
    ax = axes[0][0]
    hi = max(float(np.percentile(v, 99.5)) for _, v, _ in series if len(v)) if series else 1.0
    bins = np.linspace(0.0, hi * 1.05 if hi > 0 else 1.0, 60)
    for label, v, colour in series:
        ax.hist(np.clip(v, 0, bins[-1]), bins=bins, color=colour, alpha=0.6, label=f'{label} (n = {len(v)})')
    if target is not None:
        ax.axvline(target, color=LIMIT, ls='--', lw=1.0, label='target')
    ax.set_xlabel(xlabel)
    ax.set_ylabel('samples')
    ax.set_title(title)
    ax.legend()
    return save(fig, path)
