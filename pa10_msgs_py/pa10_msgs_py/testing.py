"""Launch-free integration testing for the PA10 suite (and for scripts of its users).

Start suite executables as processes exactly as ``ros2 run`` would, or nodes in-process on an
executor thread; give every test its own ROS domain id with localhost-only discovery; wait for
conditions with bounds, never for durations; tear down deterministically.

Example (pytest):

    from pa10_msgs_py.testing import RosHarness

    def test_driver_publishes_joint_states():
        with RosHarness() as ros:
            driver = ros.run('pa10_driver', 'driver', parameters={'state_rate': 500.0})
            states = ros.collect('joint_states', JointState)
            states.wait_for(lambda msgs: len(msgs) >= 100, timeout=10.0)
            ...
        # processes terminated (SIGINT, then SIGTERM/SIGKILL), exit codes checked, executor stopped,
        # nodes destroyed, context shut down -- in that order.

Everything here waits on a condition with a timeout and raises :class:`WaitTimeout` (an
``AssertionError``, so pytest shows it as a failure with the reason) when the bound passes.
"""

from __future__ import annotations

import contextlib
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from pa10_msgs_py.names import STATE_RECORD_QOS
from pa10_msgs_py.node_main import STOP_POLL_PERIOD, make_executor

#: Base of the TCP ports (127.0.0.1) used to reserve domain ids across processes.
_DOMAIN_LOCK_PORT_BASE = 38600
#: Fast DDS supports domain ids 0..232; 0 is the default that other software uses, so skip it.
_DOMAIN_RANGE = (1, 232)


class WaitTimeout(AssertionError):
    """A bounded wait ended before its condition held."""


def _wait(predicate: Callable[[], bool], timeout: float, what: str, cond: threading.Condition | None = None,
          poll: float = 0.005) -> None:
    """Wait until ``predicate()`` is true, at most ``timeout`` seconds (condition-driven when possible)."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise WaitTimeout(f'timed out after {timeout:.3g} s waiting for {what}')
        if cond is not None:
            with cond:
                cond.wait(min(remaining, 0.05))
        else:
            time.sleep(min(remaining, poll))  # polling a condition with a bound, not a fixed delay


@contextlib.contextmanager
def reserved_domain_id(seed: int | None = None):
    """Reserve a ROS domain id no other process of this machine holds (a TCP port on 127.0.0.1).

    Yields:
        An int in 1..232, reserved until the context exits.
    """
    rng = random.Random(seed if seed is not None else (os.getpid() * 7919 + time.monotonic_ns()))
    lo, hi = _DOMAIN_RANGE
    candidates = list(range(lo, hi + 1))
    rng.shuffle(candidates)
    for dom in candidates:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            s.bind(('127.0.0.1', _DOMAIN_LOCK_PORT_BASE + dom))
        except OSError:
            s.close()
            continue
        try:
            yield dom
        finally:
            s.close()
        return
    raise RuntimeError('no free ROS domain id')


def executable_path(package: str, executable: str) -> str:
    """Return ``<prefix>/lib/<package>/<executable>`` as ``ros2 run`` finds it (ament index).

    Raises:
        FileNotFoundError: the package is not in the ament index, or it has no such executable.
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError as exc:
        raise FileNotFoundError(f'package {package!r} not found in the ament index '
                                f'(AMENT_PREFIX_PATH={os.environ.get("AMENT_PREFIX_PATH", "")!r})') from exc
    path = os.path.join(prefix, 'lib', package, executable)
    if not os.access(path, os.X_OK):
        libdir = os.path.join(prefix, 'lib', package)
        have = sorted(os.listdir(libdir)) if os.path.isdir(libdir) else []
        raise FileNotFoundError(f'no executable {executable!r} in package {package!r} (has: {have})')
    return path


def _param_arg(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_param_arg(v) if not isinstance(v, str) else repr(v) for v in value) + ']'
    if isinstance(value, float):
        return repr(value)
    return str(value)


def ros_args(parameters: Mapping[str, Any] | None = None, remappings: Mapping[str, str] | None = None,
             node_name: str | None = None, namespace: str | None = None, log_level: str | None = None) -> list[str]:
    """Build the ``--ros-args`` argument list ``ros2 run`` passes (``-p``, ``-r``, ``__node``, ``__ns``)."""
    args = ['--ros-args']
    for k, v in (parameters or {}).items():
        args += ['-p', f'{k}:={_param_arg(v)}']
    for k, v in (remappings or {}).items():
        args += ['-r', f'{k}:={v}']
    if node_name:
        args += ['-r', f'__node:={node_name}']
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    if log_level:
        args += ['--log-level', log_level]
    return args


class Process:
    """A suite executable running as a child process, with its output captured to files."""

    def __init__(self, package: str, executable: str, args: Sequence[str], env: Mapping[str, str],
                 log_dir: str) -> None:
        self.name = f'{package}/{executable}'
        self.path = executable_path(package, executable)
        stem = os.path.join(log_dir, f'{package}.{executable}.{len(os.listdir(log_dir))}')
        self.stdout_path, self.stderr_path = stem + '.out', stem + '.err'
        self._out = open(self.stdout_path, 'wb')  # noqa: SIM115 - closed in stop()
        self._err = open(self.stderr_path, 'wb')  # noqa: SIM115
        self.argv = [self.path, *args]
        self.popen = subprocess.Popen(self.argv, stdout=self._out, stderr=self._err, stdin=subprocess.DEVNULL,
                                      env=dict(env), start_new_session=True)
        self.returncode: int | None = None
        self._final_output: str | None = None

    @property
    def pid(self) -> int:
        """The child's process id."""
        return self.popen.pid

    def alive(self) -> bool:
        """True while the process runs."""
        return self.popen.poll() is None

    def send_signal(self, sig: int) -> None:
        """Send ``sig`` to the process (not its group)."""
        if self.alive():
            self.popen.send_signal(sig)

    def wait(self, timeout: float) -> int:
        """Wait for the process to exit by itself; return its exit code."""
        try:
            self.returncode = self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired as exc:
            raise WaitTimeout(f'{self.name} still running after {timeout} s') from exc
        return self.returncode

    def stop(self, timeout: float = 10.0) -> int:
        """Stop like Ctrl-C (SIGINT), escalating to SIGTERM then SIGKILL; return the exit code."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if self.popen.poll() is not None:
                break
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.popen.pid, sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.popen.wait(timeout=wait)
        self.returncode = self.popen.wait()
        for f in (self._out, self._err):
            with contextlib.suppress(Exception):
                f.close()
        self._final_output = self.output()  # the log folder goes away with the harness
        return self.returncode

    def output(self) -> str:
        """Captured stdout and stderr so far (kept after the harness has exited)."""
        if self._final_output is not None:
            return self._final_output
        text = []
        for p in (self.stdout_path, self.stderr_path):
            with contextlib.suppress(OSError), open(p, errors='replace') as f:
                text.append(f.read())
        return '\n'.join(text)

    def report(self) -> str:
        """A paragraph for a failing test: command, exit code, output tail."""
        tail = self.output()[-4000:]
        return f'--- {self.name} (pid {self.pid}, exit {self.popen.poll()}) {" ".join(self.argv[1:])}\n{tail}'


class Collector:
    """Messages received on one topic, kept in order, with bounded waits on predicates."""

    def __init__(self, topic: str, keep: int | None = None) -> None:
        self.topic = topic
        self.messages: list[Any] = []
        self.receive_times: list[float] = []
        #: ``rmw`` message infos (``source_timestamp``, ``received_timestamp`` [ns]), with ``with_info``.
        self.infos: list[dict] = []
        self._keep = keep
        self._cond = threading.Condition()

    def _on_message(self, msg: Any) -> None:
        with self._cond:
            self.messages.append(msg)
            self.receive_times.append(time.monotonic())
            if self._keep is not None and len(self.messages) > self._keep:
                del self.messages[0]
                del self.receive_times[0]
            self._cond.notify_all()

    def _on_message_with_info(self, msg: Any, info: dict) -> None:
        with self._cond:
            self.infos.append(info)
            if self._keep is not None and len(self.infos) > self._keep:
                del self.infos[0]
        self._on_message(msg)

    def snapshot(self) -> list[Any]:
        """A copy of the messages received so far."""
        with self._cond:
            return list(self.messages)

    def clear(self) -> None:
        """Forget the messages received so far."""
        with self._cond:
            self.messages.clear()
            self.receive_times.clear()
            self.infos.clear()

    @property
    def last(self) -> Any:
        """The newest message, or ``None``."""
        with self._cond:
            return self.messages[-1] if self.messages else None

    def wait_for(self, predicate: Callable[[list[Any]], bool], timeout: float, what: str = '') -> list[Any]:
        """Wait until ``predicate(messages)`` holds; return the messages then.

        Raises:
            WaitTimeout: the bound passed (the message says how many messages had arrived).
        """
        result: list[Any] = []

        def check() -> bool:
            nonlocal result
            with self._cond:
                msgs = list(self.messages)
            if predicate(msgs):
                result = msgs
                return True
            return False

        try:
            _wait(check, timeout, what or f'a condition on {self.topic}', self._cond)
        except WaitTimeout as exc:
            raise WaitTimeout(f'{exc} ({len(self.messages)} messages received on {self.topic})') from None
        return result

    def wait_for_count(self, n: int, timeout: float) -> list[Any]:
        """Wait until at least ``n`` messages have arrived."""
        return self.wait_for(lambda m: len(m) >= n, timeout, f'{n} messages on {self.topic}')

    def wait_for_message(self, predicate: Callable[[Any], bool] | None = None, timeout: float = 10.0,
                         what: str = '') -> Any:
        """Wait for a message (received after this call) for which ``predicate(msg)`` holds; return it."""
        with self._cond:
            start = len(self.messages) if self._keep is None else None
            start_time = time.monotonic()
        found: list[Any] = []

        def pred(msgs: list[Any]) -> bool:
            if start is not None:
                candidates = msgs[start:]
            else:
                with self._cond:
                    candidates = [m for m, t in zip(self.messages, self.receive_times) if t >= start_time]
            for m in candidates:
                if predicate is None or predicate(m):
                    found.append(m)
                    return True
            return False

        self.wait_for(pred, timeout, what or f'a matching message on {self.topic}')
        return found[0]


class RosHarness:
    """One test's ROS world: a domain id, a context, a helper node on an executor thread, processes.

    Use as a context manager. Teardown order: processes (SIGINT → exit code), executor shutdown,
    nodes destroyed, executor thread joined, context shut down, domain id released.

    Args:
        domain_id: Use this id instead of reserving a free one.
        check_exit_codes: On exit, fail if a process ended with a non-zero status (the report
            includes its output).
        env: Extra environment for child processes.
    """

    def __init__(self, domain_id: int | None = None, check_exit_codes: bool = True,
                 env: Mapping[str, str] | None = None) -> None:
        self._requested_domain = domain_id
        self._check_exit_codes = check_exit_codes
        self._extra_env = dict(env or {})
        self._stack = contextlib.ExitStack()
        self.processes: list[Process] = []
        self.nodes: list[Node] = []
        self.domain_id = -1
        self.context: Context | None = None
        self.executor: Executor | None = None
        self._stopping = threading.Event()
        self.node: Node | None = None
        self._thread: threading.Thread | None = None
        self._info_node: Node | None = None
        self._info_executor: SingleThreadedExecutor | None = None
        self._info_thread: threading.Thread | None = None
        self.log_dir = ''

    # --- lifecycle ----------------------------------------------------------------------------

    def __enter__(self) -> RosHarness:
        try:
            if self._requested_domain is None:
                self.domain_id = self._stack.enter_context(reserved_domain_id())
            else:
                self.domain_id = self._requested_domain
            self.log_dir = self._stack.enter_context(tempfile.TemporaryDirectory(prefix='pa10_test_'))
            os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
            self.context = Context()
            rclpy.init(context=self.context, domain_id=self.domain_id)
            self.executor = make_executor(self.context)
            self.node = Node(f'pa10_test_{os.getpid()}_{self.domain_id}', context=self.context)
            self.executor.add_node(self.node)
            self.nodes.append(self.node)
            self._thread = threading.Thread(target=self._spin, args=(self.executor,), name='pa10-test-executor',
                                            daemon=True)
            self._thread.start()
        except BaseException:
            self._stack.close()
            raise
        return self

    def _spin(self, executor: Executor) -> None:
        with contextlib.suppress(ExternalShutdownException, rclpy.executors.ShutdownException):
            while not self._stopping.is_set() and self.context.ok():
                executor.spin_once(timeout_sec=STOP_POLL_PERIOD)

    def _info_helper(self) -> Node:
        """The node for subscriptions whose callbacks take the message info, on an executor of its own.

        rclpy 7.1.6's ``EventsExecutor`` fails in ``spin_once`` (SystemError) on such a callback, so
        they run on a ``SingleThreadedExecutor`` thread, created on first use.
        """
        if self._info_node is None:
            self._info_executor = SingleThreadedExecutor(context=self.context)
            self._info_node = Node(f'pa10_test_info_{os.getpid()}_{self.domain_id}', context=self.context)
            self._info_executor.add_node(self._info_node)
            self.nodes.append(self._info_node)
            self._info_thread = threading.Thread(target=self._spin, args=(self._info_executor,),
                                                 name='pa10-test-info-executor', daemon=True)
            self._info_thread.start()
        return self._info_node

    def __exit__(self, exc_type, exc, tb) -> None:
        failures = []
        for p in self.processes:
            code = p.stop()
            # A node stopped by SIGINT exits 0 (or -2 / 130 when it did not catch it).
            if self._check_exit_codes and code not in (0, -signal.SIGINT, 128 + signal.SIGINT) and not getattr(
                    p, 'expect_failure', False):
                failures.append(p.report())
        if exc is not None:
            for p in self.processes:
                sys.stderr.write(p.report() + '\n')
        self._stopping.set()
        for thread in (self._thread, self._info_thread):
            if thread is not None:
                thread.join(timeout=5.0)
        for executor in (self.executor, self._info_executor):
            if executor is not None:
                executor.shutdown(timeout_sec=5.0)
        for n in self.nodes:
            with contextlib.suppress(Exception):
                n.destroy_node()
        if self.context is not None:
            rclpy.try_shutdown(context=self.context)
        # Drop the references: a destroyed in-process node must not outlive its test (its native
        # members would otherwise live until interpreter exit).
        self.nodes.clear()
        self.node = self._info_node = None
        self.executor = self._info_executor = None
        self._thread = self._info_thread = None
        self._stack.close()
        if failures and exc is None:
            raise AssertionError('process(es) exited with an error:\n' + '\n'.join(failures))

    # --- processes and nodes --------------------------------------------------------------------

    def child_env(self) -> dict[str, str]:
        """Environment of child processes: this one plus the test's domain and localhost discovery."""
        env = dict(os.environ)
        env.update(self._extra_env)
        env['ROS_DOMAIN_ID'] = str(self.domain_id)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env.setdefault('PYTHONUNBUFFERED', '1')
        env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
        return env

    def run(self, package: str, executable: str, parameters: Mapping[str, Any] | None = None,
            remappings: Mapping[str, str] | None = None, arguments: Iterable[str] = (),
            node_name: str | None = None, namespace: str | None = None, expect_failure: bool = False) -> Process:
        """Start ``package``'s ``executable`` as ``ros2 run package executable args --ros-args ...`` would.

        Args:
            parameters: ``-p name:=value`` pairs.
            remappings: ``-r from:=to`` pairs.
            arguments: Plain arguments before ``--ros-args``.
            expect_failure: Do not fail teardown on a non-zero exit code.
        """
        args = [*arguments, *ros_args(parameters, remappings, node_name, namespace)]
        p = Process(package, executable, args, self.child_env(), self.log_dir)
        p.expect_failure = expect_failure  # type: ignore[attr-defined]
        self.processes.append(p)
        return p

    def add_node(self, node: Node) -> Node:
        """Spin an in-process node on the harness executor (destroyed at teardown)."""
        assert self.executor is not None
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def node_kwargs(self) -> dict[str, Any]:
        """Keyword arguments that put a new in-process node into this harness's context."""
        return {'context': self.context}

    # --- topics and services ------------------------------------------------------------------

    def collect(self, topic: str, msg_type: Any, qos: QoSProfile | int = STATE_RECORD_QOS,
                keep: int | None = None, with_info: bool = False) -> Collector:
        """Subscribe to ``topic`` and keep every message (or the newest ``keep``).

        With ``with_info`` the collector also keeps each message's ``rmw`` info (the publisher's
        ``source_timestamp`` and the reader's ``received_timestamp``, for timing measured in the
        middleware rather than in this process).
        """
        assert self.node is not None
        c = Collector(topic, keep)
        if with_info:
            sub = self._info_helper().create_subscription(msg_type, topic, c._on_message_with_info, qos)
        else:
            sub = self.node.create_subscription(msg_type, topic, c._on_message, qos)
        c.subscription = sub  # type: ignore[attr-defined]
        return c

    def publisher(self, topic: str, msg_type: Any, qos: QoSProfile | int = 10):
        """Create a publisher on the helper node."""
        assert self.node is not None
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for_subscribers(self, publisher, count: int = 1, timeout: float = 10.0) -> None:
        """Wait until ``publisher`` has matched at least ``count`` subscriptions (discovery)."""
        _wait(lambda: publisher.get_subscription_count() >= count, timeout,
              f'{count} subscriber(s) on {publisher.topic_name}')

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 10.0) -> None:
        """Wait until ``topic`` has at least ``count`` publishers in the graph."""
        assert self.node is not None
        name = self.node.resolve_topic_name(topic)
        _wait(lambda: self.node.count_publishers(name) >= count, timeout, f'{count} publisher(s) on {name}')

    def client(self, srv_type: Any, name: str):
        """Create a service client on the helper node."""
        assert self.node is not None
        return self.node.create_client(srv_type, name)

    def wait_for_service(self, client, timeout: float = 10.0) -> None:
        """Wait until the client's service is available."""
        if not client.wait_for_service(timeout_sec=timeout):
            raise WaitTimeout(f'timed out after {timeout} s waiting for service {client.srv_name}')

    def call(self, client, request: Any, timeout: float = 10.0, attempts: int = 1) -> Any:
        """Call a service (asynchronously, waited with a bound) and return the response.

        Args:
            attempts: Send the request up to this many times, ``timeout / attempts`` apart, until one
                is answered. Only for idempotent services: a server that has just appeared may not
                yet have discovered this client's response reader, and then drops its first answers
                (the DDS service handshake matches requests before responses).
        """
        self.wait_for_service(client, timeout)
        done = threading.Event()
        futures = []
        for _ in range(max(1, attempts)):
            future = client.call_async(request)
            future.add_done_callback(lambda _f: done.set())
            futures.append(future)
            if done.wait(timeout / max(1, attempts)):
                break
        answered = [f for f in futures if f.done()]
        for f in futures:
            if not f.done():
                client.remove_pending_request(f)
        if not answered:
            raise WaitTimeout(f'timed out after {timeout} s waiting for a response from {client.srv_name}')
        if answered[0].exception() is not None:
            raise answered[0].exception()
        return answered[0].result()

    def wait_until(self, predicate: Callable[[], bool], timeout: float, what: str = 'a condition') -> None:
        """Wait until ``predicate()`` holds (polled with a bound)."""
        _wait(predicate, timeout, what)

    def report(self) -> str:
        """Output of every process, for assertion messages."""
        return '\n'.join(p.report() for p in self.processes)
