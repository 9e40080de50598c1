"""The 2 ms servo loop: its own thread, absolute-deadline scheduling, cycle statistics.

Every cycle the loop (1) takes the loop lock and asks the :class:`~pa10_driver.controller.Controller`
for the next command from the last measured state, (2) calls :meth:`Backend.exchange` with it and
the real time since the previous cycle, (3) publishes an immutable :class:`LoopSnapshot` that the
node's publisher reads without blocking the loop (through :attr:`ServoLoop.on_snapshot`, at most
once per ``notify_period``, so each state is published at most once). The ROS callbacks never compute: they call
:meth:`ServoLoop.locked` and store into the controller.

Scheduling: deadlines ``t0 + k·period`` on ``time.monotonic_ns``; the thread sleeps to the next
deadline. A period longer than 2× nominal is late; it misses ``floor(period / nominal) − 1``
command slots. Consecutive late periods add up to a run of misses (the PA10 brakes after 3 in a
row); the longest run is kept. After a short stall (≤ ``max_catch_up`` periods) the next cycles run
back to back until the schedule is met again (each integrates its real, short dt); after a longer
one the schedule restarts from now instead of firing a burst of catch-up cycles. No rclpy (core module).
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import math
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from pa10_driver.backend import ArmState, AxisCommand, Backend
from pa10_driver.controller import CommandRefused, Controller, ControllerStatus
from pa10_msgs_py.realtime import set_realtime

#: Resolution of the period and compute-time histograms [s] (their quantiles are bin upper edges).
HISTOGRAM_BIN = 10e-6
#: Range of the histograms [s]; longer periods fall in the last bin (the maximum is kept exactly).
HISTOGRAM_RANGE = 0.1


class DurationHistogram:
    """Fixed-bin histogram of durations: O(1) to add, a quantile costs one cumulative sum.

    Statistics over millions of cycles without keeping them, and cheap to read: the reader holds
    the interpreter lock for tens of microseconds, not the milliseconds a sort of a long window
    takes (which the loop thread would wait for).
    """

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
        if d > self.max:
            self.max = d

    def mean(self) -> float:
        """Mean [s] (exact), 0 when empty."""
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
    """Servo-loop statistics since start (quantiles to :data:`HISTOGRAM_BIN`).

    Attributes:
        cycles: Cycles run.
        missed_cycles: Command slots missed (see the module docstring).
        late_cycles: Periods longer than 2× nominal.
        max_consecutive_missed: Longest run of missed slots.
        period_target: Nominal period [s].
        period_mean, period_median, period_p99, period_max: Period statistics [s] (mean and max exact).
        compute_mean, compute_max: Time from wake-up to the end of the exchange [s].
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
    compute_max: float = 0.0


@dataclasses.dataclass(frozen=True)
class LoopSnapshot:
    """What the loop hands to the publishers after a cycle.

    Attributes:
        state: The measured :class:`ArmState`.
        command: The command sent in that cycle.
        cycle: Cycle number.
        wall_time_ns: ``time.time_ns()`` when the state was measured (for message stamps).
    """

    state: ArmState
    command: AxisCommand
    cycle: int
    wall_time_ns: int


@dataclasses.dataclass(frozen=True)
class LoopStatus:
    """Everything the node reports about the loop (``driver_state``, ``/diagnostics``).

    Attributes:
        controller: The controller's :class:`~pa10_driver.controller.ControllerStatus`.
        stats: The :class:`LoopStats`.
        realtime: The loop runs with SCHED_FIFO.
        error: The last loop-level error ('' if none): a refused SCHED_FIFO, a backend exception,
            the loop process gone.
        process: The loop runs in a process of its own (:mod:`pa10_driver.loop_process`).
    """

    controller: ControllerStatus
    stats: LoopStats
    realtime: bool
    error: str
    process: bool = False


class ServoLoop:
    """Runs ``controller`` against ``backend`` every ``period`` seconds on a dedicated thread.

    Args:
        backend: The arm.
        controller: The command logic (its methods are called with :meth:`locked` held).
        period: Nominal cycle [s].
        freeze_gc: ``gc.freeze()`` the start-up objects before the loop starts, so collections
            walk fewer objects (the collector stays enabled: rclpy allocates cycles).
    """

    def __init__(self, backend: Backend, controller: Controller, period: float = 0.002,
                 freeze_gc: bool = True) -> None:
        #: Called with the reason when a command sent with ``reply=False`` is refused (the node logs it).
        self.on_refused: Callable[[str], None] | None = None
        #: Called from the loop thread after a cycle, at most once per :attr:`notify_period` [s] (the
        #: node publishes the new snapshot, or triggers a guard condition for the executor). Cheap.
        self.on_snapshot: Callable[[], None] | None = None
        self.notify_period = float(period)
        self._next_notify_ns = 0
        #: After a stall of up to this many periods the loop runs the missed deadlines back to back
        #: (keeping the average rate); after a longer one it restarts the schedule from now.
        self.max_catch_up = 5
        #: SCHED_FIFO priority of the loop thread (1..99; 0 = normal scheduling). Needs CAP_SYS_NICE.
        self.realtime_priority = 0
        self.realtime = False
        if not (period > 0 and math.isfinite(period)):
            raise ValueError(f'period must be > 0, got {period!r}')
        self.backend = backend
        self.controller = controller
        self.period = float(period)
        self.freeze_gc = freeze_gc
        self._period_ns = int(round(self.period * 1e9))
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._scheduled = threading.Event()
        #: Set when the loop thread has ended (stopped, or failed: then :attr:`error` says why).
        self.ended = threading.Event()
        self._thread: threading.Thread | None = None
        self._periods = DurationHistogram()
        self._computes = DurationHistogram()
        self._n = 0
        self._missed = 0
        self._late = 0
        self._run = 0
        self._max_run = 0
        self._snapshot: LoopSnapshot | None = None
        self._state: ArmState | None = None
        self.error = ''

    # ------------------------------------------------------------------------------- lifecycle
    def start(self) -> LoopSnapshot:
        """Open the backend, publish the initial snapshot and start the thread.

        Raises:
            BackendError: the backend cannot open.
        """
        state = self.backend.open()
        self._state = state
        cmd = AxisCommand.hold(brakes=True)
        self._snapshot = LoopSnapshot(state, cmd, 0, time.time_ns())
        if self.freeze_gc:
            gc.collect()
            gc.freeze()
        self._stop.clear()
        self._scheduled.clear()
        self.ended.clear()
        self._thread = threading.Thread(target=self._run_loop, name='pa10-servo-loop', daemon=True)
        self._thread.start()
        self._scheduled.wait(1.0)  # realtime / error are settled when start() returns
        return self._snapshot

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread, then brake and close the backend (safe to call twice)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        with contextlib.suppress(Exception):
            self.backend.close()

    @property
    def backend_name(self) -> str:
        """The backend's name ("sim", "arcnet", ...)."""
        return self.backend.name

    @property
    def running(self) -> bool:
        """True while the loop thread runs."""
        return self._thread is not None and self._thread.is_alive()

    @contextlib.contextmanager
    def locked(self) -> Iterator[Controller]:
        """Hold the loop lock and yield the controller (for tests and tools in this process)."""
        with self._lock:
            yield self.controller

    def call(self, method: str, *args: Any, reply: bool = True, **kwargs: Any) -> Any:
        """Call ``Controller.<method>(*args, **kwargs)`` under the loop lock (the node's one entry).

        Args:
            method: A public :class:`~pa10_driver.controller.Controller` method name.
            reply: With ``False`` a refusal goes to :attr:`on_refused` instead of raising (the
                same contract as :meth:`pa10_driver.loop_process.LoopProcess.call`).

        Raises:
            CommandRefused: the controller refuses (only with ``reply=True``).
        """
        try:
            if method.startswith('_') or not callable(getattr(Controller, method, None)):
                raise CommandRefused(f'no controller method {method!r}')
            with self._lock:
                return getattr(self.controller, method)(*args, **kwargs)
        except CommandRefused as exc:
            if reply:
                raise
            if self.on_refused is not None:
                self.on_refused(str(exc))
            return None

    def status(self) -> LoopStatus:
        """The :class:`LoopStatus` (copies; call at a few Hz)."""
        with self._lock:
            controller = self.controller.status()
        return LoopStatus(controller, self.stats(), self.realtime, self.error)

    # ------------------------------------------------------------------------------- the loop
    def _run_loop(self) -> None:
        if self.realtime_priority > 0:
            self.error = set_realtime(self.realtime_priority)
            self.realtime = not self.error
        self._scheduled.set()
        try:
            self._cycles()
        except BaseException as exc:  # noqa: BLE001 - whatever ends the loop, the arm brakes
            self.error = f'servo loop ended: {type(exc).__name__}: {exc}'
            with self._lock:
                self.controller.latch_fault(self.error)
                self.controller.disable()
            with contextlib.suppress(Exception):
                self.backend.exchange(AxisCommand.hold(brakes=True), self.period)
            with contextlib.suppress(Exception):
                self.backend.close()
        finally:
            self.ended.set()

    def _cycles(self) -> None:
        period_ns = self._period_ns
        next_deadline = time.monotonic_ns()
        last = next_deadline
        first = True
        while not self._stop.is_set():
            now = time.monotonic_ns()
            dt = self.period if first else (now - last) * 1e-9
            last = now
            if not first:
                self._record_period(dt)
            first = False
            self.step(dt, now)
            self._computes.add((time.monotonic_ns() - now) * 1e-9)
            next_deadline += period_ns
            now2 = time.monotonic_ns()
            if now2 - next_deadline > self.max_catch_up * period_ns:
                next_deadline = now2  # a long stall: restart the schedule instead of a catch-up burst
            delay = next_deadline - now2
            if delay > 0:
                time.sleep(delay * 1e-9)

    def step(self, dt: float, now_ns: int | None = None) -> LoopSnapshot:
        """Run one cycle (the thread calls this; tests may call it directly without the thread).

        Args:
            dt: Time since the previous cycle [s] (the backend integrates it; the controller clamps it).
            now_ns: ``time.monotonic_ns()`` of the cycle (default now).
        """
        now_ns = time.monotonic_ns() if now_ns is None else now_ns
        assert self._state is not None, 'start() (or open_for_test()) first'
        with self._lock:
            try:
                cmd = self.controller.compute(self._state, now_ns * 1e-9, dt)
            except Exception as exc:  # noqa: BLE001 - a controller bug must brake the arm, not end the loop
                cmd = AxisCommand.hold(brakes=True)
                self.error = f'controller raised {type(exc).__name__}: {exc}'
                self.controller.latch_fault(self.error)
            clear = self.controller.clear_alarms_requested
            self.controller.clear_alarms_requested = False
        if clear:
            with contextlib.suppress(Exception):
                self.backend.clear_alarms()
        # The backend integrates the real time (bounded, so a long stall cannot stall the loop).
        backend_dt = min(dt, 50 * self.period)
        try:
            state = self.backend.exchange(cmd, backend_dt)
        except Exception as exc:  # noqa: BLE001 - a backend must not raise; if it does, brake
            prev = self._state
            state = dataclasses.replace(prev, fault=f'backend raised {type(exc).__name__}: {exc}', missed=True)
            self.error = state.fault
        self._state = state
        self._n += 1
        snap = LoopSnapshot(state, cmd, self._n, time.time_ns())
        self._snapshot = snap  # one reference assignment: readers never see a half-written snapshot
        # (a quarter cycle early counts as on time: at notify_period = period every cycle notifies)
        if self.on_snapshot is not None and now_ns + self._period_ns // 4 >= self._next_notify_ns:
            # Time-based: the publish rate holds even when the loop loses cycles; one snapshot per
            # notification; a long gap restarts the schedule instead of a burst.
            step = int(self.notify_period * 1e9)
            self._next_notify_ns = max(self._next_notify_ns + step, now_ns - step // 2)
            try:
                self.on_snapshot()
            except Exception as exc:  # noqa: BLE001 - a publisher problem must not stop the loop
                self.error = f'on_snapshot: {exc}'
        return snap

    def open_for_test(self) -> None:
        """Open the backend without starting the thread (unit tests drive :meth:`step`)."""
        self._state = self.backend.open()
        self._snapshot = LoopSnapshot(self._state, AxisCommand.hold(), 0, time.time_ns())

    def _record_period(self, p: float) -> None:
        self._periods.add(p)
        if p > 2.0 * self.period:
            self._late += 1
            slots = int(p / self.period) - 1
            self._missed += slots
            self._run += slots
            self._max_run = max(self._max_run, self._run)
        else:
            self._run = 0

    # ------------------------------------------------------------------------------- reading
    @property
    def snapshot(self) -> LoopSnapshot | None:
        """The latest :class:`LoopSnapshot` (never blocks)."""
        return self._snapshot

    def stats(self) -> LoopStats:
        """Current :class:`LoopStats` (cheap: two cumulative sums over the histograms)."""
        per, comp = self._periods, self._computes
        if per.n == 0:
            return LoopStats(cycles=self._n, period_target=self.period)
        return LoopStats(
            cycles=self._n,
            missed_cycles=self._missed,
            late_cycles=self._late,
            max_consecutive_missed=self._max_run,
            period_target=self.period,
            period_mean=per.mean(),
            period_median=per.quantile(0.5),
            period_p99=per.quantile(0.99),
            period_max=per.max,
            compute_mean=comp.mean(),
            compute_max=comp.max,
        )
