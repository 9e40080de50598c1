"""One ``main()`` for every suite node: init → construct → spin → ordered teardown, exit 0 on SIGINT/SIGTERM.

Why not ``rclpy.spin(node)`` with rclpy's own signal handler: that handler shuts the context down the
moment SIGINT arrives, while the node's own threads (the driver's servo loop, the servo and
computed-torque loops) and its timers may still publish; their ``publish`` then fails with
"publisher's context is invalid" and the process exits 1 on an ordinary Ctrl-C. Here SIGINT and
SIGTERM only set a flag; the executor is polled with a short timeout, and the teardown runs in the
order of the ros2 examples (``examples_rclpy_executors/composed.py``) while the context is still
valid: executor shutdown, node destroyed (which stops the node's threads), context shut down.

The executor is rclpy's ``EventsExecutor`` (:func:`make_executor`): measured on this project's 2-core
machine, a node that receives a 500 Hz ``JointState`` stream takes 2-4 % of a core on it and 24 % on
the ``SingleThreadedExecutor``, and a 500 Hz timer that publishes takes 5 % against 29 %. Its
``spin()`` in rclpy 7.1.6 busy-waits on the clock (a whole core while idle), so it is always driven
by ``spin_once`` with a timeout, which blocks.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from pa10_msgs_py.params import Param, markdown_table

#: How often the spin loop looks at the stop flag [s].
STOP_POLL_PERIOD = 0.1

#: Interpreter-lock switch interval of every suite node process [s]. Each node has a thread beside
#: the executor that must run on time (the servo and computed-torque loops, the driver's snapshot
#: publisher); with Python's default (5 ms) a thread that wakes waits up to 5 ms for the lock while
#: the executor runs Python: measured in the servo node, loop period p99 20 ms, twist-to-command
#: latency median 11.5 ms.
GIL_SWITCH_INTERVAL = 0.0005


def make_executor(context: Context | None = None) -> Executor:
    """The executor every suite process spins its nodes with (module docstring): drive it with
    ``spin_once(timeout_sec=...)``, never ``spin()``."""
    return EventsExecutor(context=context)


def run_node(make_node: Callable[[], Node], args: list[str] | None = None,
             startup_errors: tuple[type[BaseException], ...] = (ValueError,),
             schema: Sequence[Param] | None = None) -> int:
    """Run one node until SIGINT or SIGTERM and return the process exit status.

    Args:
        make_node: Builds the node (after ``rclpy.init``).
        args: Command-line arguments (``--ros-args ...``); default ``sys.argv``.
        startup_errors: Exceptions of ``make_node`` that mean "cannot start with this
            configuration": printed as one line, exit status 1 (anything else propagates).
        schema: The node's parameter table; with ``--params-md`` among the arguments it is
            printed as Markdown and nothing is started.

    Returns:
        0 after a signal or an external shutdown, 1 when the node could not start.
    """
    if schema is not None and '--params-md' in (sys.argv if args is None else args):
        print(markdown_table(schema))
        return 0
    stop = threading.Event()
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    node: Node | None = None
    executor: Executor | None = None
    code = 0
    try:
        try:
            node = make_node()
        except startup_errors as exc:
            sys.stderr.write(f'cannot start: {exc}\n')
            return 1
        executor = make_executor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=STOP_POLL_PERIOD)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code
