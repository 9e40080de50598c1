#!/usr/bin/env python3
"""Benchmark: the analytic PA10 IK against pinocchio's damped least-squares IK, batch throughput, and
the ``solve_ik`` service round trip over DDS. Prints one table (and writes JSON to
``bench/results/bench_ik.json``). Exits 0; speed targets are reported, never asserted.

Same random reachable poses for every solver: ``T = fk(q)`` for ``q`` uniform inside the joint limits,
away from the singular sets (|sin q4|, |sin q6| > 0.05, wrist and elbow > 0.05 from the S1 axis).

Solvers:
* ``analytic ik (psi, gc of q)``: :func:`pa10_kinematics.ik` with the generating arm angle and
  configuration (a caller that knows which branch it wants, e.g. along a path).
* ``analytic solve_ik NEAREST_TO_SEED / MAX_LIMIT_MARGIN, any gc``: the complete request the
  service serves (feasible intervals of all 8 configurations, choice of ψ and GC): cold = seed is the
  ready pose, warm = seed is the perturbed solution.
* ``pinocchio DLS``: the damped least-squares loop of pinocchio's documented IK example
  (``log6`` error, ``Jlog6``-corrected frame Jacobian, ``damp = 1e-12``, step 0.1, ``eps = 1e-4``,
  1000 iterations at most) for the ``pa10_flange`` frame; cold = from the ready pose, warm = from
  the solution perturbed by N(0, 0.05 rad). Success = converged and inside the joint limits
  (``converged`` counts convergence alone).

Usage: ``scripts/with_env.sh python bench/bench_ik.py [--n 300] [--batch 100000] [--calls 300] [--no-dds]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from pa10_kinematics import arm_angle, fk, global_configuration, ik, ik_batch, ik_batch_all, load_model, wrist_centre
from pa10_kinematics.ik import MAX_LIMIT_MARGIN, NEAREST_TO_SEED, solve_ik


def random_poses(model, n, rng):
    qs = []
    while len(qs) < n:
        q = rng.uniform(model.q_min, model.q_max)
        w = wrist_centre(q, model)
        if min(abs(math.sin(q[3])), abs(math.sin(q[5])), math.hypot(w[0], w[1]), abs(math.sin(q[1]))) > 0.05:
            qs.append(q)
    qs = np.array(qs)
    return qs, fk(qs, model)


def pose_error(T, T_ref):
    """Largest of the position error [m] and the rotation error [rad] (||R - R_ref||_F / sqrt 2 ~ angle)."""
    dp = float(np.linalg.norm(T[:3, 3] - T_ref[:3, 3]))
    return max(dp, float(np.linalg.norm(T[:3, :3] - T_ref[:3, :3])) / math.sqrt(2.0))


def stats(times_s, ok):
    t = np.array(times_s) * 1e6
    return {'n': len(t), 'success': float(np.mean(ok)) if len(ok) else math.nan,
            'median_us': float(np.median(t)), 'p99_us': float(np.percentile(t, 99)), 'mean_us': float(np.mean(t))}


# --- pinocchio ---------------------------------------------------------------------------------

def pinocchio_model(model):
    import pinocchio as pin

    try:
        from pa10_kinematics.urdf import urdf_string

        pm = pin.buildModelFromXML(urdf_string(model))
        source = 'pa10_kinematics.urdf.urdf_string'
    except ImportError:
        pm = pin.Model()
        parent, M = 0, pin.SE3(np.eye(3), np.array([0.0, 0.0, model.d_bs]))
        for i in range(7):
            jid = pm.addJoint(parent, pin.JointModelRZ(), M, model.joint_names[i])
            pm.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.05), pin.SE3.Identity())
            ca, sa = math.cos(model.dh_alpha[i]), math.sin(model.dh_alpha[i])
            R = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
            M = pin.SE3(R, np.array([0.0, 0.0, model.dh_d[i]]))
            parent = jid
        pm.lowerPositionLimit[:] = model.q_min
        pm.upperPositionLimit[:] = model.q_max
        flange = M * pin.SE3(np.eye(3), np.array([0.0, 0.0, model.d_wf]))
        pm.addFrame(pin.Frame(model.flange_frame, parent, 0, flange, pin.FrameType.OP_FRAME))
        source = 'DH table (bench)'
    return pm, source


def pinocchio_dls(pin, pm, data, fid, oMdes, q0, eps=1e-4, it_max=1000, dt=1e-1, damp=1e-12):
    """Pinocchio's documented DLS IK loop for a frame; returns (q, converged, iterations)."""
    q = q0.copy()
    eye6 = np.eye(6)
    for i in range(it_max):
        pin.framesForwardKinematics(pm, data, q)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log(iMd).vector
        if np.linalg.norm(err) < eps:
            return q, True, i
        J = pin.computeFrameJacobian(pm, data, q, fid)  # LOCAL frame
        J = -pin.Jlog6(iMd.inverse()) @ J
        v = -J.T @ np.linalg.solve(J @ J.T + damp * eye6, err)
        q = pin.integrate(pm, q, v * dt)
    return q, False, it_max


def bench_pinocchio(model, qs, Ts, rng):
    import pinocchio as pin

    pm, source = pinocchio_model(model)
    data = pm.createData()
    fid = pm.getFrameId(model.flange_frame)
    # the pinocchio model must be our FK
    for q, T in zip(qs[:20], Ts[:20], strict=False):
        pin.framesForwardKinematics(pm, data, q)
        assert np.allclose(data.oMf[fid].homogeneous, T, atol=1e-9), 'pinocchio model disagrees with fk'
    out = {}
    for label, starts in (('cold', [model.ready_pose.copy() for _ in qs]),
                          ('warm', [q + rng.normal(0.0, 0.05, 7) for q in qs])):
        times, ok, conv, iters = [], [], [], []
        for q_start, T in zip(starts, Ts, strict=False):
            oMdes = pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())
            t0 = time.perf_counter()
            q, converged, it = pinocchio_dls(pin, pm, data, fid, oMdes, np.asarray(q_start, dtype=float))
            times.append(time.perf_counter() - t0)
            within = bool(np.all((q >= model.q_min) & (q <= model.q_max)))
            conv.append(converged)
            ok.append(converged and within)
            iters.append(it)
        s = stats(times, ok)
        s['converged'] = float(np.mean(conv))
        s['median_iterations'] = float(np.median(iters))
        out[label] = s
    out['model_source'] = source
    return out


# --- the analytic IK ---------------------------------------------------------------------------

def bench_analytic(model, qs, Ts, rng):
    out = {}
    psis = [arm_angle(q, model) for q in qs]
    gcs = [global_configuration(q) for q in qs]
    # warm-up
    for T, p, g in zip(Ts[:50], psis, gcs, strict=False):
        ik(T, p, g, model=model)
    times, ok = [], []
    for T, p, g in zip(Ts, psis, gcs, strict=False):
        t0 = time.perf_counter()
        q = ik(T, p, g, model=model)
        times.append(time.perf_counter() - t0)
        ok.append(pose_error(fk(q, model), T) < 1e-9)
    out['ik_fixed'] = stats(times, ok)
    times = []
    for T, p in zip(Ts, psis, strict=False):
        t0 = time.perf_counter()
        from pa10_kinematics import ik_all

        ik_all(T, p, model=model)
        times.append(time.perf_counter() - t0)
    out['ik_all8'] = stats(times, [True] * len(times))
    for label, seeds in (('cold', [model.ready_pose.copy() for _ in qs]),
                         ('warm', [q + rng.normal(0.0, 0.05, 7) for q in qs])):
        for mode, name in ((NEAREST_TO_SEED, 'nearest_to_seed'), (MAX_LIMIT_MARGIN, 'max_limit_margin')):
            times, ok = [], []
            for T, s in zip(Ts, seeds, strict=False):
                t0 = time.perf_counter()
                try:
                    r = solve_ik(T, mode, 0.0, -1, s, model)
                    good = True
                except Exception:  # noqa: BLE001 - counted as a failure
                    good = False
                times.append(time.perf_counter() - t0)
                if good:
                    q = r.solution.q
                    good = pose_error(fk(q, model), T) < 1e-9 and bool(np.all(model.within_limits(q)))
                ok.append(good)
            out[f'solve_ik_{name}_{label}'] = stats(times, ok)
    return out


def bench_batch(model, n, rng):
    qs = rng.uniform(model.q_min, model.q_max, size=(n, 7))
    Ts = fk(qs, model)
    psis = np.array([0.0] * n)
    ik_batch(Ts[:1000], psis[:1000], model=model)
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        ik_batch(Ts, psis, model=model)
        best = min(best, time.perf_counter() - t0)
    best_all = math.inf
    for _ in range(2):
        t0 = time.perf_counter()
        ik_batch_all(Ts, psis, model=model)
        best_all = min(best_all, time.perf_counter() - t0)
    return {'n': n, 'solves_per_s': n / best, 'solves_per_s_all8': 8 * n / best_all}


# --- the service over DDS ------------------------------------------------------------------------

def bench_service(qs, Ts, calls):
    import threading

    from pa10_msgs_py import names
    from pa10_msgs_py.conversions import matrix_to_pose
    from pa10_msgs_py.srv import SolveIK
    from pa10_msgs_py.testing import RosHarness

    out = {}
    with RosHarness() as ros:
        ros.run('pa10_kinematics', 'ik_service')
        cli = ros.client(SolveIK, names.SOLVE_IK)
        ros.wait_for_service(cli, timeout=30.0)
        for _ in range(5):  # the first response can be lost while discovery completes (see test_ik_service.py)
            try:
                ros.call(cli, SolveIK.Request(), timeout=3.0)
                break
            except AssertionError:
                continue
        for label, mode in (('fixed', SolveIK.Request.FIXED), ('max_limit_margin', SolveIK.Request.MAX_LIMIT_MARGIN)):
            times, ok, lost = [], [], 0
            for k in range(calls + 20):
                i = k % len(qs)
                req = SolveIK.Request()
                req.target = matrix_to_pose(Ts[i])
                req.arm_angle = float(arm_angle(qs[i]))
                req.arm_angle_mode = mode
                req.configuration = int(sum(1 << b for b, g in enumerate(global_configuration(qs[i])) if g < 0))
                done = threading.Event()
                t0 = time.perf_counter()
                fut = cli.call_async(req)
                fut.add_done_callback(lambda _f, ev=done: ev.set())
                if not done.wait(5.0):
                    cli.remove_pending_request(fut)
                    lost += 1
                    print(f'  (call {k} of {label} got no answer within 5 s; counted as a failure)', file=sys.stderr)
                    continue
                dt = time.perf_counter() - t0
                if k >= 20:  # the first calls warm up discovery and caches
                    times.append(dt)
                    ok.append(fut.result().success)
            out[label] = stats(times, ok + [False] * lost)
            out[label]['lost'] = lost
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--n', type=int, default=300, help='random poses for the per-solve comparison')
    ap.add_argument('--batch', type=int, default=100_000, help='poses for the batch throughput')
    ap.add_argument('--calls', type=int, default=300, help='service calls per mode')
    ap.add_argument('--no-dds', action='store_true', help='skip the service round trip')
    ap.add_argument('--seed', type=int, default=2007)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    model = load_model()
    qs, Ts = random_poses(model, args.n, rng)
    res = {'poses': args.n, 'machine_load': os.getloadavg()}
    res['analytic'] = bench_analytic(model, qs, Ts, rng)
    try:
        res['pinocchio'] = bench_pinocchio(model, qs, Ts, rng)
    except ImportError as exc:
        res['pinocchio'] = {'error': str(exc)}
    res['batch'] = bench_batch(model, args.batch, rng)
    if not args.no_dds:
        res['service'] = bench_service(qs, Ts, args.calls)

    a, p = res['analytic'], res['pinocchio']
    rows = [
        ('analytic ik(T, psi, gc)', a['ik_fixed']),
        ('analytic ik_all (8 configurations)', a['ik_all8']),
        ('analytic solve_ik NEAREST_TO_SEED cold', a['solve_ik_nearest_to_seed_cold']),
        ('analytic solve_ik NEAREST_TO_SEED warm', a['solve_ik_nearest_to_seed_warm']),
        ('analytic solve_ik MAX_LIMIT_MARGIN cold', a['solve_ik_max_limit_margin_cold']),
    ]
    if 'cold' in p:
        rows += [('pinocchio DLS cold (ready pose)', p['cold']), ('pinocchio DLS warm (perturbed)', p['warm'])]
    print(f'\nPA10 IK benchmark: {args.n} random reachable poses (load avg {res["machine_load"][0]:.2f})')
    print(f'{"solver":44s} {"success":>8s} {"median":>11s} {"p99":>11s}')
    for name, s in rows:
        print(f'{name:44s} {100 * s["success"]:7.1f}% {s["median_us"]:9.1f}us {s["p99_us"]:9.1f}us')
    if 'cold' in p:
        pc, pw = p['cold'], p['warm']
        print(f'  (pinocchio converged: cold {100 * pc["converged"]:.1f}%, warm {100 * pw["converged"]:.1f}%;'
              f' median iterations cold {pc["median_iterations"]:.0f}, warm {pw["median_iterations"]:.0f};'
              f' model from {p["model_source"]})')
        for lab in ('cold', 'warm'):
            ratio = p[lab]['median_us'] / a['ik_fixed']['median_us']
            ratio_c = p[lab]['median_us'] / a[f'solve_ik_nearest_to_seed_{lab}']['median_us']
            print(f'  speed-up vs pinocchio {lab}: {ratio:.0f}x (ik), {ratio_c:.0f}x (solve_ik NEAREST_TO_SEED)')
        res['ratios'] = {lab: p[lab]['median_us'] / a['ik_fixed']['median_us'] for lab in ('cold', 'warm')}
    b = res['batch']
    print(f'batch ik_batch: {b["solves_per_s"]:,.0f} solves/s; ik_batch_all: {b["solves_per_s_all8"]:,.0f} solves/s'
          f' (N = {b["n"]})')
    if 'service' in res:
        for lab, s in res['service'].items():
            print(f'solve_ik service round trip over DDS ({lab}): median {s["median_us"] / 1000:.3f} ms, '
                  f'p99 {s["p99_us"] / 1000:.3f} ms, success {100 * s["success"]:.0f}% ({s["n"]} calls)')
    outdir = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'results')
    os.makedirs(outdir, exist_ok=True)
    with open(os.path.join(outdir, 'bench_ik.json'), 'w') as f:
        json.dump(res, f, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
