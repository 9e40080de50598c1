"""The periodic loop and its statistics (no ROS)."""

import threading

import pytest

from pa10_msgs_py.loop import CycleStats, DurationHistogram, PeriodicLoop

WAIT = 5.0  # bound of every wait on the loop thread [s]


def test_missed_slots_and_runs_are_counted_as_the_controller_counts_them():
    s = CycleStats(0.002)
    for p in (0.002, 0.0041, 0.002, 0.0061, 0.0081, 0.002, 0.0039):
        s.add_period(p)
    st = s.snapshot()
    # 4.1 ms misses 1 slot; 6.1 ms 2 and 8.1 ms 3 in a row make a run of 5; 3.9 ms is not late.
    assert (st.late_cycles, st.missed_cycles, st.max_consecutive_missed) == (3, 6, 5)
    assert st.period_max == pytest.approx(0.0081)


def test_histogram_quantiles_are_within_one_bin():
    h = DurationHistogram(bin_width=1e-5, span=0.01)
    for i in range(1, 1001):
        h.add(i * 1e-5)
    assert h.quantile(0.5) == pytest.approx(500e-5, abs=1e-5)
    assert h.quantile(0.99) == pytest.approx(990e-5, abs=1e-5)
    h.add(1.0)  # beyond the range: only the maximum is known
    assert h.quantile(1.0) == h.max == 1.0
    assert h.mean() == pytest.approx((sum(i * 1e-5 for i in range(1, 1001)) + 1.0) / 1001)


def test_busy_steps_run_on_the_schedule_and_stop_ends_the_thread():
    calls: list[float] = []
    done = threading.Event()

    def step(now: float) -> bool:
        calls.append(now)
        if len(calls) == 20:
            done.set()
        return True

    loop = PeriodicLoop('test-busy', 0.002, step)
    loop.start()
    assert done.wait(WAIT)
    loop.stop()
    assert loop.ended.is_set() and not loop.running
    assert all(b > a for a, b in zip(calls, calls[1:]))
    assert loop.stats.snapshot().cycles >= 20


def test_an_idle_loop_waits_for_wake_and_counts_the_wake_latency():
    cycles = []
    ran = threading.Condition()

    def step(now: float) -> bool:
        with ran:
            cycles.append(now)
            ran.notify_all()
        return False  # idle after every cycle

    loop = PeriodicLoop('test-idle', 0.002, step)  # no idle timeout: only wake() starts a cycle
    loop.start()
    with ran:
        assert ran.wait_for(lambda: len(cycles) == 1, WAIT)  # the first cycle runs at start
    for n in (2, 3):
        loop.wake()
        with ran:
            assert ran.wait_for(lambda n=n: len(cycles) == n, WAIT)
    loop.stop()
    st = loop.stats.snapshot()
    assert st.cycles >= 3
    assert st.period_mean == 0.0  # idle cycles are not periods of the schedule
    assert st.wake_max > 0.0


def test_the_idle_timeout_runs_a_cycle_without_a_wake():
    cycles = []
    two = threading.Event()

    def step(now: float) -> bool:
        cycles.append(now)
        if len(cycles) >= 2:
            two.set()
        return False

    loop = PeriodicLoop('test-timeout', 0.002, step, idle_timeout=0.01)
    loop.start()
    assert two.wait(WAIT)
    loop.stop()
    assert cycles[1] - cycles[0] >= 0.01


def test_an_exception_stops_the_loop_unless_on_error_keeps_it():
    def failing(now: float) -> bool:
        raise RuntimeError('boom')

    loop = PeriodicLoop('test-error', 0.002, failing)
    loop.start()
    assert loop.ended.wait(WAIT)
    assert isinstance(loop.error, RuntimeError)

    seen = []
    three = threading.Event()

    def keep(exc: BaseException) -> bool:
        seen.append(exc)
        if len(seen) == 3:
            three.set()
        return True

    loop = PeriodicLoop('test-keep', 0.002, failing, on_error=keep)
    loop.start()
    assert three.wait(WAIT)
    loop.stop()
    assert loop.error is None


def test_a_non_positive_period_is_refused():
    with pytest.raises(ValueError, match='period'):
        PeriodicLoop('bad', 0.0, lambda now: True)
