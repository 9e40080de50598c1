#!/usr/bin/env python3
"""Experiment E1, IK part (thesis_experiments.md): the circle at the four arm angles through the batch IK.

For each ψ ∈ {0, π/6, π/3, π/2}, GC = (+1, +1, +1), the E1 circle (plane x = 0.60 m, centre
(0.60, 0, 0.60) m, radius 0.200 m, one counter-clockwise turn in 10 s, 10 ms samples, flange
orientation "forward") goes through :func:`pa10_kinematics.ik_path`; then FK of the joint trajectory
is compared with the circle: max and RMS position error [mm] and orientation error [deg], the
largest joint step between samples (continuity) and the smallest distance to a joint limit. The
optional "diameter 200 mm" reading (radius 0.100 m) is the second run.

Writes ``out/experiments/e1/e1_ik.json`` (figures), ``out/experiments/e1/e1_ik_joints_psi<deg>.csv``
(the joint trajectories, for playing on the simulated arm), and ``docs/figures/e1_joint_angles.png``.
Prints a summary table. Usage: ``scripts/with_env.sh python scripts/experiments/e1_ik.py``.
"""

from __future__ import annotations

import json
import math
import os
import sys

import numpy as np

from pa10_kinematics import fk, load_model, rotation_error
from pa10_kinematics.ik_batch import max_joint_step
from pa10_kinematics.paths import EXPERIMENT_ARM_ANGLES, e1_circle, e1_joint_trajectory

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(radius: float, model) -> list[dict]:
    t, T = e1_circle(radius)
    rows = []
    for psi in EXPERIMENT_ARM_ANGLES:
        _, q = e1_joint_trajectory(psi, radius, model=model)
        F = fk(q, model)
        dp = np.linalg.norm(F[:, :3, 3] - T[:, :3, 3], axis=1)
        dr = np.array([np.linalg.norm(rotation_error(Td[:3, :3], Fa[:3, :3])) for Td, Fa in zip(T, F, strict=False)])
        steps = np.abs(np.diff(q, axis=0)).max(axis=0)
        margin = np.minimum(q - model.q_min, model.q_max - q).min(axis=0)
        rows.append({
            'psi_rad': psi, 'psi_deg': math.degrees(psi), 'radius_m': radius, 'samples': len(t),
            'pos_err_max_mm': 1e3 * float(dp.max()), 'pos_err_rms_mm': 1e3 * float(np.sqrt(np.mean(dp**2))),
            'rot_err_max_deg': math.degrees(float(dr.max())),
            'rot_err_rms_deg': math.degrees(float(np.sqrt(np.mean(dr**2)))),
            'max_joint_step_rad': max_joint_step(q), 'max_joint_step_per_joint_rad': steps.tolist(),
            'max_joint_speed_fraction': float((steps / 0.010 / model.velocity_limits).max()),
            'min_limit_distance_deg': math.degrees(float(margin.min())),
            'limiting_joint': model.joint_names[int(np.argmin(margin))],
            '_t': t, '_q': q,
        })
    return rows


def plot(rows: list[dict], model, path: str) -> None:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4), sharex=True, sharey=True)
    for ax, r in zip(axes.ravel(), rows, strict=False):
        for j in range(7):
            ax.plot(r['_t'], np.degrees(r['_q'][:, j]), lw=1.2, label=model.joint_names[j].replace('pa10_', ''))
        ax.set_title(f'psi = {r["psi_deg"]:.0f} deg  (max step {math.degrees(r["max_joint_step_rad"]):.2f} deg)',
                     fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel('t [s]')
    for ax in axes[:, 0]:
        ax.set_ylabel('joint angle [deg]')
    axes[0, 0].legend(ncol=4, fontsize=7, loc='lower left')
    fig.suptitle('E1: joint angles along the 0.2 m circle (GC = +1,+1,+1), analytic IK', fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=72)
    plt.close(fig)


def main() -> int:
    model = load_model()
    out_dir = os.path.join(ROOT, 'out', 'experiments', 'e1')
    os.makedirs(out_dir, exist_ok=True)
    main_rows = run(0.200, model)
    diam_rows = run(0.100, model)
    for r in main_rows:
        header = 't,' + ','.join(model.joint_names)
        data = np.column_stack([r['_t'], r['_q']])
        np.savetxt(os.path.join(out_dir, f'e1_ik_joints_psi{r["psi_deg"]:.0f}.csv'), data, delimiter=',',
                   header=header, comments='', fmt='%.12g')
    plot(main_rows, model, os.path.join(ROOT, 'docs', 'figures', 'e1_joint_angles.png'))
    clean = [{k: v for k, v in r.items() if not k.startswith('_')} for r in main_rows + diam_rows]
    with open(os.path.join(out_dir, 'e1_ik.json'), 'w') as f:
        json.dump({'experiment': 'E1 (IK part)', 'model': model.name, 'gc': [1, 1, 1], 'runs': clean}, f, indent=2)
    print('E1 (IK part): FK(IK) against the circle, GC = (+1, +1, +1), 1001 samples each')
    print(f'{"r [m]":>6s} {"psi":>5s} {"pos max/rms [mm]":>22s} {"rot max/rms [deg]":>22s} {"max step [deg]":>15s}'
          f' {"speed/limit":>11s} {"limit dist [deg]":>17s}')
    for r in clean:
        print(f'{r["radius_m"]:6.3f} {r["psi_deg"]:5.0f} {r["pos_err_max_mm"]:10.2e} / {r["pos_err_rms_mm"]:9.2e}'
              f' {r["rot_err_max_deg"]:10.2e} / {r["rot_err_rms_deg"]:9.2e}'
              f' {math.degrees(r["max_joint_step_rad"]):15.3f}'
              f' {r["max_joint_speed_fraction"]:11.2f} {r["min_limit_distance_deg"]:9.2f} ({r["limiting_joint"]})')
    print(f'wrote {os.path.relpath(out_dir, ROOT)}/ and docs/figures/e1_joint_angles.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
