"""The ``arcnet.*`` rows of the driver's parameter schema (read by :meth:`ArcnetConfig.from_params`).

The driver node appends :data:`ARCNET_PARAMS` to its own schema; defaults equal
:class:`~pa10_driver.arcnet.backend.ArcnetConfig`'s, so a test of that equality keeps them in step.
"""

from __future__ import annotations

from pa10_driver.arcnet.backend import ArcnetConfig
from pa10_msgs_py.params import Param

_D = ArcnetConfig()

ARCNET_PARAMS: tuple[Param, ...] = (
    Param('arcnet.transport', _D.transport, 'ARCNET link: raw (Linux ARCNET interface, needs CAP_NET_RAW) or udp '
          '(one frame per datagram, to the arcnet_emulator or a bridge)', read_only=True, choices=('raw', 'udp')),
    Param('arcnet.interface', _D.interface, 'ARCNET interface name for transport raw', read_only=True),
    Param('arcnet.udp_host', _D.udp_host, 'peer address for transport udp', read_only=True),
    Param('arcnet.udp_port', _D.udp_port, 'peer UDP port for transport udp', range=(1, 65535), read_only=True),
    Param('arcnet.pc_node', _D.pc_node, 'our ARCNET node id (the board must be set to it)', range=(0, 255),
          read_only=True),
    Param('arcnet.controller_node', _D.controller_node, 'the controller ARCNET node id', range=(0, 255),
          read_only=True),
    Param('arcnet.arm', _D.arm, 'controller type: 7C (7 axes) or 6C (slot 2 unused)', read_only=True,
          choices=('7C', '6C')),
    Param('arcnet.reply_timeout', _D.reply_timeout, 'wait for the reply to a motion command; keep '
          '(1 + retries) x reply_timeout below the cycle', 's', (0.0001, 0.1), read_only=True),
    Param('arcnet.retries', _D.retries, 'resends (new seq) of a motion command whose reply timed out or was '
          'invalid, within one cycle', range=(0, 5), read_only=True),
    Param('arcnet.max_missed', _D.max_missed, 'consecutive cycles without a valid reply that latch a fault '
          '(the controller itself brakes after 3)', range=(1, 100), read_only=True),
    Param('arcnet.startup_timeout', _D.startup_timeout, 'wait for replies to A, S, E and the start-up command',
          's', (0.001, 1.0), read_only=True),
    Param('arcnet.startup_retries', _D.startup_retries, 'resends of a start-up frame', range=(0, 10),
          read_only=True),
    Param('arcnet.gear_ratios', list(_D.gear_ratios), 'joint torque / motor torque per axis S1..W2 (unknown, '
          'protocol Q13: confirm before enabling torque mode)', range=(1.0, 1000.0), read_only=True),
    Param('arcnet.torque_mode', _D.torque_mode, 'allow torque-mode commands (off: a torque command brakes '
          'the axis and latches a fault)', read_only=True),
    Param('arcnet.reply_torque_motor_side', _D.reply_torque_motor_side, 'the reply torque is motor side '
          '(multiplied by the gear ratio to give joint torque), Q13', read_only=True),
    Param('arcnet.brake_bit_engages', _D.brake_bit_engages, 'servo command bit 0x0001 set = brake engaged (Q1)',
          read_only=True),
    Param('arcnet.unused_field', _D.unused_field, 'value written in the field the mode does not select: zero, '
          'or same (Orca), Q2', read_only=True, choices=('zero', 'same')),
    Param('arcnet.alarm_clear_base', _D.alarm_clear_base, 'axis number sent in alarm clear for S1 (1: Orca '
          'driver, 0: Orca test), Q3', range=(0, 1), read_only=True),
    Param('arcnet.check_cmd_echo', _D.check_cmd_echo, 'require the motion reply to echo C (Q5)', read_only=True),
    Param('arcnet.seq_start', _D.seq_start, 'first sequence number', range=(0, 127), read_only=True),
    Param('arcnet.seq_step', _D.seq_step, 'sequence number step (2 with start 1 = Orca odd numbers), Q7',
          range=(1, 2), read_only=True),
    Param('arcnet.stop_on_other_alarm', _D.stop_on_other_alarm, 'set option bit 0x0010: an alarm on any axis '
          'stops every axis', read_only=True),
    Param('arcnet.monitor_deadman', _D.monitor_deadman, 'ask the controller to monitor the dead-man switch '
          '(comm bit 0x0008)', read_only=True),
    Param('arcnet.limit_horizon', _D.limit_horizon, 'speed guard look-ahead: a speed that would pass a joint '
          'limit within this time is zeroed', 's', (0.0, 0.1), read_only=True),
    Param('arcnet.torque_limit_margin', _D.torque_limit_margin, 'torque guard: within this distance of a '
          'limit, torque towards it brakes the axis', 'rad', (0.0, 0.5), read_only=True),
    Param('arcnet.power_grace_cycles', _D.power_grace_cycles, 'cycles an axis may report servo power off after '
          'servo on was commanded, before a fault', range=(1, 1000), read_only=True),
)
