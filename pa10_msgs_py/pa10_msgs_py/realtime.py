"""Real-time scheduling of a node's time-critical thread (the driver's servo loop, the servo's loop).

No rclpy. Linux only; elsewhere, or without CAP_SYS_NICE, the request is refused and the caller
says so (a warning and its diagnostics) and runs at normal priority.
"""

from __future__ import annotations

import os


def set_realtime(priority: int) -> str:
    """Put the calling thread under SCHED_FIFO ``priority``; return '' or why it was refused.

    Every thread that takes the interpreter lock beside a real-time thread should run at its
    priority too, or be short: a normal thread preempted while it holds the lock stalls the
    real-time one for a scheduler time slice (priority inversion).
    """
    try:  # Linux: pid 0 is the calling thread
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return ''
    except (AttributeError, OSError) as exc:  # not permitted (no CAP_SYS_NICE) or not Linux
        return f'SCHED_FIFO {priority} refused: {exc}'
