#!/usr/bin/env python3
"""Experiment E2: the simulated Omni drives the simulated PA10 through the teleop bridge.

The thesis streamed the stylus pose every 10 ms through the PA10's IK to the arm, 1:1, and saw a lag
it never measured. Here, at each arm angle ψ ∈ {0, 30, 60, 90}°, the simulated Omni (``omni_sim``,
CRTK profile, sample-time stamps, the hand coupling, the sensors' noise) draws

* (a) ``circle``: the E1 circle scaled into the device (radius 50 mm, one turn in 10 s, mapped with
  scale 4 onto the 200 mm circle in the PA10's plane x = 0.60 m), and
* (b) ``freeform``: minimum-jerk moves between random waypoints with orientation changes and a
  tremor,

through the bridge (``omni_bridge``, scale 4, relative mapping, ψ held) onto the simulated PA10
(``pa10_driver driver``, sim backend, started at the IK solution of the path's first point), by two
methods side by side:

* ``servo_pose`` (the bridge's default): pose targets to the ``servo`` at the device rate (500 Hz);
* ``ik_position`` (the thesis's method): one ``solve_ik`` per sample (``ik_service``) and
  ``command/position``, the device sampled every 10 ms as the thesis did.

Figures per run: the latency from the device sample's stamp to the PA10 command (at a DDS reader;
for ``servo_pose`` the first servo ``command/velocity`` after the bridge's pose), the commanded-to-
measured lag and the end-to-end lag (the time shift that best overlays the measured flange path on
the mapped device path), the commanded vs measured joint error, the Cartesian path error after the
mapping (distance of the measured flange from the ideal circle, and from the mapped device path),
and the thesis's ZYZ Euler angle comparison (device orientation mapped, against the flange's).
Two short runs at ψ = 30° add the targets about jumps and drift: ``hold`` (the device still:
drift of the command and of the arm) and ``ratchet`` (three clutched strokes: travel and the jump
at each release).

:func:`run_e2` is the experiment as a function (parameters in, a results dict and figure paths out)
for a common experiment runner; :func:`run_once` is one run. Writes
``out/experiments/e2/e2_teleop.json`` and ``.csv`` and ``docs/figures/e2_*.png``.

Usage: ``scripts/with_env.sh python -P scripts/experiments/e2_teleop.py [--quick] [--psi 30] [--paths circle]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time

import numpy as np

from pa10_kinematics import fk, ik, load_model
from pa10_kinematics.paths import FORWARD_ROTATION, WORKSPACE_CENTRE

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))  # the experiments' shared measures (python -P)
from experiments.metrics import distance_to_circle, time_lag, zyz_angles  # noqa: E402

OUT = os.path.join(ROOT, 'out', 'experiments', 'e2')
FIG = os.path.join(ROOT, 'docs', 'figures')
C = np.array(WORKSPACE_CENTRE)
SCALE = 4.0
RADIUS = 0.200  # the PA10 circle [m] (50 mm on the device)
DEVICE_START = np.array([0.0, 0.050, 0.0])  # the circle's first point on the device [m]
PATHS = ('circle', 'freeform')
OUTPUTS = ('servo_pose', 'ik_position')
#: The thesis sampled the device every 10 ms.
THESIS_RATE = 100.0
#: Stale-stream timeout of the bridge and joint_states timeout of the servo in E2: on this shared
#: 2-core machine the streams stall by 50-350 ms when other processes load it, and at the defaults
#: (50 ms, 0.5 s) such a stall disengages a run that is not about stalls. The stale stream is tested
#: at the default (test/test_teleop_bridge.py).
STALL_TOLERANT_BRIDGE = {'stale_timeout': 1.0}
STALL_TOLERANT_SERVO = {'joint_state_timeout': 2.0}


def start_pose() -> np.ndarray:
    """The flange at the circle's first point, c + (0, 0.2, 0), orientation forward (4, 4)."""
    T = np.eye(4)
    T[:3, :3] = FORWARD_ROTATION
    T[:3, 3] = C + [0.0, RADIUS, 0.0]
    return T


def best_shift(t_a: np.ndarray, a: np.ndarray, t_b: np.ndarray, b: np.ndarray, max_shift: float = 0.5) -> float:
    """The delay δ [s] (1 ms steps) that best overlays ``a(t)`` on ``b(t − δ)``."""
    return time_lag(t_a, a, t_b, b, np.arange(0.0, max_shift, 0.001))[0]


def distance_to_polyline(p: np.ndarray, line: np.ndarray, chunk: int = 400) -> np.ndarray:
    """Distance [m] of each point of ``p`` (N, 3) from the polyline ``line`` (M, 3)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    out = np.empty(len(p))
    for s in range(0, len(p), chunk):
        q = p[s:s + chunk, None, :]
        u = np.clip(np.sum((q - a) * ab, axis=2) / L2, 0.0, 1.0)
        d = np.linalg.norm(q - (a + u[..., None] * ab), axis=2)
        out[s:s + chunk] = d.min(axis=1)
    return out


def circle_error(p: np.ndarray) -> np.ndarray:
    """Distance [m] of points (N, 3) from the ideal 200 mm circle in the plane x = 0.60 m."""
    return distance_to_circle(p, C, RADIUS, np.array([1.0, 0.0, 0.0]))


def sim_parameters(path: str, output: str, duration: float, seed: int, turns: float = 1.0) -> dict:
    rate = THESIS_RATE if output == 'ik_position' else 0.0
    base = {'autostart': False, 'rate': rate, 'seed': seed, 'lead_in': 0.5, 'centre': [0.0, 0.0, 0.0]}
    if path == 'circle':
        return {**base, 'script': 'pa10_circle', 'radius': RADIUS / SCALE, 'period': duration, 'turns': turns}
    if path == 'freeform':
        return {**base, 'script': 'freeform', 'extent': [0.010, 0.030, 0.030], 'max_speed': 0.02,
                'centre': [float(x) for x in DEVICE_START]}
    if path == 'hold':
        return {**base, 'script': 'hold', 'centre': [float(x) for x in DEVICE_START]}
    return {**base, 'script': 'clutch_ratchet', 'stroke_time': 1.0, 'rigid_hand': True,
            'centre': [float(x) for x in DEVICE_START + [-0.030, -0.050, 0.0]]}


def run_once(psi: float, path: str, output: str, duration: float = 10.0, seed: int = 1, turns: float = 1.0) -> dict:
    """One E2 run through DDS; returns the recorded streams (stamps [s], arrays) and notes."""
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool, Trigger

    from pa10_msgs_py import names
    from pa10_msgs_py.conversions import joint_state_arrays, pose_to_matrix, time_to_sec
    from pa10_msgs_py.msg import TeleopStatus
    from pa10_msgs_py.testing import RosHarness

    model = load_model()
    T0 = start_pose()
    if path == 'ratchet':
        T0[:3, 3] = C + [-0.12, 0.0, 0.0]  # the strokes go +x: 3 x 60 mm x 1 from 0.48 m
    q0 = ik(T0, psi, model=model)
    run_time = {'circle': duration * turns, 'freeform': None, 'hold': 5.0, 'ratchet': 1.5 + 3 * 3.2}[path]
    bridge = {'output': output, 'scale': [1.0] * 3 if path == 'ratchet' else [SCALE] * 3, **STALL_TOLERANT_BRIDGE}
    with RosHarness(check_exit_codes=False) as ros:
        ros.run('pa10_driver', 'driver', parameters={'initial_positions': [float(x) for x in q0]})
        ros.run('pa10_kinematics', 'ik_service' if output == 'ik_position' else 'servo',
                parameters={'publish_kinematic_state': False} if output == 'ik_position' else STALL_TOLERANT_SERVO)
        sim = sim_parameters(path, output, duration, seed, turns)
        ros.run('pa10_teleop', 'omni_sim', parameters=sim)
        ros.run('pa10_teleop', 'omni_bridge', parameters=bridge)
        status = ros.collect(names.TELEOP_STATUS, TeleopStatus)
        dev = ros.collect(names.OMNI_MEASURED_CP, PoseStamped, qos=names.STATE_RECORD_QOS)
        js = ros.collect(names.JOINT_STATES, JointState)
        ctopic, ctype = ((names.COMMAND_POSITION, JointState) if output == 'ik_position'
                         else (names.SERVO_POSE, PoseStamped))
        cmd = ros.collect(ctopic, ctype, with_info=True)
        vel = ros.collect(names.COMMAND_VELOCITY, JointState, with_info=True) if output == 'servo_pose' else None
        status.wait_for(lambda m: bool(m) and m[-1].samples_accepted > 50 and m[-1].robot_ready, 60.0,
                        'the bridge reading the device, the PA10 ready')
        if path == 'ratchet':
            ros.call(ros.client(Trigger, names.OMNI_SIM_START), Trigger.Request(), 30.0, attempts=3)
        else:
            engage = ros.client(SetBool, names.TELEOP_ENGAGE)
            ros.call(engage, SetBool.Request(data=True), 30.0, attempts=3)
            status.wait_for(lambda m: bool(m) and m[-1].state == TeleopStatus.ENGAGED, 30.0, 'engaged')
            ros.call(ros.client(Trigger, names.OMNI_SIM_START), Trigger.Request(), 30.0, attempts=3)
        if run_time is None:
            from pa10_teleop.scripted import make_script
            run_time = make_script('freeform', centre=tuple(DEVICE_START), extent=tuple(sim['extent']),
                                   max_speed=sim['max_speed'], seed=seed).duration
        t_start = ros.node.get_clock().now().nanoseconds * 1e-9 + sim['lead_in']
        time.sleep(sim['lead_in'] + run_time + 1.5)  # the script runs in real time; 1.5 s to settle after it
        st = status.snapshot()
        d_msgs, c_msgs, j_msgs = dev.snapshot(), cmd.snapshot(), js.snapshot()
        c_info = list(cmd.infos)
        v_msgs, v_info = (vel.snapshot(), list(vel.infos)) if vel is not None else ([], [])
    rec: dict = {'psi': psi, 'path': path, 'output': output, 't_start': t_start, 'run_time': run_time,
                 'states': [(time_to_sec(m.transition_stamp), int(m.state), m.reason) for m in st],
                 'rejected': int(st[-1].samples_rejected) if st else -1}
    Td = np.array([pose_to_matrix(m.pose) for m in d_msgs])
    rec['dev_t'] = np.array([time_to_sec(m.header.stamp) for m in d_msgs])
    rec['dev_T'] = Td
    rec['js_t'] = np.array([time_to_sec(m.header.stamp) for m in j_msgs])
    rec['js_q'] = np.array([joint_state_arrays(m, model.joint_names)[0] for m in j_msgs])
    rec['cmd_t'] = np.array([time_to_sec(m.header.stamp) for m in c_msgs])
    rec['cmd_recv'] = np.array([int(i['received_timestamp']) * 1e-9 for i in c_info[:len(c_msgs)]])
    if output == 'ik_position':
        rec['cmd_q'] = np.array([joint_state_arrays(m, model.joint_names)[0] for m in c_msgs])
        rec['pa10_recv'] = rec['cmd_recv']
        rec['pa10_t'] = rec['cmd_t']
    else:
        rec['cmd_T'] = np.array([pose_to_matrix(m.pose) for m in c_msgs])
        vq = [m for m in v_msgs if len(m.position) == 7]
        rec['cmd_q'] = np.array([np.array(m.position) for m in vq]).reshape(-1, 7)
        rec['cmd_q_t'] = np.array([time_to_sec(m.header.stamp) for m in vq])
        vrecv = np.sort(np.array([int(i['received_timestamp']) * 1e-9 for i in v_info]))
        k = np.searchsorted(vrecv, rec['cmd_recv'])
        ok = k < len(vrecv)
        rec['pa10_recv'] = vrecv[k[ok]]
        rec['pa10_t'] = rec['cmd_t'][ok]
    return rec


def analyse(rec: dict) -> dict:
    """The E2 figures of one run (module docstring)."""
    model = load_model()
    psi, path = rec['psi'], rec['path']
    out = {'psi_deg': round(math.degrees(psi)), 'path': path, 'output': rec['output'], 'rejected': rec['rejected'],
           'disengaged': [r for _, s, r in sorted(set(rec['states'])) if s == 0 and r != 'started'][:3]}
    lat = (rec['pa10_recv'] - rec['pa10_t']) * 1e3
    out['latency_median_ms'] = float(np.median(lat)) if lat.size else math.nan
    out['latency_p99_ms'] = float(np.percentile(lat, 99)) if lat.size else math.nan
    F = fk(rec['js_q'], model)
    pm, Rm = F[:, :3, 3], F[:, :3, :3]
    t0, t1 = rec['t_start'], rec['t_start'] + rec['run_time']
    moving = (rec['js_t'] >= t0) & (rec['js_t'] <= t1)
    cmd_t = rec['cmd_t']
    first = 0
    T_robot0 = F[np.searchsorted(rec['js_t'], cmd_t[first]) - 1] if len(cmd_t) else start_pose()
    k0 = int(np.argmin(np.abs(rec['dev_t'] - cmd_t[first]))) if len(cmd_t) else 0
    scale = 1.0 if path == 'ratchet' else SCALE
    p_map = T_robot0[:3, 3] + scale * (rec['dev_T'][:, :3, 3] - rec['dev_T'][k0, :3, 3])
    R_map = np.einsum('nij,jk,kl->nil', rec['dev_T'][:, :3, :3], rec['dev_T'][k0, :3, :3].T, T_robot0[:3, :3])
    if path in ('circle', 'freeform'):
        err_map = distance_to_polyline(pm[moving], p_map[(rec['dev_t'] >= t0 - 0.2) & (rec['dev_t'] <= t1 + 0.2)])
        out['path_error_rms_mm'] = float(1e3 * math.sqrt(np.mean(err_map ** 2)))
        out['path_error_max_mm'] = float(1e3 * err_map.max())
        if path == 'circle':  # how much of the circle the arm drew (a disengaged run draws less)
            ang = np.unwrap(np.arctan2(pm[moving, 2] - C[2], pm[moving, 1] - C[1]))
            out['circle_drawn_deg'] = float(np.degrees(ang.max() - ang.min()))
            ec = circle_error(pm[moving])
            out['circle_error_rms_mm'] = float(1e3 * math.sqrt(np.mean(ec ** 2)))
            out['circle_error_max_mm'] = float(1e3 * ec.max())
            rec['_err'] = ec
        else:
            rec['_err'] = err_map
        rec['_err_t'] = rec['js_t'][moving] - t0
        dm = (rec['dev_t'] >= t0) & (rec['dev_t'] <= t1)
        out['end_to_end_lag_ms'] = 1e3 * best_shift(rec['js_t'][moving], pm[moving], rec['dev_t'][dm], p_map[dm])
        q_t = rec.get('cmd_q_t', cmd_t)
        if len(rec['cmd_q']) > 10:
            out['command_to_measured_lag_ms'] = 1e3 * best_shift(rec['js_t'][moving], rec['js_q'][moving], q_t,
                                                                 rec['cmd_q'])
            qc = np.stack([np.interp(rec['js_t'][moving], q_t, rec['cmd_q'][:, i]) for i in range(7)], axis=1)
            je = np.degrees(np.abs(qc - rec['js_q'][moving]))
            out['joint_error_max_deg'] = float(je.max())
            out['joint_error_rms_deg'] = float(np.sqrt(np.mean(je ** 2)))
        # ZYZ: the mapped device orientation against the flange's, at the measured times
        kk = np.clip(np.searchsorted(rec['dev_t'], rec['js_t'][moving]), 0, len(rec['dev_t']) - 1)
        a, b = zyz_angles(R_map[kk]), zyz_angles(Rm[moving])
        dz = np.degrees(np.abs(np.remainder(a - b + math.pi, 2 * math.pi) - math.pi))
        out['zyz_error_max_deg'] = [float(x) for x in dz.max(axis=0)]
        rec['_zyz'] = (rec['js_t'][moving] - t0, np.degrees(a), np.degrees(b))
        rec['_paths'] = (p_map[dm], pm[moving])
    if path == 'hold':
        c = rec.get('cmd_T')
        if c is not None and len(c) > 10:
            tt = cmd_t - cmd_t[0]
            out['command_drift_mm_per_s'] = float(1e3 * np.linalg.norm(np.polyfit(tt, c[:, :3, 3], 1)[0]))
        tt = rec['js_t'][moving] - t0
        out['arm_drift_mm_per_s'] = float(1e3 * np.linalg.norm(np.polyfit(tt, pm[moving], 1)[0]))
        out['engage_jump_mm'] = float(1e3 * np.linalg.norm(pm[moving] - T_robot0[:3, 3], axis=1).max())
    if path == 'ratchet' and 'cmd_T' in rec:
        p = rec['cmd_T'][:, :3, 3]
        out['ratchet_travel_mm'] = float(1e3 * (p[-1, 0] - p[0, 0]))
        out['largest_command_step_mm'] = float(1e3 * np.linalg.norm(np.diff(p, axis=0), axis=1).max())
        out['arm_travel_mm'] = float(1e3 * (pm[-1, 0] - T_robot0[0, 3]))
    return out


def plot(runs: list[tuple[dict, dict]]) -> list[str]:
    """The E2 figures; returns their paths."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    os.makedirs(FIG, exist_ok=True)
    paths = []
    psis = sorted({r['psi_deg'] for r, _ in runs})
    fig, axes = plt.subplots(2, max(1, len(psis)), figsize=(3.2 * max(1, len(psis)), 6.4), squeeze=False)
    for r, rec in runs:
        if '_paths' not in rec:
            continue
        row = PATHS.index(r['path'])
        ax = axes[row, psis.index(r['psi_deg'])]
        p_map, pm = rec['_paths']
        if r['output'] == 'servo_pose':
            ax.plot(p_map[:, 1], p_map[:, 2], 'k-', lw=0.6, label='device, mapped')
        ax.plot(pm[:, 1], pm[:, 2], lw=0.7, label=f'PA10, {r["output"]}')
        ax.set_title(f'{r["path"]}, ψ = {r["psi_deg"]}°', fontsize=9)
        ax.set_aspect('equal')
    axes[0, 0].legend(fontsize=6)
    for ax in axes[:, 0]:
        ax.set_ylabel('z [m]')
    fig.tight_layout()
    paths.append(os.path.join(FIG, 'e2_paths.png'))
    fig.savefig(paths[-1], dpi=70)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for r, rec in runs:
        if '_err' in rec:
            ax = axes[PATHS.index(r['path'])]
            ax.plot(rec['_err_t'], 1e3 * rec['_err'], lw=0.6, label=f'ψ {r["psi_deg"]}°, {r["output"]}')
    for ax, name in zip(axes, ('circle: distance from the 200 mm circle', 'freeform: from the mapped device path')):
        ax.set_title(name, fontsize=9)
        ax.set_xlabel('t [s]')
        ax.set_ylabel('[mm]')
        ax.set_yscale('log')
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    paths.append(os.path.join(FIG, 'e2_path_error.png'))
    fig.savefig(paths[-1], dpi=70)
    plt.close(fig)
    zz = [(r, rec) for r, rec in runs if '_zyz' in rec and r['path'] == 'freeform']
    if zz:
        fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
        r, rec = zz[0]
        t, a, b = rec['_zyz']
        for i, name in enumerate(('α', 'β', 'γ')):
            axes[i].plot(t, a[:, i], 'k-', lw=0.6, label='device, mapped')
            axes[i].plot(t, b[:, i], lw=0.6, label='PA10 flange')
            axes[i].set_title(f'ZYZ {name}, freeform, ψ = {r["psi_deg"]}°, {r["output"]}', fontsize=8)
            axes[i].set_xlabel('t [s]')
        axes[0].set_ylabel('[deg]')
        axes[0].legend(fontsize=6)
        fig.tight_layout()
        paths.append(os.path.join(FIG, 'e2_zyz.png'))
        fig.savefig(paths[-1], dpi=70)
        plt.close(fig)
    return paths


def run_e2(psis_deg=(0, 30, 60, 90), paths=PATHS, outputs=OUTPUTS, duration: float = 10.0, seed: int = 1,
           extras: bool = True, figures: bool = True, turns: float = 1.0) -> tuple[dict, list[str]]:
    """Experiment E2 as a function: every run, its figures (a results dict) and the plot paths.

    Args:
        psis_deg: Arm angles [deg].
        paths: ``circle`` and/or ``freeform``.
        outputs: ``servo_pose`` and/or ``ik_position``.
        duration: Time of one circle [s] (10 s in the thesis; shorter is a faster, harder circle).
        turns: Part of the circle drawn (1: the whole turn; 0.4: the quick variant).
        seed: The simulator's seed (noise, freeform waypoints).
        extras: Also the ``hold`` and ``ratchet`` runs at ψ = 30° (servo path).
        figures: Draw the PNGs.
    """
    runs = []
    jobs = [(p, path, o) for p in psis_deg for path in paths for o in outputs]
    if extras:
        jobs += [(30, 'hold', 'servo_pose'), (30, 'ratchet', 'servo_pose')]
    for psi_deg, path, output in jobs:
        t0 = time.monotonic()
        try:
            rec = run_once(math.radians(psi_deg), path, output, duration, seed, turns)
            r = analyse(rec)
        except Exception as exc:  # noqa: BLE001 - one failed run must not lose the others
            print(f'ψ={psi_deg:3d}° {path:8s} {output:11s} FAILED: {exc!r}'[:300], flush=True)
            continue
        runs.append((r, rec))
        shown = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()}
        print(f'{time.monotonic() - t0:5.1f} s {shown}', flush=True)
    results = {'scale': SCALE, 'duration_s': duration, 'turns': turns, 'seed': seed, 'runs': [r for r, _ in runs]}
    return results, (plot(runs) if figures and runs else [])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--quick', action='store_true', help='one arm angle (30°), 40 % of the circle, no extras')
    ap.add_argument('--psi', default='0,30,60,90', help='arm angles [deg], comma-separated')
    ap.add_argument('--paths', default=','.join(PATHS))
    ap.add_argument('--outputs', default=','.join(OUTPUTS))
    args = ap.parse_args(argv)
    psis = (30,) if args.quick else tuple(int(x) for x in args.psi.split(','))
    results, figs = run_e2(psis, tuple(args.paths.split(',')), tuple(args.outputs.split(',')),
                           turns=0.4 if args.quick else 1.0, extras=not args.quick)
    os.makedirs(OUT, exist_ok=True)
    with open(os.path.join(OUT, 'e2_teleop.json'), 'w', encoding='utf-8') as f:
        json.dump(results, f, indent=1)
    with open(os.path.join(OUT, 'e2_teleop.csv'), 'w', newline='', encoding='utf-8') as f:
        w = csv.DictWriter(f, fieldnames=sorted({k for r in results['runs'] for k in r}))
        w.writeheader()
        w.writerows(results['runs'])
    print('\n| path | ψ | method | latency median / p99 [ms] | end-to-end lag [ms] | path error RMS / max [mm] | '
          'circle RMS [mm] | joint error max [deg] | ZYZ max [deg] |')
    print('|---|---|---|---|---|---|---|---|---|')
    for r in results['runs']:
        if r['path'] not in PATHS:
            continue
        zy = '/'.join(f'{x:.2f}' for x in r.get('zyz_error_max_deg', []))
        print(f'| {r["path"]} | {r["psi_deg"]} | {r["output"]} | {r["latency_median_ms"]:.2f} / '
              f'{r["latency_p99_ms"]:.2f} | {r.get("end_to_end_lag_ms", math.nan):.0f} | '
              f'{r.get("path_error_rms_mm", math.nan):.3f} / {r.get("path_error_max_mm", math.nan):.3f} | '
              f'{r.get("circle_error_rms_mm", math.nan):.3f} | {r.get("joint_error_max_deg", math.nan):.3f} | {zy} |')
    for r in results['runs']:
        if r['path'] not in PATHS:
            print({k: v for k, v in r.items()})
    print('figures:', ', '.join(figs))
    return 0


if __name__ == '__main__':
    sys.exit(main())
