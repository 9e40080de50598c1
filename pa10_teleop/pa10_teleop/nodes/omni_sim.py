"""``omni_sim``: a simulated Phantom Omni publishing a scripted stylus pose (CRTK names, omni_base, SI).

Topics (phantom_omni.md 3.11, native profile):
    out ``omni/measured_cp`` (geometry_msgs/PoseStamped, frame ``omni_base``, m) at ``rate``;
    in ``omni/servo_cf`` (geometry_msgs/WrenchStamped, N): counted and held, like the real drivers.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node

from pa10_msgs_py import names
from pa10_msgs_py.node_main import run_node
from pa10_msgs_py.params import Param, declare, values
from pa10_teleop.scripted import SCRIPTS, make_script

SCHEMA = (
    Param('rate', 500.0, 'publish rate of omni/measured_cp', 'Hz', (1.0, 1000.0), read_only=True),
    Param('script', 'pa10_circle', 'scripted operator motion', read_only=True, choices=tuple(sorted(SCRIPTS))),
    Param('radius', 0.050, 'circle radius (pa10_circle)', 'm', (0.001, 0.2), read_only=True),
    Param('period', 10.0, 'time for one circle (pa10_circle)', 's', (0.5, 600.0), read_only=True),
    Param('duration', 0.0, 'stop publishing and exit after this time; 0 = run until stopped', 's', (0.0, 1e6),
          read_only=True),
)


class OmniSim(Node):
    """Publishes the script's pose at a fixed rate; keeps the last commanded force."""

    def __init__(self, **kwargs) -> None:
        super().__init__('omni_sim', **kwargs)
        declare(self, SCHEMA)
        self.cfg = values(self, SCHEMA)
        script_args = {'radius': self.cfg['radius'], 'period': self.cfg['period']} \
            if self.cfg['script'] == 'pa10_circle' else {}
        self.script = make_script(self.cfg['script'], **script_args)
        self.pub = self.create_publisher(PoseStamped, names.OMNI_MEASURED_CP, names.STATE_QOS)
        self.create_subscription(WrenchStamped, names.OMNI_SERVO_CF, self._on_force, names.COMMAND_QOS)
        self.forces_received = 0
        self.last_force = (0.0, 0.0, 0.0)
        self.t0 = self.get_clock().now()
        self.done = False
        self.timer = self.create_timer(1.0 / self.cfg['rate'], self._tick)

    def _on_force(self, msg: WrenchStamped) -> None:
        self.forces_received += 1
        self.last_force = (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z)

    def _tick(self) -> None:
        now = self.get_clock().now()
        t = (now - self.t0).nanoseconds * 1e-9
        if self.cfg['duration'] > 0 and t >= self.cfg['duration']:
            self.done = True
            return
        p = self.script.position(t)
        msg = PoseStamped()
        msg.header.stamp = now.to_msg()
        msg.header.frame_id = names.OMNI_BASE_FRAME
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        msg.pose.orientation.w = 1.0
        self.pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Run the simulated Omni until SIGINT or SIGTERM."""
    return run_node(OmniSim, args, schema=SCHEMA)


if __name__ == '__main__':
    sys.exit(main())
