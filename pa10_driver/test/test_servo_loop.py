"""The servo loop: thread, cycle statistics, and the motion modes on the simulated arm."""

import time

import numpy as np
import pytest

from pa10_driver.controller import Controller, ControllerConfig, Mode
from pa10_driver.mock_backend import MockBackend
from pa10_driver.servo_loop import ServoLoop
from pa10_driver.sim import SimBackend
from pa10_kinematics import load_model

MODEL = load_model()
DT = 0.002  # [s]
ALL = np.arange(7)


def sim_loop(**cfg):
    ctrl = Controller(MODEL, ControllerConfig(**cfg), enabled=True)
    loop = ServoLoop(SimBackend(MODEL), ctrl, DT)
    loop.open_for_test()
    return loop, ctrl


def run(loop, n):
    snap = None
    for _ in range(n):
        snap = loop.step(DT)
    return snap


def test_thread_runs_cycles_and_reports_statistics():
    backend = MockBackend(MODEL.ready_pose)
    loop = ServoLoop(backend, Controller(MODEL, enabled=True), DT, freeze_gc=False)
    loop.start()
    try:
        deadline = time.monotonic() + 10.0
        while loop.stats().cycles < 100 and time.monotonic() < deadline:
            time.sleep(0.01)
        stats = loop.stats()
    finally:
        loop.stop()
    assert stats.cycles >= 100
    assert stats.period_target == DT
    assert 0.0 < stats.period_median < 10 * DT  # a loose bound: the machine is shared
    assert stats.period_max >= stats.period_p99 >= stats.period_median
    assert backend.closed and not loop.running
    assert loop.snapshot.cycle >= 100


def test_missed_cycle_accounting():
    loop = ServoLoop(MockBackend(), Controller(MODEL), DT)
    for p in [DT] * 5 + [3.5 * DT] + [DT] + [2.5 * DT, 4.2 * DT] + [DT]:
        loop._n += 1
        loop._record_period(p)
    s = loop.stats()
    # 3.5 T misses 2 slots; then 2.5 T (1) and 4.2 T (3) in a row make a run of 4
    assert s.late_cycles == 3
    assert s.missed_cycles == 6
    assert s.max_consecutive_missed == 4
    assert s.period_max == pytest.approx(4.2 * DT)


def test_position_mode_one_radian_move_settles_below_1e_3():
    loop, ctrl = sim_loop()
    run(loop, 5)
    ctrl.request_mode(Mode.POSITION)
    run(loop, 1)
    target = MODEL.ready_pose.copy()
    target[0] += 1.0  # [rad]
    target[3] -= 1.0
    ctrl.command_position(ALL, target)
    snap = run(loop, 1750)  # 3.5 s: the jerk-limited move takes ~1.6 s at 1 rad/s
    err = np.abs(snap.state.position - target)
    assert err.max() < 1e-3, err
    assert np.all(np.abs(snap.state.velocity) < 1e-2)


def test_trajectory_mode_reaches_waypoints_and_replaces_smoothly():
    loop, ctrl = sim_loop()
    run(loop, 2)
    ctrl.request_mode(Mode.TRAJECTORY)
    run(loop, 1)
    q0 = MODEL.ready_pose
    pts = np.array([q0 + 0.2, q0 + 0.4])
    ctrl.command_trajectory(ALL, np.array([0.5, 1.0]), pts, None)
    refs = []
    for _ in range(250):
        run(loop, 1)
        refs.append(ctrl.gen.qd.copy())
    assert ctrl.trajectory_active
    # replace mid-motion: back to the start
    ctrl.command_trajectory(np.array([0]), np.array([0.8]), np.array([[q0[0]]]), None)
    for _ in range(1000):
        run(loop, 1)
        refs.append(ctrl.gen.qd.copy())
    refs = np.array(refs)
    # smooth: reference speed changes by at most a_max * dt per cycle (no velocity jump)
    assert np.all(np.abs(np.diff(refs, axis=0)) <= MODEL.acceleration_limits * DT * 1.001 + 1e-9)
    assert not ctrl.trajectory_active
    final = loop.snapshot.state.position
    assert final[0] == pytest.approx(q0[0], abs=2e-3)
    assert final[1] == pytest.approx(q0[1] + 0.2, abs=0.25)  # other joints keep the old target (0.4)


def test_velocity_and_effort_modes_move_the_simulated_arm():
    loop, ctrl = sim_loop()
    ctrl.request_mode(Mode.VELOCITY)
    run(loop, 1)
    q_start = loop.snapshot.state.position.copy()
    for _ in range(250):
        ctrl.command_velocity(np.array([0]), np.array([0.4]), time.monotonic())
        loop.step(DT)
    assert loop.snapshot.state.velocity[0] == pytest.approx(0.4, abs=0.01)
    assert loop.snapshot.state.position[0] > q_start[0] + 0.1
    ctrl.request_mode(Mode.EFFORT)
    run(loop, 300)  # stops and holds
    q_hold = loop.snapshot.state.position.copy()
    import pinocchio as pin
    pm = loop.backend.physics.pmodel
    g = pin.computeGeneralizedGravity(pm, pm.createData(), q_hold)
    tau = g.copy()
    tau[0] += 2.0  # [N·m] on S1 (vertical axis): accelerates it
    for _ in range(100):
        ctrl.command_effort(ALL, tau, time.monotonic())
        loop.step(DT)
    s = loop.snapshot.state
    assert s.velocity[0] > 0.02
    np.testing.assert_allclose(s.effort[0], tau[0], rtol=1e-9)


def test_position_stream_is_followed_without_stopping_at_each_sample():
    loop, ctrl = sim_loop()
    loop.step(DT, 0)
    ctrl.request_mode(Mode.POSITION)
    t = 0.0
    loop.step(DT, int(t * 1e9))
    q0 = loop.snapshot.state.position.copy()
    amp, w = 0.3, 2 * np.pi * 0.5  # [rad], [rad/s]: a 0.5 Hz sine on S1 (peak 0.94 rad/s)
    errs, speeds = [], []
    for k in range(150):  # 1.5 s, one sample every 10 ms, stamped with its sample time
        target = q0.copy()
        target[0] += amp * np.sin(w * k * 0.01)
        ctrl.command_position(ALL, target, now=t, stamp=1.0 + k * 0.01)
        for _ in range(5):
            t += DT
            s = loop.step(DT, int(t * 1e9)).state
            if k > 20:  # after the start transient
                errs.append(s.position[0] - (q0[0] + amp * np.sin(w * t)))
                speeds.append(s.velocity[0] - amp * w * np.cos(w * t))
    assert np.max(np.abs(errs)) < 5e-3  # follows the stream with no sample lag (10 ms ~ 9 mrad)
    assert np.max(np.abs(speeds)) < 0.1  # [rad/s] smooth: no stop-and-go at the samples
    for _ in range(1000):  # the stream ends: past the extrapolation horizon the arm returns to
        t += DT  # the last sample, the last position commanded, and holds it
        s = loop.step(DT, int(t * 1e9)).state
    assert np.max(np.abs(s.velocity)) < 1e-3
    np.testing.assert_allclose(s.position, target, atol=1e-3)


def test_duration_histogram_quantiles_match_numpy_to_one_bin():
    from pa10_driver.servo_loop import HISTOGRAM_BIN, DurationHistogram

    rng = np.random.default_rng(1)
    d = np.concatenate([rng.normal(0.002, 0.0001, 20000), rng.uniform(0.004, 0.03, 50), [0.25]])
    h = DurationHistogram()
    for x in d:
        h.add(float(x))
    assert h.n == d.size and h.max == d.max() and h.mean() == pytest.approx(d.mean(), rel=1e-12)
    for q in (0.5, 0.99, 0.999):
        exact = np.quantile(d, q, method='inverted_cdf')  # an order statistic, as the histogram counts
        assert h.quantile(q) - HISTOGRAM_BIN <= exact <= h.quantile(q)
    assert h.quantile(1.0) == d.max()  # beyond the range: the exact maximum
    assert DurationHistogram().quantile(0.5) == 0.0


def test_a_controller_exception_brakes_and_latches_a_fault():
    class Broken(Controller):
        fail = False

        def compute(self, state, now, dt):
            if self.fail:
                raise ZeroDivisionError('bug')
            return super().compute(state, now, dt)

    ctrl = Broken(MODEL, ControllerConfig(cycle_period=DT), enabled=True)
    loop = ServoLoop(SimBackend(MODEL, MODEL.ready_pose), ctrl, DT)
    loop.open_for_test()
    for _ in range(5):
        snap = loop.step(DT)
    assert not snap.command.brake_on.any()
    ctrl.fail = True
    snap = loop.step(DT)
    assert snap.command.brake_on.all() and 'ZeroDivisionError' in loop.error
    assert ctrl.fault_latched and 'bug' in ctrl.fault_message and ctrl.brakes_engaged


def test_a_loop_thread_that_ends_by_itself_brakes_closes_and_says_why():
    class Failing(MockBackend):
        calls = 0
        closed = False
        last = None

        def exchange(self, command, dt):
            self.calls += 1
            self.last = command
            if self.calls == 20:
                raise KeyboardInterrupt  # not an Exception: it ends the loop thread
            return super().exchange(command, dt)

        def close(self):
            self.closed = True

    backend = Failing(MODEL.ready_pose)
    loop = ServoLoop(backend, Controller(MODEL, ControllerConfig(cycle_period=DT), enabled=True), DT)
    loop.start()
    assert loop.ended.wait(10.0)
    status = loop.status()
    assert backend.closed and backend.last.brake_on.all()
    assert status.controller.fault_latched and 'KeyboardInterrupt' in status.controller.fault_message
    assert not status.controller.enabled and not loop.running
    loop.stop()


def test_vectorised_waypoint_velocities_match_the_definition():
    from pa10_driver.trajectory import waypoint_velocities

    rng = np.random.default_rng(4)
    times = np.cumsum(rng.uniform(0.0, 0.2, 40))
    times[7] = times[6]  # a zero-length interval
    pos = np.cumsum(rng.normal(0.0, 0.05, (40, 7)), axis=0)
    v_max = np.full(7, 0.4)
    want = np.zeros_like(pos)
    for k in range(1, len(times) - 1):  # central difference; zero where the path turns back
        dt = times[k + 1] - times[k - 1]
        if dt > 0:
            vk = (pos[k + 1] - pos[k - 1]) / dt
            vk[(pos[k] - pos[k - 1]) * (pos[k + 1] - pos[k]) <= 0] = 0.0
            want[k] = vk
    np.testing.assert_allclose(waypoint_velocities(times, pos, v_max), np.clip(want, -v_max, v_max), atol=0)


def test_a_prepared_trajectory_is_the_same_command():
    from pa10_driver.controller import prepare_trajectory

    times = np.linspace(0.2, 2.0, 10)
    pts = MODEL.ready_pose[[1, 3]] + np.linspace(0.0, 0.3, 10)[:, None]
    results = []
    for prepared in (False, True):
        loop, ctrl = sim_loop()
        run(loop, 2)
        ctrl.request_mode(Mode.TRAJECTORY)
        run(loop, 1)
        if prepared:
            tr = prepare_trajectory(np.array([1, 3]), times, pts, None, ctrl.q_min, ctrl.q_max, ctrl.v_max,
                                    ctrl.config.limit_margin)
            ctrl.command_prepared_trajectory(tr)
        else:
            ctrl.command_trajectory(np.array([1, 3]), times, pts, None)
        for _ in range(200):
            snap = loop.step(DT)
        results.append(snap.state.position)
    np.testing.assert_array_equal(results[0], results[1])
    assert abs(results[0][1] - MODEL.ready_pose[1]) > 0.01  # it moved
