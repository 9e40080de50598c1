#!/usr/bin/env python3
"""Experiment E3 (thesis_experiments.md): velocity-level control along four paths at four arm angles.

Each of E3a-E3d (lines along Y, Z, Y+Z, and the r = 0.15 m circle), at ψ ∈ {0, π/6, π/3, π/2}, starts
from the IK solution at the path's first point (GC = (+1, +1, +1), flange "forward") and is driven by
a stream of base-frame twists (the path's velocity, zero angular velocity) for 10 s, then a zero
twist while the arm settles (``--settle`` s). Twice: the servo in ``thesis`` mode (the thesis's
open-loop ``Jᵀ(JJᵀ)⁻¹ v``) and in ``normal`` mode (anti-drift feedback, arm angle held in the null
space, damping, smoothing, limits).

Transports:

* ``ros`` (default): the real executables through DDS, one fresh pair per run, each in its own
  ROS domain (:class:`pa10_msgs_py.testing.RosHarness`): ``pa10_driver driver`` (sim backend,
  started at the run's first configuration) and ``pa10_kinematics servo`` (``mode`` parameter); this
  script publishes ``servo/twist`` at 500 Hz and records ``joint_states``.
* ``physics``: ROS-free closed loop, the servo core, the driver's controller and
  :class:`pa10_driver.sim.ArmPhysics` (speed mode, the controller's velocity loop) stepped together
  at the servo rate; deterministic.

Figures per run, from the measured joint states (the simulated arm): max and RMS path error [mm]
(distance of the flange from the path: the line, or the circle), final position error [mm] (from
the path's end point after settling), orientation drift [deg] (largest angle from the start
orientation while the path runs; and separately after it, during the stop and the settling),
arm-angle drift [deg] (largest |ψ − ψ0|), peak joint speed as a fraction of its limit.

Writes ``out/experiments/e3/e3_servo_<transport>.json`` and ``.csv``,
``docs/figures/e3_path_error_<transport>.png`` and ``docs/figures/e3_arm_angle_<transport>.png``;
prints a summary table.

``--ik-check`` prints instead, per path and ψ, what following the path with the arm angle held
exactly needs (analytic IK along the path: condition numbers of J and of ``[J; J_ψ]``, smallest
|sin q6|, peak joint speed, acceleration and jerk against the limits): at ψ = 0 the circle E3d
passes the top with q2 ≈ 6° and q6 ≈ 3° (S1 nearly along S3 and E2 along W2), where the held arm
angle needs the wrist beyond its acceleration and jerk limits.

Usage: ``scripts/with_env.sh python scripts/experiments/e3_servo.py [--transport ros|physics]``.
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import math
import os
import sys
import threading
import time

import numpy as np

from pa10_kinematics import arm_angle, fk, load_model
from pa10_kinematics.ik import ik
from pa10_kinematics.paths import EXPERIMENT_ARM_ANGLES, FORWARD_ROTATION, WORKSPACE_CENTRE

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, 'out', 'experiments', 'e3')
FIG = os.path.join(ROOT, 'docs', 'figures')
C = np.array(WORKSPACE_CENTRE)
DURATION = 10.0  # [s]
RATE = 500.0  # servo and twist rate [Hz]
CIRCLE_R = 0.15  # [m]
OMEGA = 0.2 * math.pi  # circle angular speed [rad/s]
LINES = {
    'E3a': np.array([0.0, 0.1, 0.0]),
    'E3b': np.array([0.0, 0.0, 0.1]),
    'E3c': np.array([0.0, 0.1, 0.1]),
}
TRAJECTORIES = ('E3a', 'E3b', 'E3c', 'E3d')
#: Zero twists the ros transport streams before the path starts [s].
LEAD_IN = 0.3
#: SCHED_FIFO priority of the ros transport's twist stream (below the servo loop's 40 and the driver's 50).
CLIENT_PRIORITY = 30
#: Extra facts of the last run (transport specific), copied into its figures.
RUN_NOTES: dict = {}


def path_start(traj: str) -> np.ndarray:
    """First point of a path [m]."""
    return C + np.array([0.0, CIRCLE_R, 0.0]) if traj == 'E3d' else C - LINES[traj]


def path_end(traj: str) -> np.ndarray:
    """Last point of a path [m]."""
    return path_start(traj) if traj == 'E3d' else C + LINES[traj]


def twist_at(traj: str, t: float) -> np.ndarray:
    """Commanded base-frame twist ``(6,)`` at time ``t`` [s] (zero outside [0, DURATION))."""
    v = np.zeros(6)
    if t < 0.0 or t >= DURATION:
        return v
    if traj == 'E3d':
        th = OMEGA * t  # counter-clockwise seen from +x: y = r cos θ, z = r sin θ
        v[1], v[2] = -CIRCLE_R * OMEGA * math.sin(th), CIRCLE_R * OMEGA * math.cos(th)
    else:
        v[:3] = 2.0 * LINES[traj] / DURATION
    return v


def path_error(traj: str, p: np.ndarray) -> np.ndarray:
    """Distance [m] of the points ``p`` ``(N, 3)`` from the path's geometry."""
    if traj == 'E3d':
        radial = np.hypot(p[:, 1] - C[1], p[:, 2] - C[2]) - CIRCLE_R
        return np.hypot(radial, p[:, 0] - C[0])
    a = path_start(traj)
    u = LINES[traj] / np.linalg.norm(LINES[traj])
    r = p - a
    return np.linalg.norm(r - np.outer(r @ u, u), axis=1)


def start_configuration(traj: str, psi: float, model) -> np.ndarray:
    """IK at the path's first point (GC = +1, +1, +1)."""
    T = np.eye(4)
    T[:3, :3] = FORWARD_ROTATION
    T[:3, 3] = path_start(traj)
    return ik(T, psi, model=model)


# --- transports ------------------------------------------------------------------------------------

def run_physics(traj: str, psi: float, mode: str, settle: float, model,
                **overrides) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ROS-free closed loop in lock-step; returns ``(t, q, qd)`` of the measured arm.

    The servo core's command goes through the driver's :class:`pa10_driver.controller.Controller`
    (VELOCITY mode; in normal mode as position + velocity, as the node sends it) to the simulated
    arm, each stepped once per cycle.
    """
    from pa10_driver.controller import Controller, ControllerConfig, Mode
    from pa10_driver.sim import ArmPhysics
    from pa10_kinematics.servo import CommandKind, Servo, ServoCommand, ServoParams

    dt = 1.0 / RATE
    q0 = start_configuration(traj, psi, model)
    arm = ArmPhysics(model, q0)
    servo = Servo(ServoParams(mode=mode, **overrides), model, dt)
    ctrl = Controller(model, ControllerConfig(cycle_period=dt), enabled=True)
    axes = np.arange(7)
    n = int(round((DURATION + settle) * RATE))
    ts, qs, qds = [], [], []
    state = arm.state
    ctrl.compute(state, 0.0, dt)
    ctrl.request_mode(Mode.VELOCITY)
    for i in range(n):
        t = i * dt
        c = ServoCommand(kind=CommandKind.TWIST, stamp=t, twist=twist_at(traj, t))
        out = servo.step(c, t, dt, measured=state.position)
        if mode == 'normal':
            ctrl.command_velocity(axes, out.velocity, t, position=out.position, position_time=t + dt)
        else:
            ctrl.command_velocity(axes, out.velocity, t)
        state = arm.step(ctrl.compute(state, t, dt), dt)
        ts.append(t + dt)
        qs.append(state.position.copy())
        qds.append(state.velocity.copy())
    return np.array(ts), np.array(qs), np.array(qds)


def run_ros(traj: str, psi: float, mode: str, settle: float, model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Through DDS with the real driver (sim) and servo executables; returns ``(t, q, qd)``."""
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import JointState

    from pa10_msgs_py import names
    from pa10_msgs_py.conversions import joint_state_arrays, time_to_sec
    from pa10_msgs_py.msg import ServoStatus
    from pa10_msgs_py.node_main import GIL_SWITCH_INTERVAL
    from pa10_msgs_py.realtime import set_realtime
    from pa10_msgs_py.srv import SetMode
    from pa10_msgs_py.testing import RosHarness

    q0 = start_configuration(traj, psi, model)
    # The driver's exit code is not this experiment's business (its shutdown is checked by its own tests).
    with RosHarness(check_exit_codes=False) as ros:
        ros.run('pa10_driver', 'driver', parameters={'initial_positions': [float(x) for x in q0]})
        ros.run('pa10_kinematics', 'servo', parameters={'mode': mode})
        js = ros.collect(names.JOINT_STATES, JointState)
        status = ros.collect(names.SERVO_STATUS, ServoStatus)
        js.wait_for_count(5, 60.0)
        status.wait_for_count(1, 60.0)
        res = ros.call(ros.client(SetMode, names.SET_MODE), SetMode.Request(mode=SetMode.Request.VELOCITY), 30.0)
        if not res.success:
            raise RuntimeError(f'driver refused VELOCITY mode: {res.message}')
        pub = ros.publisher(names.SERVO_TWIST, TwistStamped, names.COMMAND_PUB_QOS)
        ros.wait_for_subscribers(pub, 1, 30.0)
        js.clear()
        clock = ros.node.get_clock()
        # The path starts after a lead-in of zero twists: the first samples of a best-effort stream
        # can be lost while the match settles, and a path that starts with them lost starts late
        # (each lost 2 ms shifts the circle by 0.19 mm, ends a line 0.04 mm short).
        t_start = clock.now().nanoseconds * 1e-9 + LEAD_IN
        period = 1.0 / RATE
        stop = threading.Event()

        def publish() -> None:
            # The client's stream is the experiment's input: a stall in it is a gap the servo
            # rightly holds the last twist over (a 90 ms gap on the circle bends the path by
            # 0.2 mm), so the stream runs as the servo's loop does, under SCHED_FIFO where allowed.
            set_realtime(CLIENT_PRIORITY)
            nxt = time.monotonic()
            while not stop.is_set():
                now = clock.now()
                t = now.nanoseconds * 1e-9 - t_start
                if t > DURATION + settle:
                    break
                m = TwistStamped()
                m.header.stamp = now.to_msg()
                m.header.frame_id = names.BASE_FRAME
                v = twist_at(traj, t)
                m.twist.linear.x, m.twist.linear.y, m.twist.linear.z = (float(x) for x in v[:3])
                pub.publish(m)
                nxt += period
                d = nxt - time.monotonic()
                if d > 0:
                    stop.wait(d)

        th = threading.Thread(target=publish, daemon=True)
        switch = sys.getswitchinterval()
        sys.setswitchinterval(GIL_SWITCH_INTERVAL)  # as in the suite's nodes (node_main)
        # This process is the servo's client: a full garbage collection over the thousands of
        # collected joint_states (tens of ms) would stall the twist stream past the servo's 0.1 s
        # timeout and make the servo halt, measuring the client instead of the servo.
        gc.disable()
        try:
            th.start()
            th.join(DURATION + settle + 30.0)
        finally:
            gc.enable()
            sys.setswitchinterval(switch)
        stop.set()
        msgs = js.snapshot()
        t_end = t_start + DURATION
        stale = sum(1 for m in status.snapshot() if m.code == ServoStatus.COMMAND_TIMEOUT
                    and time_to_sec(m.header.stamp) < t_end)
        RUN_NOTES['timeouts_during_path'] = stale
        if os.environ.get('E3_DEBUG'):
            for proc in ros.processes:
                print(proc.report()[-1500:])
    t, q, qd = [], [], []
    for m in msgs:
        pos, vel, _ = joint_state_arrays(m, model.joint_names)
        t.append(time_to_sec(m.header.stamp) - t_start)
        q.append(pos)
        qd.append(vel)
    return np.array(t), np.array(q), np.array(qd)


# --- feasibility of the held arm angle ------------------------------------------------------------

def path_point(traj: str, t: float) -> np.ndarray:
    """Point of a path at time ``t`` [s] (0 <= t <= DURATION) [m]."""
    if traj == 'E3d':
        th = OMEGA * t
        return C + np.array([0.0, CIRCLE_R * math.cos(th), CIRCLE_R * math.sin(th)])
    return path_start(traj) + 2.0 * LINES[traj] * t / DURATION


def ik_feasibility(traj: str, psi: float, model, dt: float = 0.002) -> dict:
    """What following a path with the arm angle held exactly at ``psi`` needs (analytic IK).

    The IK solution (GC = +1, +1, +1, each seed the previous solution) at every ``dt`` along the
    path: the largest condition number of the flange Jacobian J and of ``[J; J_ψ]`` (the task with
    the arm angle held), the smallest |sin q6|, and the peak joint speed, acceleration and jerk as
    fractions of the model's limits (finite differences of the IK path).
    """
    from pa10_kinematics.servo_kinematics import servo_kinematics

    ts = np.arange(0.0, DURATION + 1e-9, dt)
    qs, seed = [], None
    for t in ts:
        T = np.eye(4)
        T[:3, :3] = FORWARD_ROTATION
        T[:3, 3] = path_point(traj, float(t))
        seed = ik(T, psi, seed=seed, model=model)
        qs.append(seed)
    q = np.array(qs)
    kap, kap_held = [], []
    for x in q[::10]:
        k = servo_kinematics(x.tolist(), model)
        sv = np.linalg.svd(k.J, compute_uv=False)
        sa = np.linalg.svd(np.vstack((k.J, k.J_psi)), compute_uv=False)
        kap.append(sv[0] / sv[-1])
        kap_held.append(sa[0] / sa[-1])
    qd = np.gradient(q, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    qddd = np.gradient(qdd, dt, axis=0)
    i = int(np.argmax(kap))
    return {
        'kappa_J_max': float(max(kap)), 'kappa_J_max_t': float(ts[::10][i]),
        'q_at_kappa_J_max_deg': np.degrees(q[::10][i]).round(1).tolist(),
        'kappa_held_max': float(max(kap_held)), 'min_abs_sin_q6': float(np.min(np.abs(np.sin(q[:, 5])))),
        'speed_fraction': float(np.max(np.abs(qd) / model.velocity_limits)),
        'acceleration_fraction': float(np.max(np.abs(qdd) / model.acceleration_limits)),
        'jerk_fraction': float(np.max(np.abs(qddd) / model.jerk_limits)),
    }


def print_ik_feasibility(trajs: tuple[str, ...], model) -> None:
    print('| path | ψ [deg] | max κ(J) | at t [s] | max κ([J; J_ψ]) | min |sin q6| | peak speed / acc. / jerk '
          '/ limit |')
    print('|---|---|---|---|---|---|---|')
    for traj in trajs:
        for psi in EXPERIMENT_ARM_ANGLES:
            r = ik_feasibility(traj, psi, model)
            print(f'| {traj} | {math.degrees(psi):.0f} | {r["kappa_J_max"]:.1f} | {r["kappa_J_max_t"]:.2f} | '
                  f'{r["kappa_held_max"]:.1f} | {r["min_abs_sin_q6"]:.3f} | {r["speed_fraction"]:.2f} / '
                  f'{r["acceleration_fraction"]:.2f} / {r["jerk_fraction"]:.2f} |', flush=True)


# --- figures -----------------------------------------------------------------------------------------

def figures(traj: str, psi: float, t: np.ndarray, q: np.ndarray, qd: np.ndarray, model) -> dict:
    """The E3 figures of one run (module docstring) plus the time series for the plots."""
    F = fk(q, model)
    p = F[:, :3, 3]
    moving = (t >= 0.0) & (t <= DURATION)
    err = path_error(traj, p)
    R0 = FORWARD_ROTATION
    cosang = np.clip((np.einsum('nij,ij->n', F[:, :3, :3], R0) - 1.0) / 2.0, -1.0, 1.0)
    ori = np.degrees(np.arccos(cosang))
    psis = np.array([arm_angle(x, model) for x in q[::5]])
    dpsi = np.degrees(np.abs(np.remainder(psis - psi + math.pi, 2 * math.pi) - math.pi))
    speed = np.max(np.abs(qd) / np.asarray(model.velocity_limits), axis=1)
    return {
        'path_error_max_mm': float(1e3 * err[moving].max()),
        'path_error_rms_mm': float(1e3 * math.sqrt(np.mean(err[moving] ** 2))),
        'path_error_max_incl_settle_mm': float(1e3 * err.max()),
        'final_position_error_mm': float(1e3 * np.linalg.norm(p[-1] - path_end(traj))),
        'orientation_drift_deg': float(ori[moving].max()),
        'orientation_drift_stop_deg': float(ori[t > DURATION].max()) if np.any(t > DURATION) else 0.0,
        'arm_angle_drift_deg': float(dpsi.max()),
        'peak_joint_speed_fraction': float(speed.max()),
        'samples': int(len(t)),
        '_t': t, '_err': err, '_psi_t': t[::5], '_dpsi': dpsi,
    }


def plot(results: list[dict], transport: str) -> None:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    os.makedirs(FIG, exist_ok=True)
    for key, ylabel, name, scale in (('_err', 'path error [mm]', f'e3_path_error_{transport}.png', 1e3),
                                     ('_dpsi', '|ψ − ψ0| [deg]', f'e3_arm_angle_{transport}.png', 1.0)):
        fig, axes = plt.subplots(2, 4, figsize=(12, 5.2), sharex=True)
        for r in results:
            row = 0 if r['mode'] == 'thesis' else 1
            col = TRAJECTORIES.index(r['trajectory'])
            tt = r['_t'] if key == '_err' else r['_psi_t']
            axes[row, col].plot(tt, np.maximum(scale * r[key], 1e-6), lw=0.8,
                                label=f'ψ = {math.degrees(r["psi"]):.0f}°')
        for col, tr in enumerate(TRAJECTORIES):
            axes[0, col].set_title(f'{tr} thesis')
            axes[1, col].set_title(f'{tr} normal')
            axes[1, col].set_xlabel('t [s]')
        for row in range(2):
            axes[row, 0].set_ylabel(ylabel)
            for col in range(4):
                axes[row, col].set_yscale('log')
                axes[row, col].grid(True, lw=0.3)
        axes[0, TRAJECTORIES.index(results[0]['trajectory'])].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(FIG, name), dpi=70)
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--transport', choices=('ros', 'physics'), default='ros')
    ap.add_argument('--settle', type=float, default=2.0, help='zero-twist time after the path [s]')
    ap.add_argument('--only', default='', help='comma-separated trajectories (E3a,...) for a quick run')
    ap.add_argument('--ik-check', action='store_true',
                    help='only print what each path needs with the arm angle held exactly (analytic IK)')
    args = ap.parse_args(argv)
    model = load_model()
    if args.ik_check:
        print_ik_feasibility(tuple(x for x in args.only.split(',') if x) or TRAJECTORIES, model)
        return 0
    run = run_ros if args.transport == 'ros' else run_physics
    trajs = tuple(x for x in args.only.split(',') if x) or TRAJECTORIES
    results = []
    for traj in trajs:
        for psi in EXPERIMENT_ARM_ANGLES:
            for mode in ('thesis', 'normal'):
                t0 = time.monotonic()
                RUN_NOTES.clear()
                try:
                    t, q, qd = run(traj, psi, mode, args.settle, model)
                except Exception as exc:  # noqa: BLE001 - one failed run must not lose the others
                    print(f'{traj} ψ={math.degrees(psi):4.0f}° {mode:6s} FAILED: {exc!r}'[:300], flush=True)
                    continue
                r = figures(traj, psi, t, q, qd, model)
                r.update(trajectory=traj, psi=psi, mode=mode, transport=args.transport, **RUN_NOTES)
                results.append(r)
                print(f'{traj} ψ={math.degrees(psi):4.0f}° {mode:6s} path max {r["path_error_max_mm"]:9.3f} mm '
                      f'rms {r["path_error_rms_mm"]:8.3f} final {r["final_position_error_mm"]:8.3f} mm '
                      f'ori {r["orientation_drift_deg"]:7.3f}° ψ {r["arm_angle_drift_deg"]:7.3f}° '
                      f'speed {r["peak_joint_speed_fraction"]:5.2f} ({time.monotonic() - t0:.1f} s)', flush=True)
    os.makedirs(OUT, exist_ok=True)
    clean = [{k: v for k, v in r.items() if not k.startswith('_')} for r in results]
    with open(os.path.join(OUT, f'e3_servo_{args.transport}.json'), 'w', encoding='utf-8') as f:
        json.dump({'transport': args.transport, 'duration_s': DURATION, 'rate_hz': RATE, 'runs': clean}, f, indent=1)
    with open(os.path.join(OUT, f'e3_servo_{args.transport}.csv'), 'w', newline='', encoding='utf-8') as f:
        w = csv.DictWriter(f, fieldnames=sorted({k for r in clean for k in r}))
        w.writeheader()
        w.writerows(clean)
    plot(results, args.transport)
    print('\n| path | ψ [deg] | mode | path err max [mm] | RMS [mm] | final [mm] | orient. drift [deg] | '
          'ψ drift [deg] | peak speed / limit |')
    print('|---|---|---|---|---|---|---|---|---|')
    for r in clean:
        print(f'| {r["trajectory"]} | {math.degrees(r["psi"]):.0f} | {r["mode"]} | {r["path_error_max_mm"]:.3f} | '
              f'{r["path_error_rms_mm"]:.3f} | {r["final_position_error_mm"]:.3f} | {r["orientation_drift_deg"]:.4f} | '
              f'{r["arm_angle_drift_deg"]:.3f} | {r["peak_joint_speed_fraction"]:.2f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
