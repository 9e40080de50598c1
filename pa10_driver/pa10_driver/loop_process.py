"""The servo loop in a process of its own, so that the 2 ms cycle shares no GIL with rclpy.

Why: in the driver's own process the loop thread waits for the interpreter lock while rclpy's
executor, the subscriptions and the 500 Hz publisher run Python; measured over 60 s idle that cost
150-240 missed cycles with runs of 7-10 in a row (the PA10 brakes after 3), while the same loop
alone in a process missed none. So by default (driver parameter ``loop_process``) the node starts
``python -m pa10_driver.loop_process``, which builds the backend, the
:class:`~pa10_driver.controller.Controller` and the :class:`~pa10_driver.servo_loop.ServoLoop` from a
:class:`LoopSpec` and runs them; the node keeps only the ROS side.

The two sides talk over two Unix socket pairs::

    driver node (LoopProcess)                     loop process (serve)
    call('command_velocity', ...)  ── requests ──▶  applied at once under the loop lock
    status()                        (stream, framed; any size: long trajectories)
    snapshot, on_snapshot()         ◀── events ───  one LoopSnapshot per state_rate tick,
    reply / on_refused()            (datagrams)     replies, refusals, sent without ever blocking the loop

The loop never waits for the node: a snapshot that does not fit the socket buffer is dropped and
counted. If the node dies the process stops the loop (brakes on, backend closed) and exits
(end of the request stream, or SIGTERM from the kernel's parent-death signal); SIGINT is ignored,
so a Ctrl-C to the terminal's process group leaves the shutdown order to the node. If the process
dies the node reports a latched fault and publishes no more states. No rclpy (core module).
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import itertools
import os
import pickle
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from pa10_driver.backend import N_AXES, ArmState, AxisCommand, BackendError
from pa10_driver.controller import CommandRefused, Controller, ControllerConfig, ControllerStatus, Counters
from pa10_driver.servo_loop import LoopSnapshot, LoopStats, LoopStatus, ServoLoop
from pa10_msgs_py.realtime import set_realtime

#: Interpreter-lock switch interval of the loop process [s] (see :func:`main`).
GIL_SWITCH_INTERVAL = 0.0002

#: Largest event datagram [bytes] (a snapshot is 0.5 KB, a status ~1.5 KB).
_EVENT_SIZE = 1 << 16
#: Send buffer of the loop process's event socket [bytes] (the kernel doubles it; ~50 ms of snapshots).
EVENT_SEND_BUFFER = 16 * 1024
#: Longest a node-side send may block [s] (a loop process that stopped reading is then gone).
REQUEST_SEND_TIMEOUT = 0.5

# A snapshot datagram: b'S', then cycle, wall time, the ArmState (position, velocity, effort,
# stamp, powered, brake_on, alarm_codes, comm_alarm_code, at_limit, missed) and the AxisCommand
# (mode, value, servo_on, brake_on), then the fault text (UTF-8). Packed by hand because it is sent
# 500 times a second: pickling the numpy arrays costs ~60 µs of the 2 ms cycle, this ~6 µs. Any other
# event is b'P' + a pickle.
_SNAP = struct.Struct(f'<qq{3 * N_AXES}dd{2 * N_AXES}?{N_AXES}qq{N_AXES}??{N_AXES}q{N_AXES}d{2 * N_AXES}?')


def encode_snapshot(snap: LoopSnapshot) -> bytes:
    """The snapshot datagram of ``snap`` (see :func:`decode_snapshot`)."""
    st, cmd = snap.state, snap.command
    return b'S' + _SNAP.pack(
        snap.cycle, snap.wall_time_ns, *st.position.tolist(), *st.velocity.tolist(), *st.effort.tolist(),
        float(st.stamp), *np.asarray(st.powered, dtype=bool).tolist(), *np.asarray(st.brake_on, dtype=bool).tolist(),
        *np.asarray(st.alarm_codes, dtype=np.int64).tolist(), int(st.comm_alarm_code),
        *np.asarray(st.at_limit, dtype=bool).tolist(), bool(st.missed),
        *np.asarray(cmd.mode, dtype=np.int64).tolist(), *np.asarray(cmd.value, dtype=float).tolist(),
        *np.asarray(cmd.servo_on, dtype=bool).tolist(), *np.asarray(cmd.brake_on, dtype=bool).tolist(),
    ) + st.fault.encode('utf-8', 'replace')


def decode_snapshot(data: bytes) -> LoopSnapshot:
    """The :class:`LoopSnapshot` of a datagram made by :func:`encode_snapshot`."""
    n = N_AXES
    v = _SNAP.unpack_from(data, 1)
    fault = data[1 + _SNAP.size:].decode('utf-8', 'replace')
    f = np.array(v[2:2 + 3 * n], dtype=float).reshape(3, n)
    i = 3 * n + 3
    flags = np.array(v[i:i + 2 * n], dtype=bool).reshape(2, n)
    i += 2 * n
    alarms = np.array(v[i:i + n], dtype=int)
    comm, i = v[i + n], i + n + 1
    at_limit, missed, i = np.array(v[i:i + n], dtype=bool), v[i + n], i + n + 1
    state = ArmState(position=f[0], velocity=f[1], effort=f[2], stamp=v[2 + 3 * n], powered=flags[0],
                     brake_on=flags[1], alarm_codes=alarms, comm_alarm_code=comm, at_limit=at_limit,
                     fault=fault, missed=missed)
    mode = np.array(v[i:i + n], dtype=int)
    value = np.array(v[i + n:i + 2 * n], dtype=float)
    cflags = np.array(v[i + 2 * n:i + 4 * n], dtype=bool).reshape(2, n)
    command = AxisCommand(mode=mode, value=value, servo_on=cflags[0], brake_on=cflags[1])
    return LoopSnapshot(state, command, v[0], v[1])


@dataclasses.dataclass(frozen=True)
class LoopSpec:
    """Everything needed to build the loop, in this process or another (picklable).

    Attributes:
        backend: Backend name (:data:`pa10_driver.backends.BACKEND_NAMES`).
        model_preset: Robot model preset.
        params: The driver's parameter values the backend reads (``initial_positions``, ``sim.*``, ``arcnet.*``).
        controller: The :class:`ControllerConfig`.
        enabled: Start with servo power on and brakes released.
        period: Servo cycle [s].
        notify_period: Interval between snapshots handed to the node [s] (1 / ``state_rate``).
        realtime_priority: SCHED_FIFO priority of the loop thread (0: normal scheduling).
        freeze_gc: ``gc.freeze()`` start-up objects before the loop starts.
    """

    backend: str
    model_preset: str
    params: Mapping[str, Any]
    controller: ControllerConfig
    enabled: bool
    period: float
    notify_period: float
    realtime_priority: int = 0
    freeze_gc: bool = True


def build_loop(spec: LoopSpec) -> ServoLoop:
    """Build (not start) the backend, controller and loop of ``spec``.

    Raises:
        BackendError: the backend cannot be created.
        ValueError: bad settings (unknown preset, bad period).
    """
    from pa10_driver.backends import make_backend
    from pa10_kinematics import load_model

    model = load_model(spec.model_preset)
    controller = Controller(model, dataclasses.replace(spec.controller), enabled=spec.enabled)
    backend = make_backend(spec.backend, model, dict(spec.params))
    loop = ServoLoop(backend, controller, spec.period, freeze_gc=spec.freeze_gc)
    loop.notify_period = spec.notify_period
    loop.realtime_priority = spec.realtime_priority
    return loop


class LoopProcessError(BackendError):
    """The loop process could not start, or is gone."""


class LoopProcess:
    """The node's handle on the loop process; the same calls as :class:`ServoLoop` offers the node.

    Args:
        spec: What to build.
        startup_timeout: Longest wait for the process to open the backend [s] (imports included).
        reply_timeout: Longest wait for the answer to a :meth:`call` or :meth:`status` [s].
    """

    def __init__(self, spec: LoopSpec, startup_timeout: float = 60.0, reply_timeout: float = 2.0) -> None:
        self.spec = spec
        self.startup_timeout = float(startup_timeout)
        self.reply_timeout = float(reply_timeout)
        #: Called from the event thread after each new snapshot (the node publishes it).
        self.on_snapshot: Callable[[], None] | None = None
        #: Called from the event thread with the reason of a refused ``reply=False`` call.
        self.on_refused: Callable[[str], None] | None = None
        #: Called from the event thread with the reason when the process ends without :meth:`stop`.
        self.on_gone: Callable[[str], None] | None = None
        self.backend_name = spec.backend
        self.error = ''
        #: Exceptions raised by :attr:`on_snapshot` / :attr:`on_refused` (counted, never fatal).
        self.event_errors = 0
        self.last_event_error = ''
        self._event_errors_reported = 0
        self._stopping = False
        self._snapshot: LoopSnapshot | None = None
        self._proc: subprocess.Popen | None = None
        self._requests: Connection | None = None
        self._events: socket.socket | None = None
        self._send_lock = threading.Lock()
        self._ids = itertools.count(1)
        self._pending: dict[int, list] = {}
        self._pending_lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._last_status: LoopStatus | None = None
        self._ready = threading.Event()

    # ------------------------------------------------------------------------------- lifecycle
    def start(self) -> LoopSnapshot:
        """Start the process, wait until its backend is open and its loop runs.

        Raises:
            BackendError: the backend refused to open (its message), or the process did not start.
        """
        req_parent, req_child = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        ev_parent, ev_child = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        env = dict(os.environ)
        # the same modules as this process (an install space, a venv, a test's sys.path)
        env['PYTHONPATH'] = os.pathsep.join(p for p in sys.path if p)
        env.setdefault('OPENBLAS_NUM_THREADS', '1')  # 7x7 algebra: no BLAS worker threads (nor their locked memory)
        fds = (req_child.fileno(), ev_child.fileno())
        # a send to a loop process that stopped reading fails after REQUEST_SEND_TIMEOUT instead of blocking
        sec = int(REQUEST_SEND_TIMEOUT)
        req_parent.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO,
                              struct.pack('ll', sec, int((REQUEST_SEND_TIMEOUT - sec) * 1e6)))
        try:
            # its own session: a terminal's Ctrl-C reaches the node only, which stops the loop in order
            self._proc = subprocess.Popen(
                [sys.executable, '-P', '-m', 'pa10_driver.loop_process', str(fds[0]), str(fds[1])],
                pass_fds=fds, env=env, close_fds=True, start_new_session=True)
        except OSError as exc:
            raise LoopProcessError(f'cannot start the servo loop process: {exc}') from exc
        finally:
            req_child.close()
            ev_child.close()
        self._requests = Connection(req_parent.detach())
        self._events = ev_parent
        self._thread = threading.Thread(target=self._event_loop, name='pa10-loop-events', daemon=True)
        self._thread.start()
        self._send(('init', self.spec))
        if not self._ready.wait(self.startup_timeout) and not self.error:
            self.error = f'servo loop process did not start within {self.startup_timeout:.0f} s'
        if self._snapshot is None:
            self.stop()
            raise LoopProcessError(self.error or 'servo loop process exited at start')
        return self._snapshot

    def stop(self, timeout: float = 3.0) -> None:
        """Stop the loop (brakes on, backend closed), wait for the process to exit. Safe twice.

        Asks the process to stop; if it does not exit within ``timeout`` s, SIGTERM (it still brakes
        and closes), and only then SIGKILL.
        """
        self._stopping = True
        if self._send_lock.acquire(timeout=timeout):
            try:
                with contextlib.suppress(OSError, ValueError, AttributeError):
                    if self._requests is not None:
                        self._requests.send(('stop',))
            finally:
                self._send_lock.release()
        if self._proc is not None:
            for action in (None, self._proc.terminate, self._proc.kill):
                if action is not None:
                    action()
                try:
                    self._proc.wait(timeout)
                    break
                except subprocess.TimeoutExpired:
                    continue
        if self._thread is not None:
            self._thread.join(timeout)
            if not self._thread.is_alive():
                self._thread = None
        for closer in (self._requests, self._events):
            with contextlib.suppress(OSError, AttributeError):
                closer.close()

    @property
    def running(self) -> bool:
        """True while the process runs."""
        return self._proc is not None and self._proc.poll() is None

    @property
    def pid(self) -> int | None:
        """The process id of the loop process."""
        return None if self._proc is None else self._proc.pid

    @property
    def snapshot(self) -> LoopSnapshot | None:
        """The latest :class:`LoopSnapshot` received (never blocks)."""
        return self._snapshot

    # ------------------------------------------------------------------------------- requests
    def call(self, method: str, *args: Any, reply: bool = True, **kwargs: Any) -> Any:
        """Call ``Controller.<method>(*args, **kwargs)`` in the loop process.

        Args:
            method: A public :class:`~pa10_driver.controller.Controller` method name.
            reply: Wait for the answer (services). ``False`` returns at once (command streams);
                a refusal then reaches :attr:`on_refused`.

        Raises:
            CommandRefused: the controller refuses, or the loop process is gone or does not answer.
        """
        if not reply:
            self._send_or_refuse(('call', 0, 0.0, method, args, kwargs))
            return None
        return self._request(lambda req, deadline: ('call', req, deadline, method, args, kwargs))

    def status(self) -> LoopStatus:
        """The loop's :class:`LoopStatus`; after the process is gone, the last one with a latched fault."""
        if self.running and not self.error:
            with contextlib.suppress(CommandRefused):
                status = self._last_status = self._request(lambda req, deadline: ('status', req, deadline))
                new_errors = self.event_errors - self._event_errors_reported
                self._event_errors_reported = self.event_errors
                if new_errors:  # since the last status: a transient error does not stay reported
                    note = f'{new_errors} snapshot handler errors, last: {self.last_event_error}'
                    status = dataclasses.replace(status, error='; '.join(e for e in (status.error, note) if e))
                return status
        return self._gone_status()

    @property
    def realtime(self) -> bool:
        """The loop thread runs with SCHED_FIFO (as of the last :meth:`status`)."""
        return bool(self._last_status and self._last_status.realtime)

    def _gone_status(self) -> LoopStatus:
        last = self._last_status
        reason = self.error or 'servo loop process not answering'
        if last is None:
            ctl = ControllerStatus(mode=0, requested_mode=0, enabled=False, estop_latched=False, fault_latched=True,
                                   fault_message=reason, command_timed_out=False, trajectory_active=False,
                                   counters=Counters(), config=dataclasses.replace(self.spec.controller))
            return LoopStatus(ctl, LoopStats(period_target=self.spec.period), False, reason, process=True)
        ctl = dataclasses.replace(last.controller, enabled=False, fault_latched=True, fault_message=reason)
        return dataclasses.replace(last, controller=ctl, error=reason)

    def _send(self, message: tuple) -> None:
        assert self._requests is not None, 'start() first'
        with self._send_lock:
            self._requests.send(message)

    def _send_or_refuse(self, message: tuple) -> None:
        try:
            data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            # before anything is written: the stream stays intact and the caller gets a refusal
            raise CommandRefused(f'request not sendable: {type(exc).__name__}: {exc}') from exc
        try:
            assert self._requests is not None, 'start() first'
            with self._send_lock:
                self._requests.send_bytes(data)
        except (OSError, ValueError) as exc:
            raise CommandRefused(f'servo loop process gone: {self.error or exc}') from exc

    def _request(self, build: Callable[[int, float], tuple]) -> Any:
        req = next(self._ids)
        slot = [threading.Event(), False, None]
        with self._pending_lock:
            self._pending[req] = slot
        try:
            # the loop process refuses the request after the deadline, so a call reported as timed
            # out is never applied later
            self._send_or_refuse(build(req, time.monotonic() + self.reply_timeout))
            if not slot[0].wait(self.reply_timeout):
                raise CommandRefused(f'servo loop process did not answer within {self.reply_timeout} s')
        finally:
            with self._pending_lock:
                self._pending.pop(req, None)
        ok, value = slot[1], slot[2]
        if not ok:
            raise CommandRefused(value)
        return value

    # ------------------------------------------------------------------------------- events
    def _event_loop(self) -> None:
        assert self._events is not None
        # Normal scheduling on purpose: this thread publishes through DDS, and under SCHED_FIFO it
        # starved the middleware's own (normal-priority) threads, so that subscribers that joined
        # later went seconds without a joint state (measured: 3 of 6 servo starts).
        sock = self._events
        while True:
            try:
                batch = [sock.recv(_EVENT_SIZE)]
                while batch[-1]:  # what else is queued: handled in order, only the newest snapshot published
                    try:
                        batch.append(sock.recv(_EVENT_SIZE, socket.MSG_DONTWAIT))
                    except BlockingIOError:
                        break
            except OSError:
                batch = [b'']
            newest = max((i for i, d in enumerate(batch) if d[:1] == b'S'), default=-1)
            for i, data in enumerate(batch):
                if not data or (data[:1] == b'S' and i != newest):
                    continue
                try:
                    self._dispatch(('snap', decode_snapshot(data)) if data[:1] == b'S' else pickle.loads(data[1:]))
                except Exception as exc:  # noqa: BLE001 - a publisher problem must not end the event thread
                    self.event_errors += 1  # counted; the loop and the stream go on
                    self.last_event_error = f'{type(exc).__name__}: {exc}'
            if not batch[-1]:
                break
        rc = self._proc.wait() if self._proc is not None else None
        self.error = self.error or f'servo loop process exited (exit code {rc})'
        self._ready.set()
        with self._pending_lock:
            for slot in self._pending.values():
                slot[1], slot[2] = False, f'servo loop process gone: {self.error}'
                slot[0].set()
        if self.on_gone is not None and self._snapshot is not None and not self._stopping:
            with contextlib.suppress(Exception):
                self.on_gone(self.error)

    def _dispatch(self, msg: tuple) -> None:
        kind = msg[0]
        if kind == 'snap':
            if self._snapshot is not None and msg[1].cycle <= self._snapshot.cycle:
                return  # not newer than what the node has
            self._snapshot = msg[1]
            if self.on_snapshot is not None:
                self.on_snapshot()
        elif kind == 'reply':
            with self._pending_lock:
                slot = self._pending.get(msg[1])
            if slot is not None:
                slot[1], slot[2] = msg[2], msg[3]
                slot[0].set()
        elif kind == 'refused':
            if self.on_refused is not None:
                self.on_refused(msg[1])
        elif kind == 'ready':
            self._snapshot, self.backend_name = msg[1], msg[2]
            self._ready.set()
        elif kind == 'error':
            self.error = msg[1]
            self._ready.set()


# ----------------------------------------------------------------------------------- the process
class _Server:
    """The loop process's side: builds and runs the loop, answers requests, streams snapshots.

    Args:
        requests: The framed request stream from the node.
        request_socket: The same stream as a socket (``shutdown`` ends a blocked ``recv``: SIGTERM
            and a loop thread that ended by itself stop the process through it).
        events: The datagram socket to the node.
    """

    def __init__(self, requests: Connection, request_socket: socket.socket, events: socket.socket) -> None:
        self.requests = requests
        self.request_socket = request_socket
        self.events = events
        self.loop: ServoLoop | None = None
        self.dropped = 0
        self.memory_error = ''
        self.stopping = False

    def emit(self, msg: tuple | bytes, wait: bool = True) -> None:
        try:
            data = msg if isinstance(msg, bytes) else b'P' + pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:  # noqa: BLE001 - an unpicklable reply must not end the loop
            data = b'P' + pickle.dumps(('reply', msg[1], False, f'reply not sendable: {exc}')
                                       if msg[0] == 'reply' else ('refused', f'event not sendable: {exc}'))
        try:
            self.events.send(data, 0 if wait else socket.MSG_DONTWAIT)
        except BlockingIOError:
            self.dropped += 1  # the node is not reading: never wait for it
        except OSError:
            pass  # the node is gone; the request stream's end stops the loop

    def end(self) -> None:
        """Make the request loop end (from a signal handler or another thread): the loop then stops."""
        self.stopping = True
        with contextlib.suppress(OSError):
            self.request_socket.shutdown(socket.SHUT_RDWR)

    def serve(self) -> int:
        kind, spec = self.requests.recv()
        if kind != 'init':
            return 2
        loop = None
        try:
            try:
                loop = build_loop(spec)
            except (BackendError, ValueError) as exc:
                self.emit(('error', str(exc)))
                return 1
            self.loop = loop
            if spec.realtime_priority > 0:
                # before the loop runs: locking ~150 MB takes tens of ms; this thread takes the
                # interpreter lock beside the loop thread, so it runs at the loop's priority
                self.memory_error = lock_memory()
                set_realtime(spec.realtime_priority)
            try:
                loop.start()
            except (BackendError, ValueError) as exc:
                self.emit(('error', str(exc)))
                return 1
            self.emit(('ready', loop.snapshot, loop.backend.name))
            loop.on_snapshot = lambda: self.emit(encode_snapshot(loop.snapshot), wait=False)
            loop.on_refused = lambda reason: self.emit(('refused', reason))
            watcher = threading.Thread(target=self._watch, args=(loop,), name='pa10-loop-watch', daemon=True)
            watcher.start()
            while not self.stopping:
                try:
                    msg = self.requests.recv()
                except (EOFError, OSError):
                    break  # the node is gone, or end()
                if msg[0] == 'stop':
                    break
                self.handle(msg)
        finally:
            # No signal may interrupt the stop: the brakes and the backend's close must go out.
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
            if loop is not None:
                loop.on_snapshot = None
                loop.stop()
        return 0

    def _watch(self, loop: ServoLoop) -> None:
        """A loop thread that ended by itself (it braked) ends the process, so the node sees it gone."""
        loop.ended.wait()
        if not self.stopping:
            self.end()

    def handle(self, msg: tuple) -> None:
        loop = self.loop
        assert loop is not None
        req = 0
        try:
            kind, req, deadline = msg[0], msg[1], msg[2]
            if deadline and time.monotonic() > deadline:
                # the node has given up waiting: applying it now would surprise the caller
                raise CommandRefused('request expired before the loop process took it')
            if kind == 'call':
                method, args, kwargs = msg[3], msg[4], msg[5]
                value = loop.call(method, *args, reply=req != 0, **kwargs)
            elif kind == 'status':
                value = loop.status()
                notes = [value.error, self.memory_error,
                         f'{self.dropped} snapshots dropped (the node did not read them)' if self.dropped else '']
                error = '; '.join(n for n in notes if n)
                value = dataclasses.replace(value, error=error, process=True)
            else:
                raise CommandRefused(f'unknown request {kind!r}')
        except CommandRefused as exc:
            self._refused(req, str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - a bad request must not end the loop
            self._refused(req, f'{type(exc).__name__}: {exc}')
            return
        if req:
            self.emit(('reply', req, True, value))

    def _refused(self, req: int, reason: str) -> None:
        self.emit(('reply', req, False, reason) if req else ('refused', reason))


def lock_memory() -> str:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``: the loop never waits for a page fault; '' or why refused."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(1 | 2) != 0:
            return f'mlockall refused: {os.strerror(ctypes.get_errno())} (raise the memlock limit)'
    except (OSError, AttributeError) as exc:
        return f'mlockall unavailable: {exc}'
    return ''


def _exit_with_parent() -> None:
    """Linux: SIGTERM this process when the driver process dies (PR_SET_PDEATHSIG)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1


def main(argv: list[str] | None = None) -> int:
    """``python -m pa10_driver.loop_process REQUEST_FD EVENT_FD`` (started by :class:`LoopProcess`)."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print('usage: python -m pa10_driver.loop_process REQUEST_FD EVENT_FD (started by the driver node)',
              file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node decides when the loop stops
    request_socket = socket.socket(fileno=int(argv[0]))
    requests = Connection(os.dup(request_socket.fileno()))
    events = socket.socket(fileno=int(argv[1]))
    # a small send buffer: a node that stops reading loses snapshots after ~50 ms, not ~330 ms of backlog
    events.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, EVENT_SEND_BUFFER)
    server = _Server(requests, request_socket, events)
    # SIGTERM (systemd, the parent-death signal) only ends the request loop; serve() then stops the
    # loop with SIGTERM blocked, so a second signal cannot cut the brake and close short.
    signal.signal(signal.SIGTERM, lambda _signum, _frame: server.end())
    _exit_with_parent()
    # The loop thread waits at most this long for the interpreter lock (default 5 ms: 2.5 cycles).
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    return server.serve()


if __name__ == '__main__':
    sys.exit(main())
