"""One periodic loop and one set of cycle statistics for every time-critical cycle of the suite.

The driver's 2 ms servo loop, the servo's cycle and computed torque's cycle each run in a
:class:`PeriodicLoop`: a thread that calls ``step(now)`` on the absolute-deadline schedule
``t0 + k·period`` and sleeps in between (it never spins). ``step`` returns whether it wants the next
cycle on the schedule:

* ``True`` (busy): the next cycle runs at the next deadline. After a short stall (at most
  ``max_catch_up`` periods behind) the next cycles run back to back until the schedule is met again;
  after a longer one the schedule restarts from now instead of firing a burst of catch-up cycles.
* ``False`` (idle): the loop waits for :meth:`PeriodicLoop.wake` or for ``idle_timeout``, whichever
  comes first, and the schedule restarts from that cycle. An idle loop costs nothing: a node whose
  callbacks store a new input and call ``wake()`` gets its cycle at once, and a node with nothing to
  do does not cycle at all (or once per ``idle_timeout``, for a status or a watchdog).

:class:`CycleStats` is the one statistics class: periods between consecutive scheduled cycles, with
late and missed slots counted the way the PA10 controller counts them (a period longer than two
nominal ones is late and misses ``floor(period / nominal) − 1`` command slots; consecutive misses
add up to a run, and the controller brakes after a run of 3); compute time of every cycle; and, for
a cycle that :meth:`~PeriodicLoop.wake` started, the wake latency (from the ``wake()`` call to the
start of the cycle). Quantiles come from fixed-bin histograms, so the statistics cost O(1) per cycle
over any run length and a reader never holds the interpreter lock for long.

No rclpy (core module).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable

import numpy as np

from pa10_msgs_py.realtime import set_realtime

#: Resolution of the duration histograms [s] (quantiles are given to one bin).
HISTOGRAM_BIN = 10e-6
#: Range of the duration histograms [s]; longer durations fall in the last bin (the maximum is exact).
HISTOGRAM_RANGE = 0.1
#: Scheduled cycles this far behind (in periods) restart the schedule instead of catching up.
MAX_CATCH_UP = 5


class DurationHistogram:
    """Fixed-bin histogram of durations: O(1) to add, a quantile costs one cumulative sum."""

    def __init__(self, bin_width: float = HISTOGRAM_BIN, span: float = HISTOGRAM_RANGE) -> None:
        self.bin_width = float(bin_width)
        self.counts = np.zeros(int(math.ceil(span / bin_width)) + 1, dtype=np.int64)
        self._last = len(self.counts) - 1
        self.n = 0
        self.total = 0.0
        self.max = 0.0

    def add(self, d: float) -> None:
        """Count one duration ``d`` [s]."""
        i = int(d / self.bin_width)
        self.counts[i if i < self._last else self._last] += 1
        self.n += 1
        self.total += d
        self.max = max(self.max, d)

    def mean(self) -> float:
        """Mean [s] (exact); 0 when empty."""
        return self.total / self.n if self.n else 0.0

    def quantile(self, q: float) -> float:
        """The ``q`` quantile (0..1) [s], to one bin (the bin's upper edge, at most :attr:`max`)."""
        if self.n == 0:
            return 0.0
        k = int(np.searchsorted(np.cumsum(self.counts), q * self.n, side='left'))
        if k >= self._last:
            return self.max  # the overflow bin: only the maximum is known
        return min((k + 1) * self.bin_width, self.max)


@dataclasses.dataclass(frozen=True)
class LoopStats:
    """A snapshot of :class:`CycleStats` (picklable; durations in seconds).

    Attributes:
        cycles: Cycles run.
        missed_cycles: Command slots missed by late scheduled cycles.
        late_cycles: Scheduled periods longer than two nominal periods.
        max_consecutive_missed: Longest run of missed slots.
        period_target: Nominal period.
        period_mean, period_median, period_p99, period_max: Periods between consecutive scheduled
            cycles (mean and max exact).
        compute_mean, compute_median, compute_p99, compute_max: Duration of ``step``.
        wake_median, wake_p99, wake_max: From a ``wake()`` call to the start of the cycle it started.
    """

    cycles: int = 0
    missed_cycles: int = 0
    late_cycles: int = 0
    max_consecutive_missed: int = 0
    period_target: float = 0.0
    period_mean: float = 0.0
    period_median: float = 0.0
    period_p99: float = 0.0
    period_max: float = 0.0
    compute_mean: float = 0.0
    compute_median: float = 0.0
    compute_p99: float = 0.0
    compute_max: float = 0.0
    wake_median: float = 0.0
    wake_p99: float = 0.0
    wake_max: float = 0.0


class CycleStats:
    """Periods, compute times, wake latencies and missed slots of a periodic cycle.

    Args:
        period: Nominal period [s].
    """

    def __init__(self, period: float) -> None:
        self.period = float(period)
        self.cycles = 0
        self.missed = 0
        self.late = 0
        self.max_run = 0
        self._run = 0
        self._periods = DurationHistogram()
        self._computes = DurationHistogram()
        self._wakes = DurationHistogram()

    def add_period(self, p: float) -> None:
        """Count the period ``p`` [s] between two consecutive scheduled cycles."""
        self._periods.add(p)
        if p > 2.0 * self.period:
            slots = int(p / self.period) - 1
            self.late += 1
            self.missed += slots
            self._run += slots
            self.max_run = max(self.max_run, self._run)
        else:
            self._run = 0

    def add_cycle(self, compute: float, wake_latency: float | None = None) -> None:
        """Count one cycle that took ``compute`` [s]; ``wake_latency`` [s] if ``wake()`` started it."""
        self.cycles += 1
        self._computes.add(compute)
        if wake_latency is not None:
            self._wakes.add(wake_latency)

    def snapshot(self) -> LoopStats:
        """The statistics so far as a :class:`LoopStats`."""
        per, comp, wake = self._periods, self._computes, self._wakes
        return LoopStats(
            cycles=self.cycles, missed_cycles=self.missed, late_cycles=self.late,
            max_consecutive_missed=self.max_run, period_target=self.period,
            period_mean=per.mean(), period_median=per.quantile(0.5), period_p99=per.quantile(0.99),
            period_max=per.max, compute_mean=comp.mean(), compute_median=comp.quantile(0.5),
            compute_p99=comp.quantile(0.99), compute_max=comp.max, wake_median=wake.quantile(0.5),
            wake_p99=wake.quantile(0.99), wake_max=wake.max)


#: ``step(now)`` of a :class:`PeriodicLoop`: ``now`` is ``time.monotonic()`` at the cycle's start
#: [s]; the return value says whether the next cycle should run on the schedule (busy).
Step = Callable[[float], bool]


class PeriodicLoop:
    """Calls ``step`` on an absolute-deadline schedule in a thread of its own (module docstring).

    Args:
        name: Thread name (shown by ``top -H`` and in ``/proc``).
        period: Nominal period [s].
        step: The cycle (:data:`Step`). An exception ends the loop unless ``on_error`` says otherwise.
        idle_timeout: Longest idle wait [s] before a cycle runs anyway; ``None``: wait for ``wake()``.
        realtime_priority: SCHED_FIFO priority of the thread (0: normal scheduling). If refused the
            loop runs at normal priority and :attr:`realtime_error` says why.
        on_error: Called with the exception ``step`` raised; return ``True`` to keep cycling. Without
            it, the loop stops and :attr:`error` holds the exception.
    """

    def __init__(self, name: str, period: float, step: Step, *, idle_timeout: float | None = None,
                 realtime_priority: int = 0, on_error: Callable[[BaseException], bool] | None = None) -> None:
        if not period > 0.0:
            raise ValueError(f'period must be > 0, got {period!r}')
        self.name = name
        self.period = float(period)
        self.idle_timeout = idle_timeout
        self.realtime_priority = int(realtime_priority)
        self.stats = CycleStats(period)
        self.realtime = False
        self.realtime_error = ''
        self.error: BaseException | None = None
        self.ended = threading.Event()
        self._step = step
        self._on_error = on_error
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._wake_time = 0.0
        self._thread: threading.Thread | None = None

    # --- control (any thread) -------------------------------------------------------------------
    def start(self) -> None:
        """Start the loop thread."""
        self._thread = threading.Thread(target=self.run, name=self.name, daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the loop after its current cycle and wait for the thread (at most ``timeout`` s)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def wake(self) -> None:
        """Run a cycle as soon as possible if the loop is idle (a busy loop keeps its schedule)."""
        if not self._wake.is_set():
            self._wake_time = time.monotonic()
            self._wake.set()

    @property
    def running(self) -> bool:
        """The loop thread is alive and not stopping."""
        return self._thread is not None and self._thread.is_alive() and not self._stop.is_set()

    # --- the loop (its own thread) --------------------------------------------------------------
    def run(self) -> None:
        """Cycle until :meth:`stop` (in the calling thread; :meth:`start` runs it in a new one)."""
        if self.realtime_priority > 0:
            self.realtime_error = set_realtime(self.realtime_priority)
            self.realtime = not self.realtime_error
        try:
            self._cycles()
        finally:
            self.ended.set()

    def _cycles(self) -> None:
        deadline = time.monotonic()
        previous: float | None = None  # start of the previous cycle, if it was scheduled (busy)
        woken: float | None = None
        while not self._stop.is_set():
            start = time.monotonic()
            if previous is not None:
                self.stats.add_period(start - previous)
            self._wake.clear()
            busy = self._run_step(start)
            end = time.monotonic()
            self.stats.add_cycle(end - start, None if woken is None else start - woken)
            if busy is None:
                return
            woken = None
            if busy:
                previous = start
                deadline += self.period
                if end - deadline > MAX_CATCH_UP * self.period:
                    deadline = end  # a long stall: restart the schedule instead of a burst
                if deadline > end:
                    time.sleep(deadline - end)
                continue
            previous = None
            if self._wake.wait(self.idle_timeout):
                woken = self._wake_time
            deadline = time.monotonic()

    def _run_step(self, now: float) -> bool | None:
        """``step(now)``; ``None`` when an exception ends the loop."""
        try:
            return bool(self._step(now))
        except BaseException as exc:  # noqa: BLE001 - the owner decides whether the loop survives
            if self._on_error is not None and self._on_error(exc):
                return True
            self.error = exc
            return None
