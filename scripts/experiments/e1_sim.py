#!/usr/bin/env python3
"""Experiment E1, simulated-arm part: the IK circle played through the driver's position interface.

thesis_experiments.md E1: the circle in the plane x = 0.60 m, centre c = (0.60, 0, 0.60) m, radius
0.200 m, one counter-clockwise turn in 10 s sampled every 10 ms, flange orientation "forward",
GC = (+1, +1, +1), at ψ ∈ {0, π/6, π/3, π/2}. Each sample goes through ``pa10_kinematics.ik`` (the
seed is the previous sample, so the trajectory is continuous); the joint trajectory is played on
the simulated arm by publishing one ``command/position`` sample every 10 ms to the ``driver``
executable (sim backend, POSITION mode), as the thesis did; the measured flange is the FK of
``joint_states``.

The same playback also runs **lockstep** (the driver core stepped at exactly 2 ms, no ROS, no wall
clock), which separates the method's error from the shared machine's stalls (a stalled servo loop
lets the simulated arm run on with an old command; the real arm would brake after 3 cycles).

Reported per ψ: (a) the FK(IK) error against the circle, (b) the measured flange's **path error**
(distance of each measured flange point from the circle: radial in the plane and out of the plane;
target ≤ 1 mm), its orientation error, the **time-aligned tracking error** (measured at time t against
the circle at t, which includes the position interface's lag) with that lag, and the largest joint
step between samples.

Writes ``out/experiments/e1_sim/summary.json`` and ``e1_sim_<psi>.csv``, plots
``docs/figures/e1_sim_paths.png`` and ``docs/figures/e1_sim_errors.png``, prints a summary table.

Usage: ``scripts/with_env.sh python -P scripts/experiments/e1_sim.py [--psi-deg 0 30 60 90]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from pa10_kinematics import frames, ik, load_model  # noqa: E402
from pa10_kinematics.paths import EXPERIMENT_ARM_ANGLES, FORWARD_ROTATION, WORKSPACE_CENTRE, e1_circle  # noqa: E402
from pa10_msgs_py import names  # noqa: E402
from pa10_msgs_py.msg import DriverState  # noqa: E402
from pa10_msgs_py.srv import SetMode  # noqa: E402
from pa10_msgs_py.testing import RosHarness  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, 'out', 'experiments', 'e1_sim')
FIG = os.path.join(ROOT, 'docs', 'figures')
RADIUS = 0.200  # [m] binding radius (thesis_experiments.md)
SAMPLE = 0.010  # [s] one IK sample every 10 ms, like the thesis
SETTLE_TOL = 1e-4  # [rad] the arm is at the start sample before the playback begins
TAIL = 1.0  # [s] recorded after the last sample


def joint_trajectory(psi: float, model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, T, q)`` of the circle at ``psi``: times, poses, IK joint angles (seeded by the previous)."""
    t, T = e1_circle(RADIUS, 10.0, SAMPLE)
    q = np.empty((len(t), 7))
    seed = None
    for k in range(len(t)):
        q[k] = ik(T[k], psi, (1, 1, 1), seed=seed, model=model)
        seed = q[k]
    return t, T, q


def flange(q: np.ndarray, model) -> np.ndarray:
    """``(N, 4, 4)`` flange poses of ``(N, 7)`` joint vectors."""
    return frames(q, model)[:, 8]


def path_error(p: np.ndarray) -> np.ndarray:
    """Distance [m] of flange points ``(N, 3)`` from the circle (radial in the plane, and out of it)."""
    c = np.asarray(WORKSPACE_CENTRE)
    d_plane = p[:, 0] - c[0]
    r = np.hypot(p[:, 1] - c[1], p[:, 2] - c[2])
    return np.hypot(r - RADIUS, d_plane)


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Angle [rad] between each ``(N, 3, 3)`` rotation and the forward orientation."""
    M = np.einsum('ji,njk->nik', FORWARD_ROTATION, R)
    return np.arccos(np.clip((np.trace(M, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0))


def play(ros: RosHarness, joints, pub, t: np.ndarray, q: np.ndarray,
         priority: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Move to q[0], then publish q[k] at t0 + t[k]; return measured ``(times since t0, positions)``.

    With ``priority`` > 0 the 10 ms sample clock (this thread) runs SCHED_FIFO where permitted, like
    the driver's loop: on a shared machine a starved publisher otherwise sends bunched samples.
    """
    names_ = list(load_model().joint_names)
    pub.publish(JointState(name=names_, position=q[0].tolist()))
    joints.wait_for_message(lambda m: np.max(np.abs(np.array(m.position) - q[0])) < SETTLE_TOL
                            and np.max(np.abs(m.velocity)) < 1e-3, 60.0, 'the arm at the first sample')
    joints.clear()
    realtime = False
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            realtime = True
        except (AttributeError, OSError):
            pass  # not permitted: normal scheduling
    t0 = time.time()
    for k in range(len(t)):
        delay = t0 + t[k] - time.time()
        if delay > 0:
            time.sleep(delay)  # the 10 ms sample clock of the experiment
        msg = JointState(name=names_, position=q[k].tolist())
        ns = int((t0 + t[k]) * 1e9)  # stamped with the sample time: the driver's stream velocity
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        pub.publish(msg)
    if realtime:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    end = t0 + t[-1] + TAIL
    joints.wait_for_message(lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 >= end, 30.0,
                            'the recording tail')
    msgs = joints.snapshot()
    ts = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs]) - t0
    pos = np.array([m.position for m in msgs])
    return ts, pos


def play_lockstep(t: np.ndarray, q: np.ndarray, model) -> tuple[np.ndarray, np.ndarray]:
    """The same playback without ROS and without a wall clock: the driver core (controller, servo
    loop, sim backend) stepped at exactly 2 ms with one stamped sample every 5 cycles.

    Returns measured ``(times since the first sample, positions)``.
    """
    from pa10_driver.controller import Controller, ControllerConfig, Mode
    from pa10_driver.servo_loop import ServoLoop
    from pa10_driver.sim import SimBackend

    cycle = 0.002  # [s] the driver's cycle
    per_sample = int(round(SAMPLE / cycle))
    ctrl = Controller(model, ControllerConfig(cycle_period=cycle), enabled=True)
    loop = ServoLoop(SimBackend(model, q[0], integration_dt=0.001), ctrl, cycle)
    loop.open_for_test()
    now = 0.0
    ctrl.request_mode(Mode.POSITION)
    loop.step(cycle, 0)
    ts, pos = [], []
    for k in range(len(t) + int(TAIL / SAMPLE)):
        if k < len(t):
            ctrl.command_position(np.arange(7), q[k], now=now, stamp=1.0 + t[k])
        for _ in range(per_sample):
            now += cycle
            s = loop.step(cycle, int(round(now * 1e9)))
            ts.append(now)
            pos.append(s.state.position)
    return np.array(ts), np.array(pos)


def evaluate(psi_deg: float, t: np.ndarray, T: np.ndarray, q: np.ndarray, ts: np.ndarray, pos: np.ndarray,
             model) -> tuple[dict, tuple]:
    """Errors of one playback (see the module docstring) and the curves for the plots."""
    ik_F = flange(q, model)
    ik_err = np.linalg.norm(ik_F[:, :3, 3] - T[:, :3, 3], axis=1)
    F = flange(pos, model)
    p = F[:, :3, 3]
    during = (ts >= 0) & (ts <= t[-1] + TAIL)
    e_path = path_error(p[during])
    e_rot = rotation_angle(F[during][:, :3, :3])
    inside = (ts >= 0) & (ts <= t[-1])
    idx = np.minimum((ts[inside] / SAMPLE).astype(int), len(t) - 1)
    e_track = np.linalg.norm(p[inside] - T[idx, :3, 3], axis=1)
    lags = np.arange(0.0, 0.1001, 0.002)  # [s] the lag that best explains the measured path
    lag_rms = []
    for lag in lags:
        ph = 2 * np.pi * np.clip(ts[inside] - lag, 0, 10.0) / 10.0
        ref = np.column_stack([np.full(ph.size, WORKSPACE_CENTRE[0]), RADIUS * np.cos(ph),
                               WORKSPACE_CENTRE[2] + RADIUS * np.sin(ph)])
        lag_rms.append(float(np.sqrt(np.mean(np.sum((p[inside] - ref) ** 2, axis=1)))))
    best = int(np.argmin(lag_rms))
    res = {
        'psi_deg': psi_deg,
        'ik_fk_max_mm': float(ik_err.max() * 1e3),
        'ik_fk_rot_max_deg': float(np.degrees(rotation_angle(ik_F[:, :3, :3]).max())),
        'largest_joint_step_rad': float(np.max(np.abs(np.diff(q, axis=0)))),
        'path_max_mm': float(e_path.max() * 1e3), 'path_rms_mm': float(np.sqrt(np.mean(e_path ** 2)) * 1e3),
        'orientation_max_deg': float(np.degrees(e_rot.max())),
        'orientation_rms_deg': float(np.degrees(np.sqrt(np.mean(e_rot ** 2)))),
        'tracking_max_mm': float(e_track.max() * 1e3),
        'tracking_rms_mm': float(np.sqrt(np.mean(e_track ** 2)) * 1e3),
        'lag_ms': float(lags[best] * 1e3), 'tracking_rms_at_lag_mm': lag_rms[best] * 1e3,
        'final_error_mm': float(np.linalg.norm(p[-1] - T[-1, :3, 3]) * 1e3),
        'samples_measured': int(during.sum()),
        'target_path_max_mm': 1.0,
    }
    return res, (psi_deg, ts[during], p[during], e_path, T)


def main(argv: list[str] | None = None) -> int:
    """Run E1 on the simulated arm and print the summary table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--psi-deg', type=float, nargs='*', default=[math.degrees(p) for p in EXPERIMENT_ARM_ANGLES])
    ap.add_argument('--realtime-priority', type=int, default=50,
                    help="the driver's servo-loop SCHED_FIFO priority (0: normal; refused without CAP_SYS_NICE)")
    args = ap.parse_args(argv)
    model = load_model()
    os.makedirs(OUT, exist_ok=True)
    os.makedirs(FIG, exist_ok=True)
    results, curves = [], []
    with RosHarness() as ros:
        joints = ros.collect(names.JOINT_STATES, JointState)
        states = ros.collect(names.DRIVER_STATE, DriverState, keep=5)
        ros.run('pa10_driver', 'driver', parameters={'realtime_priority': args.realtime_priority})
        joints.wait_for_count(5, 60.0)
        r = ros.call(ros.client(SetMode, names.SET_MODE), SetMode.Request(mode=SetMode.Request.POSITION), 30.0)
        assert r.success, r.message
        pub = ros.publisher(names.COMMAND_POSITION, JointState, names.COMMAND_PUB_QOS)
        ros.wait_for_subscribers(pub, 1, 30.0)
        for psi_deg in args.psi_deg:
            psi = math.radians(psi_deg)
            t, T, q = joint_trajectory(psi, model)
            c0 = states.last.missed_cycles if states.last is not None else 0
            ts, pos = play(ros, joints, pub, t, q, args.realtime_priority)
            res, curve = evaluate(psi_deg, t, T, q, ts, pos, model)
            s = states.last
            res['driver_missed_cycles_during_run'] = int(s.missed_cycles - c0)
            res['driver_max_consecutive_missed'] = int(s.max_consecutive_missed)
            lts, lpos = play_lockstep(t, q, model)
            lres, _ = evaluate(psi_deg, t, T, q, lts, lpos, model)
            keep = ('path', 'orientation', 'tracking', 'lag')
            res['lockstep'] = {k: v for k, v in lres.items() if k.startswith(keep)}
            results.append(res)
            curves.append(curve)
            np.savetxt(os.path.join(OUT, f'e1_sim_psi{psi_deg:g}.csv'),
                       np.column_stack([ts, pos, flange(pos, model)[:, :3, 3]]), delimiter=',',
                       header='t_s,' + ','.join(model.joint_names) + ',x_m,y_m,z_m', comments='')
    with open(os.path.join(OUT, 'summary.json'), 'w', encoding='utf-8') as f:
        json.dump({'radius_m': RADIUS, 'sample_s': SAMPLE, 'realtime_priority': args.realtime_priority,
                   'load_average_at_end': os.getloadavg(), 'results': results}, f, indent=2)

    fig, axes = plt.subplots(1, len(curves), figsize=(3.2 * len(curves), 3.2), squeeze=False)
    for ax, (psi_deg, _ts, p, _e, T) in zip(axes[0], curves, strict=True):
        ax.plot(T[:, 1, 3], T[:, 2, 3], 'k-', lw=2.5, alpha=0.3, label='circle')
        ax.plot(p[:, 1], p[:, 2], 'C0-', lw=0.8, label='measured')
        ax.set_title(f'ψ = {psi_deg:g}°', fontsize=9)
        ax.set_aspect('equal')
        ax.set_xlabel('y [m]', fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0][0].set_ylabel('z [m]', fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.suptitle('E1 on the simulated arm: measured flange vs circle (x = 0.60 m)', fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(FIG, 'e1_sim_paths.png'), dpi=80)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6.4, 3.0))
    for psi_deg, ts, _p, e, _T in curves:
        ax.plot(ts, e * 1e3, lw=0.8, label=f'ψ = {psi_deg:g}°')
    ax.axhline(1.0, color='r', lw=0.8, ls='--', label='1 mm target')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('path error [mm]')
    ax.set_title('E1, simulated arm: distance of the measured flange from the circle', fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(FIG, 'e1_sim_errors.png'), dpi=80)
    plt.close(fig)

    print('\nE1 on the simulated arm (driver, position interface, one sample per 10 ms)')
    print('  psi[deg]  FK(IK) max mm  path max mm  path rms mm  orient max deg  track rms mm  lag ms  '
          'max joint step rad  missed cycles | lockstep: path max mm  rms mm  orient max deg')
    for r in results:
        lk = r['lockstep']
        print(f'  {r["psi_deg"]:8g}  {r["ik_fk_max_mm"]:13.2e}  {r["path_max_mm"]:11.3f}  {r["path_rms_mm"]:11.3f}  '
              f'{r["orientation_max_deg"]:14.3f}  {r["tracking_rms_mm"]:12.3f}  {r["lag_ms"]:6.0f}  '
              f'{r["largest_joint_step_rad"]:18.4f}  {r["driver_missed_cycles_during_run"]:13d} | '
              f'{lk["path_max_mm"]:20.3f}  {lk["path_rms_mm"]:6.3f}  {lk["orientation_max_deg"]:14.3f}')
    print(f'\nwritten {OUT}/summary.json, {FIG}/e1_sim_paths.png, {FIG}/e1_sim_errors.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
