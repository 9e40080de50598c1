"""The PA10 servo controller's ARCNET protocol (``pa10_arcnet_protocol.md``), ROS-free.

* :mod:`pa10_driver.arcnet.protocol`: frame layouts, unit scalings with saturation, status and
  alarm decoding, reply validation (pure functions over bytes and numpy arrays).
* :mod:`pa10_driver.arcnet.transport`: one small frame transport interface with a Linux raw
  ARCNET socket and a UDP datagram implementation (one frame per datagram, for the emulator or a
  bridge).
* :mod:`pa10_driver.arcnet.backend`: :class:`ArcnetBackend`, the servo loop's :class:`Backend`
  for the real controller (start-up, per-cycle exchange, alarm clear, stop).

Nothing here imports ``rclpy``.
"""

from pa10_driver.arcnet.backend import ArcnetBackend, ArcnetConfig
from pa10_driver.arcnet.protocol import (
    COMM_ALARMS,
    SERVO_ALARMS,
    MotionFrame,
    Reply,
    ReplyCheck,
    decode_reply,
)
from pa10_driver.arcnet.transport import RawArcnetTransport, Transport, UdpTransport

__all__ = [
    'COMM_ALARMS', 'SERVO_ALARMS', 'ArcnetBackend', 'ArcnetConfig', 'MotionFrame', 'RawArcnetTransport',
    'Reply', 'ReplyCheck', 'Transport', 'UdpTransport', 'decode_reply',
]
