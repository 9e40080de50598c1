#!/usr/bin/env python3
"""Experiment E4 (thesis 4.3): the equations of motion along the thesis's test profile.

``thesis_experiments.md`` E4, ``pa10_model.md`` 7.3. Joint 3 locked at 0; every other joint moves
+1 rad with a trapezoidal velocity profile (0.5 rad/s, 0.8 rad/s², 2.625 s), from q = 0 (``home``) and
q = [0, π/4, 0, π/2, 0, π/4, 0] (``bent``). The script computes and reports:

1. τ(t) from the thesis Lagrange model and from pinocchio RNEA, and their largest difference.
2. Along the trajectory: B symmetric positive definite; ``Ḃ − 2C`` skew with the Christoffel C (Ḃ
   from the exact ∂B/∂q), and not skew with the thesis's h_ijk C.
3. Energy drift of a torque-free 5 s passive swing from each start (pinocchio ABA, RK4 at 1 kHz
   and 2 kHz).
4. Tracking with the computed-torque law on a simulated arm, with the controller's model exact and
   with its masses and inertias 10 % and 20 % too large, three ways: offline (the ROS-free
   controller against an RK4 plant, torque held over each 2 ms cycle, no joint limits); the
   ``computed_torque`` node (a process, over DDS) against the lock-step simulated arm
   (:mod:`pa10_dynamics.nodes.lockstep_arm`, deterministic whatever the machine load); and the node
   with the ``pa10_driver`` sim backend in real time (figures depend on the load of the machine; with
   the node's default timeouts a stall longer than 0.1 s ends a run in the safe hold, reported).
   The ``bent`` profile leaves the S2 (±91°) and E1 (±137°) position limits, and the node refuses
   references outside them (as the driver would stop at them), so through the node only ``home``
   is tracked.

Outputs: ``out/experiments/e4/e4_dynamics.json`` and ``e4_torques.csv``; plots
``docs/figures/e4_torques.png``, ``e4_energy.png``, ``e4_tracking.png`` (offline),
``e4_tracking_node.png`` (lock-step) and ``e4_tracking_driver.png`` (real time).

Usage: ``scripts/with_env.sh python scripts/experiments/e4_dynamics.py [--no-ros] [--rate 500]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from pa10_dynamics.control import ComputedTorqueController, Gains  # noqa: E402
from pa10_dynamics.dynamics import load_dynamics  # noqa: E402
from pa10_dynamics.simulation import passive_swing, simulate_tracking  # noqa: E402
from pa10_dynamics.trajectories import E4_START_CONFIGURATIONS, e4_profile  # noqa: E402
from pa10_msgs_py.names import JOINT_NAMES  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, 'out', 'experiments', 'e4')
FIG = os.path.join(ROOT, 'docs', 'figures')
LABELS = ['S1', 'S2', 'S3', 'E1', 'E2', 'W1', 'W2']
MASS_FACTORS = (1.0, 1.1, 1.2)
#: Controller gains of the tracking runs (the node's defaults): ω = 30 rad/s, ζ = 1.
OMEGA, ZETA = 30.0, 1.0
#: Feedback bandwidth of the real-time runs on the driver: the node's default.
OMEGA_REALTIME = OMEGA
#: The node's prediction_horizon in the real-time runs [s] (its default): measurement → torque on the
#: arm over DDS (about 2 ms of round trip, the wait for the driver's next cycle, half a cycle of application).
PREDICTION_REALTIME = 0.004


def torques_and_checks(rate: float) -> dict:
    th, pn = load_dynamics('thesis'), load_dynamics('pinocchio')
    out = {}
    for name, q0 in E4_START_CONFIGURATIONS.items():
        tr = e4_profile(q0, rate)
        tau_th = np.array([th.inverse_dynamics(q, v, a) for q, v, a in zip(tr.q, tr.qd, tr.qdd)])
        tau_pn = np.array([pn.inverse_dynamics(q, v, a) for q, v, a in zip(tr.q, tr.qd, tr.qdd)])
        asym = min_eig = skew = skew_h = skew_pin = 0.0
        min_eig = np.inf
        for q, v in zip(tr.q, tr.qd):
            B = th.mass_matrix(q)
            asym = max(asym, float(np.abs(B - B.T).max()))
            min_eig = min(min_eig, float(np.linalg.eigvalsh(B).min()))
            Bdot = th.mass_matrix_derivative(q, v)
            for C, key in ((th.coriolis_matrix(q, v), 'c'), (th.coriolis_matrix_thesis(q, v), 'h'),
                           (pn.coriolis_matrix(q, v), 'p')):
                N = Bdot - 2 * C
                s = float(np.abs(N + N.T).max())
                if key == 'c':
                    skew = max(skew, s)
                elif key == 'h':
                    skew_h = max(skew_h, s)
                else:
                    skew_pin = max(skew_pin, s)
        out[name] = {
            'q_start': list(q0), 'duration_s': tr.duration, 'samples': int(tr.t.size),
            't': tr.t, 'tau_thesis': tau_th, 'tau_pinocchio': tau_pn,
            'max_abs_tau_difference_Nm': float(np.abs(tau_th - tau_pn).max()),
            'max_abs_tau_Nm': np.abs(tau_pn).max(axis=0).tolist(),
            'B_max_asymmetry': asym, 'B_min_eigenvalue': min_eig,
            'skew_christoffel_max_abs_N_plus_NT': skew,
            'skew_thesis_h_max_abs_N_plus_NT': skew_h,
            'skew_pinocchio_C_max_abs_N_plus_NT': skew_pin,
        }
    return out


def energy_drift(duration: float) -> dict:
    pn = load_dynamics('pinocchio')
    out = {}
    for name, q0 in E4_START_CONFIGURATIONS.items():
        q0 = np.array(q0)
        if not np.any(pn.gravity(q0)):
            q0 = q0 + 0.01  # straight up is an equilibrium: nudge it so that it swings
        runs = {}
        for dt in (1e-3, 5e-4):
            r = passive_swing(pn, q0, None, duration, dt)
            runs[f'{1 / dt:.0f}Hz'] = {
                'dt_s': dt, 'drift_J': r.drift, 'energy_J': float(r.energy[0]),
                'relative_drift': r.drift / max(abs(float(r.energy[0])), 1e-12),
                'max_speed_rad_s': float(np.abs(r.qd).max()), 't': r.t, 'dE': r.energy - r.energy[0],
            }
        out[name] = {'q_start': q0.tolist(), 'runs': runs}
    return out


def tracking_offline(rate: float) -> dict:
    plant = load_dynamics('pinocchio')
    out = {}
    for name, q0 in E4_START_CONFIGURATIONS.items():
        tr = e4_profile(q0, rate)
        for f in MASS_FACTORS:
            ctl = ComputedTorqueController(load_dynamics('pinocchio', mass_factor=f),
                                           gains=Gains.from_natural_frequency(OMEGA, ZETA))
            res = simulate_tracking(plant, ctl, tr, rate, substeps=4, settle=0.5)
            out[f'{name}/mass x{f:g}'] = {
                'config': name, 'mass_factor': f, 'max_error_rad': res.max_error().tolist(),
                'rms_error_rad': res.rms_error().tolist(), 't': res.t, 'error': res.error,
                'max_abs_tau_Nm': np.abs(res.tau).max(axis=0).tolist(),
            }
    return out


def _reference_msg(tr, start_ns: int):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from pa10_msgs_py.conversions import ns_to_time

    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    msg.header.stamp = ns_to_time(start_ns)
    for t, q, v, a in zip(tr.t, tr.q, tr.qd, tr.qdd):
        sec, ns = divmod(int(round(t * 1e9)), 1_000_000_000)
        msg.points.append(JointTrajectoryPoint(positions=q.tolist(), velocities=v.tolist(), accelerations=a.tolist(),
                                               time_from_start=Duration(sec=sec, nanosec=ns)))
    return msg


def _errors(tr, t, q, settle):
    from pa10_dynamics.control import Reference

    keep = (t >= 0.0) & (t <= tr.duration + settle)
    t, q = t[keep], q[keep]
    ref = Reference(tr.t, tr.q, tr.qd, tr.qdd)
    err = np.array([ref.sample(tt)[0] for tt in t]) - q
    return t, err


def tracking_lockstep(rate: float, settle: float = 0.5) -> dict:
    """The computed_torque node (a process) against the lock-step simulated arm: deterministic."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from trajectory_msgs.msg import JointTrajectory

    from pa10_dynamics.nodes.lockstep_arm import LockstepArm
    from pa10_kinematics import load_model
    from pa10_msgs_py import names
    from pa10_msgs_py.testing import RosHarness

    model = load_model()
    out = {}
    for name, q0 in E4_START_CONFIGURATIONS.items():
        tr = e4_profile(q0, rate)
        if not (np.all(tr.q >= model.q_min) and np.all(tr.q <= model.q_max)):
            continue  # the node refuses references outside the position limits (bent: S2, E1)
        for f in MASS_FACTORS:
            with RosHarness() as ros:
                status = ros.collect(names.COMPUTED_TORQUE_STATUS, DiagnosticStatus, keep=3)
                ros.run('pa10_dynamics', 'computed_torque', parameters={
                    'mass_factor': f, 'natural_frequency': [OMEGA] * 7, 'damping_ratio': [ZETA] * 7,
                    'state_timeout': 10.0, 'request_driver_hold': False,
                    'prediction_horizon': 0.0})  # the lock-step arm applies each torque at the state's time
                arm = ros.add_node(LockstepArm(model, np.array(q0), **ros.node_kwargs()))
                ros.wait_for_subscribers(arm.pub, 1, 30.0)
                arm.start()
                try:
                    status.wait_for(lambda m: bool(m) and {kv.key: kv.value for kv in m[-1].values}['status']
                                    == 'HOLDING', 30.0, 'the node holding')
                    pub = ros.publisher(names.COMPUTED_TORQUE_REFERENCE, JointTrajectory, names.TRAJECTORY_QOS)
                    ros.wait_for_subscribers(pub, 1, 20.0)
                    start_ns = arm.now_ns() + 100_000_000
                    pub.publish(_reference_msg(tr, start_ns))
                    end_ns = start_ns + int((tr.duration + settle) * 1e9)
                    ros.wait_until(lambda arm=arm, end_ns=end_ns: arm.now_ns() > end_ns, 300.0, 'the end of the run')
                finally:
                    arm.stop()
            t = np.array([s for s, _ in arm.log]) * 1e-9 - start_ns * 1e-9
            q = np.array([x for _, x in arm.log])
            t, err = _errors(tr, t, q, settle)
            out[f'{name}/mass x{f:g}'] = {
                'config': name, 'mass_factor': f, 'samples': int(t.size),
                'max_error_rad': np.abs(err).max(axis=0).tolist(),
                'rms_error_rad': np.sqrt(np.mean(err**2, axis=0)).tolist(), 't': t, 'error': err,
                'max_abs_tau_Nm': arm.max_effort.tolist(),
            }
    return out


def tracking_driver(rate: float, settle: float = 0.5, omega: float = OMEGA_REALTIME,
                    prediction: float = PREDICTION_REALTIME) -> dict:
    """Track the ``home`` E4 profile in real time: driver (sim) + computed_torque node as processes."""
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from pa10_msgs_py import names
    from pa10_msgs_py.conversions import joint_state_arrays, time_to_sec
    from pa10_msgs_py.srv import SetMode
    from pa10_msgs_py.testing import RosHarness, executable_path

    executable_path('pa10_driver', 'driver')  # raises FileNotFoundError when not installed
    name = 'home'
    q0 = np.array(E4_START_CONFIGURATIONS[name])
    tr = e4_profile(q0, rate)
    out = {}
    for f in MASS_FACTORS:
        with RosHarness() as ros:
            js = ros.collect(names.JOINT_STATES, JointState)
            cmds = ros.collect(names.COMMAND_EFFORT, JointState, qos=names.COMMAND_QOS)
            status = ros.collect(names.COMPUTED_TORQUE_STATUS, DiagnosticStatus, keep=3)
            # default timeouts: a stall longer than state_timeout (0.1 s) ends the run in a fault hold
            ros.run('pa10_driver', 'driver', parameters={'initial_positions': q0.tolist()},
                    expect_failure=True)  # its exit code at teardown is not part of E4
            ros.run('pa10_dynamics', 'computed_torque', parameters={
                'mass_factor': f, 'natural_frequency': [omega] * 7, 'damping_ratio': [ZETA] * 7,
                'prediction_horizon': prediction})
            js.wait_for_count(20, 30.0)
            ros.wait_for_publishers(names.COMMAND_EFFORT, 1, 30.0)
            res = ros.call(ros.client(SetMode, names.SET_MODE), SetMode.Request(mode=SetMode.Request.EFFORT), 20.0)
            if not res.success:
                raise RuntimeError(f'driver refused EFFORT: {res.message}')
            pub = ros.publisher(names.COMPUTED_TORQUE_REFERENCE, JointTrajectory, names.TRAJECTORY_QOS)
            ros.wait_for_subscribers(pub, 1, 20.0)
            start_ns = time.time_ns() + 1_000_000_000  # 1 s from now (transfer and parse in time), wall clock
            pub.publish(_reference_msg(tr, start_ns))
            end = start_ns * 1e-9 + tr.duration + settle
            js.wait_for(lambda m, end=end: bool(m) and time_to_sec(m[-1].header.stamp) > end, 60.0,
                        'the end of the run')
            msgs = js.snapshot()
            cm = cmds.snapshot()
            st = {kv.key: kv.value for kv in status.last.values} if status.last is not None else {}
            offset = time.time() - time.monotonic()
            latency = np.array(cmds.receive_times[:len(cm)]) + offset - np.array([time_to_sec(m.header.stamp)
                                                                                   for m in cm])
        t = np.array([time_to_sec(m.header.stamp) for m in msgs]) - start_ns * 1e-9
        q = np.array([joint_state_arrays(m)[0] for m in msgs])
        gaps = np.diff(t[(t >= 0) & (t <= tr.duration + settle)])
        t, err = _errors(tr, t, q, settle)
        out[f'{name}/mass x{f:g}'] = {
            'config': name, 'mass_factor': f, 'samples': int(t.size),
            'max_error_rad': np.abs(err).max(axis=0).tolist(),
            'rms_error_rad': np.sqrt(np.mean(err**2, axis=0)).tolist(), 't': t, 'error': err,
            'state_rate_hz': float(t.size / (tr.duration + settle)),
            'largest_state_gap_ms': float(gaps.max() * 1e3) if gaps.size else float('nan'),
            'fault_holds': int(st.get('fault_holds', -1)), 'stale_events': int(st.get('stale_events', -1)),
            'latency_median_ms': float(np.median(latency) * 1e3),
            'latency_p99_ms': float(np.percentile(latency, 99) * 1e3),
        }
    return out


# --- plots and output ---------------------------------------------------------------------------------


def plot_torques(res: dict, path: str) -> None:
    fig, axes = plt.subplots(4, 2, figsize=(9, 8.5), sharex=True)
    for j in range(7):
        ax = axes.flat[j]
        for name, style in (('home', '-'), ('bent', '--')):
            r = res[name]
            ax.plot(r['t'], r['tau_pinocchio'][:, j], style, lw=1.2, label=f'{name} (pinocchio)')
            ax.plot(r['t'][::40], r['tau_thesis'][::40, j], 'k.', ms=2.5, label='thesis' if name == 'home' else None)
        ax.set_title(f'{LABELS[j]} ({JOINT_NAMES[j]})' + (' - locked, holding torque' if j == 2 else ''), fontsize=9)
        ax.set_ylabel('τ [N·m]', fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    ax = axes.flat[7]
    for name, style in (('home', '-'), ('bent', '--')):
        r = res[name]
        ax.semilogy(r['t'], np.abs(r['tau_thesis'] - r['tau_pinocchio']).max(axis=1) + 1e-18, style, lw=1,
                    label=name)
    ax.set_title('max |τ_thesis − τ_pinocchio| over joints', fontsize=9)
    ax.set_ylabel('[N·m]', fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    axes.flat[0].legend(fontsize=7, loc='best')
    for ax in axes[-1]:
        ax.set_xlabel('t [s]', fontsize=8)
    fig.suptitle('E4: joint torques along the thesis profile (+1 rad, 0.5 rad/s, 0.8 rad/s², S3 locked)', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


def plot_energy(res: dict, path: str) -> None:
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for name, r in res.items():
        for key, run in r['runs'].items():
            ax.plot(run['t'], run['dE'], lw=1, label=f'{name}, RK4 {key}')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('E(t) − E(0) [J]')
    ax.set_title('E4: total energy of a torque-free 5 s swing (pinocchio ABA)', fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


def plot_tracking(res: dict, path: str, title: str) -> None:
    keys = list(res)
    configs = sorted({res[k]['config'] for k in keys})
    fig, axes = plt.subplots(len(MASS_FACTORS), len(configs), figsize=(max(7.0, 4.5 * len(configs)), 7), sharex=True,
                             squeeze=False)
    for k in keys:
        r = res[k]
        i = MASS_FACTORS.index(r['mass_factor'])
        ax = axes[i][configs.index(r['config'])]
        for j in range(7):
            ax.plot(r['t'], r['error'][:, j] * 1e3, lw=0.9, label=LABELS[j])
        holds = f', {r["fault_holds"]} fault hold(s): run aborted' if r.get('fault_holds', 0) > 0 else ''
        ax.set_title(f'{r["config"]}, controller masses x{r["mass_factor"]:g}: max '
                     f'{max(r["max_error_rad"]) * 1e3:.3g} mrad{holds}', fontsize=9)
        ax.set_ylabel('q_d − q [mrad]', fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=6, ncol=4)
    for ax in axes[-1]:
        ax.set_xlabel('t [s]', fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)


def _jsonable(d):
    if isinstance(d, dict):
        return {k: _jsonable(v) for k, v in d.items() if k not in ('t', 'tau_thesis', 'tau_pinocchio', 'error', 'dE')}
    if isinstance(d, (np.floating, np.integer)):
        return d.item()
    return d


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rate', type=float, default=500.0, help='trajectory sampling and control rate [Hz]')
    ap.add_argument('--swing', type=float, default=5.0, help='passive swing duration [s]')
    ap.add_argument('--no-ros', action='store_true', help='skip the tracking through the driver and the node')
    ap.add_argument('--omega-realtime', type=float, default=OMEGA_REALTIME,
                    help='feedback bandwidth of the real-time runs on the driver [rad/s]')
    ap.add_argument('--prediction', type=float, default=PREDICTION_REALTIME,
                    help='the node\'s prediction_horizon in the real-time runs [s]')
    args = ap.parse_args(argv)
    os.makedirs(OUT, exist_ok=True)
    os.makedirs(FIG, exist_ok=True)

    t0 = time.monotonic()
    tq = torques_and_checks(args.rate)
    en = energy_drift(args.swing)
    off = tracking_offline(args.rate)
    lock: dict = {}
    drv: dict = {}
    lock_note = drv_note = 'skipped (--no-ros)'
    if not args.no_ros:
        try:
            lock = tracking_lockstep(args.rate)
            lock_note = f'computed_torque node (process) + lock-step simulated arm, ω = {OMEGA:g} rad/s'
        except Exception as exc:  # noqa: BLE001 - report, keep the other results
            lock_note = f'not run: {type(exc).__name__}: {exc}'
        try:
            drv = tracking_driver(args.rate, omega=args.omega_realtime, prediction=args.prediction)
            drv_note = (f'pa10_driver sim + computed_torque node in real time, ω = {args.omega_realtime:g} rad/s, '
                        f'prediction {args.prediction * 1e3:g} ms (figures depend on the machine load)')
        except Exception as exc:  # noqa: BLE001
            drv_note = f'not run: {type(exc).__name__}: {exc}'

    plot_torques(tq, os.path.join(FIG, 'e4_torques.png'))
    plot_energy(en, os.path.join(FIG, 'e4_energy.png'))
    plot_tracking(off, os.path.join(FIG, 'e4_tracking.png'),
                  f'E4: computed-torque tracking, offline plant (RK4), 500 Hz ZOH, ω = {OMEGA:g} rad/s, ζ = {ZETA:g}')
    if lock:
        plot_tracking(lock, os.path.join(FIG, 'e4_tracking_node.png'),
                      f'E4: computed_torque node over DDS, lock-step simulated arm, ω = {OMEGA:g} rad/s')
    if drv:
        plot_tracking(drv, os.path.join(FIG, 'e4_tracking_driver.png'),
                      f'E4 (home): computed_torque node + pa10_driver sim, real time, ω = {args.omega_realtime:g} '
                      f'rad/s, prediction {args.prediction * 1e3:g} ms')
    with open(os.path.join(OUT, 'e4_torques.csv'), 'w', encoding='utf-8') as f:
        f.write('config,t,' + ','.join(f'tau_thesis_{n}' for n in LABELS) + ','
                + ','.join(f'tau_pinocchio_{n}' for n in LABELS) + '\n')
        for name, r in tq.items():
            for t, a, b in zip(r['t'], r['tau_thesis'], r['tau_pinocchio']):
                f.write(f'{name},{t:.6f},' + ','.join(f'{x:.12g}' for x in a) + ',' + ','.join(f'{x:.12g}' for x in b)
                        + '\n')
    summary = {'torques_and_checks': _jsonable(tq), 'energy': _jsonable(en), 'tracking_offline': _jsonable(off),
               'tracking_node_lockstep': _jsonable(lock), 'tracking_node_lockstep_note': lock_note,
               'tracking_driver_realtime': _jsonable(drv), 'tracking_driver_realtime_note': drv_note,
               'gains': {'omega_rad_s': OMEGA, 'zeta': ZETA}, 'rate_hz': args.rate,
               'run_time_s': time.monotonic() - t0}
    with open(os.path.join(OUT, 'e4_dynamics.json'), 'w', encoding='utf-8') as f:
        json.dump(summary, f, indent=2)

    print('\nE4: equations of motion along the thesis profile')
    print(f'{"start":6s} {"max|Δτ| N·m":>12s} {"B asym":>9s} {"B min eig":>10s} {"skew Chr.":>10s} '
          f'{"skew h_ijk":>11s} {"skew pin C":>11s}')
    for name, r in tq.items():
        print(f'{name:6s} {r["max_abs_tau_difference_Nm"]:12.2e} {r["B_max_asymmetry"]:9.1e} '
              f'{r["B_min_eigenvalue"]:10.3e} {r["skew_christoffel_max_abs_N_plus_NT"]:10.1e} '
              f'{r["skew_thesis_h_max_abs_N_plus_NT"]:11.3g} {r["skew_pinocchio_C_max_abs_N_plus_NT"]:11.1e}')
    print(f'\nEnergy drift of a torque-free {args.swing:g} s swing (max |E(t) − E(0)|)')
    for name, r in en.items():
        for key, run in r['runs'].items():
            print(f'{name:6s} RK4 {key:7s} drift {run["drift_J"]:.3e} J of {run["energy_J"]:.2f} J '
                  f'(relative {run["relative_drift"]:.2e}), max speed {run["max_speed_rad_s"]:.1f} rad/s')
    for title, res in (('offline plant', off), (f'node, lock-step ({lock_note})', lock),
                       (f'driver, real time ({drv_note})', drv)):
        print(f'\nTracking, {title}: max / RMS error per joint [mrad]')
        for k, r in res.items():
            mx = ' '.join(f'{v * 1e3:6.3f}' for v in r['max_error_rad'])
            rms = ' '.join(f'{v * 1e3:6.3f}' for v in r['rms_error_rad'])
            extra = (f'  (fault holds {r["fault_holds"]}, state rate {r["state_rate_hz"]:.0f} Hz, '
                     f'largest gap {r["largest_state_gap_ms"]:.1f} ms, '
                     f'latency median {r["latency_median_ms"]:.2f} ms, p99 {r["latency_p99_ms"]:.1f} ms)'
                     if 'latency_median_ms' in r else '')
            print(f'{k:16s} max [{mx}]  rms [{rms}]{extra}')
    print(f'\nwritten: {OUT}/e4_dynamics.json, e4_torques.csv; {FIG}/e4_*.png ({summary["run_time_s"]:.1f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
