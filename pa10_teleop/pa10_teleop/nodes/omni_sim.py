"""``omni_sim``: a simulated Phantom Omni / Geomagic Touch that a bridge cannot tell from a driver.

A loop thread advances the device model (:class:`pa10_teleop.omni_device.OmniDevice`) on a 1 kHz
grid, toward the hand target of the script (:mod:`pa10_teleop.scripted`), and publishes at the
profile's rate through one output profile (``profile``: ``crtk``, ``saw``, ``omni_msgs``,
``geomagic_control``; topic names from ``pa10_msgs_py.names.OMNI_PROFILE_TOPICS``, conversions from
:mod:`pa10_teleop.profiles`), with publication jitter and stalls, the buttons, and the faults of
:mod:`pa10_teleop.sim_output`. The profile's force topic is subscribed and its last force held (as
the real drivers do); the force the motors apply is published on ``omni_sim/applied_force``.
``omni_sim/start`` (std_srvs/Trigger) starts the script when ``autostart`` is false.
docs/nodes/omni_sim.md documents the topics, parameters and faults.
"""

from __future__ import annotations

import random
import sys
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Header, String
from std_srvs.srv import Trigger

from pa10_msgs_py import names
from pa10_msgs_py.conversions import matrix_to_quaternion, ns_to_time
from pa10_msgs_py.loop import PeriodicLoop
from pa10_msgs_py.node_main import run_node
from pa10_msgs_py.params import Param, declare, values
from pa10_msgs_py.realtime import set_realtime
from pa10_teleop.omni_device import DeviceParams, OmniDevice
from pa10_teleop.omni_model import DRIVER_JOINT_NAMES, JOINT_NAMES, OmniGeometry
from pa10_teleop.profiles import PROFILES, profile, vector_from_profile
from pa10_teleop.scripted import SCRIPTS, Script, buttons_at, load_replay_csv, make_script
from pa10_teleop.sim_output import FAULTS, SimConfig, SimOutput, parse_faults

#: The device's internal sample period [s].
DEVICE_DT = 0.001

SCHEMA = (
    Param('profile', 'crtk', 'output profile: the driver family imitated (topics, frames, units, rate, stamps)',
          read_only=True, choices=tuple(PROFILES)),
    Param('rate', 0.0, 'publish rate; 0 = the profile\'s (crtk and saw 500, omni_msgs 1000, geomagic_control '
          '100); 100 gives the thesis\'s 10 ms samples', 'Hz', (0.0, 1000.0), read_only=True),
    Param('script', 'hold', 'scripted operator motion', read_only=True, choices=tuple(sorted(SCRIPTS))),
    Param('autostart', True, 'start the script at once; false: hold its first pose until omni_sim/start',
          read_only=True),
    Param('lead_in', 0.0, 'the motion starts this long after the script (its presses and faults do not wait)',
          's', (0.0, 600.0), read_only=True),
    Param('duration', 0.0, 'stop publishing after this script time; 0 = run until stopped', 's', (0.0, 1e6),
          read_only=True),
    Param('centre', [0.0, 0.0, 0.0], 'centre of the scripted motions (omni_base)', 'm', (-0.3, 0.3),
          read_only=True),
    Param('radius', 0.050, 'circle radius (pa10_circle)', 'm', (0.001, 0.2), read_only=True),
    Param('period', 10.0, 'time for one circle (pa10_circle)', 's', (0.5, 600.0), read_only=True),
    Param('turns', 0.0, 'circles drawn before holding the end point (pa10_circle); 0 = forever', '',
          (0.0, 1000.0), read_only=True),
    Param('stroke', 0.060, 'stroke of clutch_ratchet along x', 'm', (0.001, 0.15), read_only=True),
    Param('stroke_time', 2.0, 'time of one clutch_ratchet stroke', 's', (0.2, 10.0), read_only=True),
    Param('max_speed', 0.05, 'mean speed limit of a freeform move', 'm/s', (0.001, 0.3), read_only=True),
    Param('extent', [0.030, 0.060, 0.050], 'half extents of the freeform waypoint box', 'm', (0.001, 0.3),
          read_only=True),
    Param('workspace_half_extents', [0.035, 0.080, 0.060], 'boundary_probe: the workspace box it pushes 20 mm '
          'beyond (the bridge\'s default)', 'm', (0.001, 0.3), read_only=True),
    Param('replay_file', '', 'replay: a CSV of t and 4x4 transforms (omni_base, m), or a bag with '
          'omni/measured_cp', read_only=True),
    Param('presses', [''], 'button presses "B@T+D": button B (1 or 2) at script time T for D s (besides the '
          'script\'s own)',
          read_only=True),
    Param('seed', 0, 'random seed (noise, gimbal offsets, stalls, freeform waypoints)', '', (0, 2**31 - 1),
          read_only=True),
    Param('rigid_hand', False, 'the stylus follows the script exactly (commanded forces do not move it)',
          read_only=True),
    Param('hand_stiffness', 300.0, 'hand-stylus coupling stiffness', 'N/m', (10.0, 5000.0), read_only=True),
    Param('origin', [0.0, -0.110, -0.035], 'OpenHaptics origin offset o in omni_hd (Geomagic Touch value)', 'm',
          (-0.5, 0.5), read_only=True),
    Param('sensor_noise', True, 'gimbal noise, random walk and offset, velocity noise (off: ideal sensors, '
          'quantisation kept)', read_only=True),
    Param('jitter', 0.0002, 'standard deviation of the publication period', 's', (0.0, 0.01), read_only=True),
    Param('stall_probability', 0.001, 'per publication, a stall of 5-20 ms (a non-real-time kernel)', '',
          (0.0, 0.1), read_only=True),
    Param('glitch_probability', 0.0, 'per sample, a one-sample jump of 10-50 mm on one axis', '', (0.0, 0.1),
          read_only=True),
    Param('button_bounce', False, '1-3 extra toggles at every button edge', read_only=True),
    Param('saw_front_back', False, 'saw profile: button topics arm/front and arm/back (the 2025 names)',
          read_only=True),
    Param('omni_msgs_toggle', True, 'omni_msgs: presses toggle the state flags (fsuarez6); false: momentary '
          '(stevens)', read_only=True),
    Param('omni_msgs_units', 'mm', 'omni_msgs driver units: mm (pose in m, state in mm) or m (the trap: pose in '
          'km)', read_only=True, choices=('mm', 'm')),
    Param('faults', [''], 'injected faults "name@T+D": from script time T for D s (+D optional: to the end; one '
          'sample for nan_sample, glitch, duplicate_stamp); names: ' + ', '.join(FAULTS[1:]), read_only=True),
    Param('fault_button', 2, 'the button button_stuck holds down', '', (1, 2), read_only=True),
    Param('force_watchdog', 0.0, 'drop a commanded force older than this; 0 = hold it forever like the real '
          'drivers', 's', (0.0, 10.0), read_only=True),
    Param('realtime_priority', 45, 'SCHED_FIFO priority of the device loop and its executor (the real device '
          'is hardware of its own with a 1 kHz servo loop: above the bridge and the servo, below the driver\'s '
          'loop); 0: normal scheduling', '', (0, 98), read_only=True),
)


def parse_presses(items: list[str]) -> tuple[tuple[int, float, float], ...]:
    """``['2@1.0+0.4', ...]`` → ``((2, 1.0, 0.4), ...)``.

    Raises:
        ValueError: a malformed item.
    """
    out = []
    for item in items:
        if not item:
            continue
        try:
            b, rest = item.split('@')
            t, d = rest.split('+')
            out.append((int(b), float(t), float(d)))
        except ValueError:
            raise ValueError(f'presses: {item!r} is not "B@T+D"') from None
        if out[-1][0] not in (1, 2):
            raise ValueError(f'presses: {item!r}: the button is 1 or 2')
    return tuple(out)


def load_replay(path: str) -> Script:
    """A replay script from a CSV (:func:`pa10_teleop.scripted.load_replay_csv`) or a bag's ``omni/measured_cp``."""
    if path.endswith('.csv'):
        return load_replay_csv(path)
    from pa10_msgs_py.bag import BagReader
    from pa10_msgs_py.conversions import pose_to_matrix, time_to_sec
    from pa10_teleop.scripted import ReplayScript

    t, T = [], []
    with BagReader(path) as bag:
        for _topic, msg, _ns in bag.messages(topics=[names.OMNI_MEASURED_CP]):
            t.append(time_to_sec(msg.header.stamp))
            T.append(pose_to_matrix(msg.pose))
    if not t:
        raise ValueError(f'{path}: no {names.OMNI_MEASURED_CP} messages')
    t0 = t[0]
    return ReplayScript(times=tuple(x - t0 for x in t), positions=tuple(tuple(m[:3, 3]) for m in T),
                        rotations=tuple(m[:3, :3] for m in T))


class OmniSim(Node):
    """The simulated device (module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('omni_sim', **kwargs)
        declare(self, SCHEMA)
        c = self.cfg = values(self, SCHEMA)
        self.prof = profile(c['profile'])
        self.topics = dict(names.OMNI_PROFILE_TOPICS[c['profile']])
        if c['profile'] == 'saw' and c['saw_front_back']:
            self.topics['buttons'] = names.SAW_RENAMED_BUTTONS
        self.script = self._make_script(c)
        geo = OmniGeometry(origin_hd=tuple(c['origin']))
        noise = {} if c['sensor_noise'] else {'gimbal_noise': 0.0, 'gimbal_walk': 0.0, 'gimbal_offset': 0.0,
                                              'velocity_noise': 0.0}
        self.device = OmniDevice(DeviceParams(geometry=geo, rigid_hand=c['rigid_hand'],
                                              hand_stiffness=c['hand_stiffness'], force_watchdog=c['force_watchdog'],
                                              seed=c['seed'], **noise),
                                 self.script.position(0.0), self.script.rotation(0.0), DEVICE_DT,
                                 driver_velocity=c['profile'] in ('omni_msgs', 'geomagic_control'))
        self.output = SimOutput(self.prof, SimConfig(
            faults=parse_faults(c['faults']), fault_button=c['fault_button'],
            glitch_probability=c['glitch_probability'], bounce=c['button_bounce'],
            omni_msgs_toggle=c['omni_msgs_toggle'], omni_msgs_units_m=c['omni_msgs_units'] == 'm', seed=c['seed']),
            geo)
        self.period = 1.0 / (c['rate'] or self.prof.rate)
        self.rng = random.Random(c['seed'] + 1)
        self._make_interfaces()
        self._lock = threading.Lock()
        self._force = (np.zeros(3), 0.0)
        self.forces_received = 0
        self._started = threading.Event()
        if c['autostart']:
            self._started.set()
        self._ros_offset = self._clock_offset()
        self._t0 = time.monotonic()
        self._t_dev = 0.0  # device time on the 1 kHz grid [s since _t0]
        self._t_script0: float | None = None
        self._prev_stamp: int | None = None
        self._n = 0
        self._loop = PeriodicLoop('omni-sim', self.period, self._step,
                                  realtime_priority=int(c['realtime_priority']), on_error=self._loop_error)
        self._loop.start()
        # The executor thread (this one) runs the input callbacks and shares the interpreter lock with
        # the loop: at normal priority, preempted while it holds the lock, it stalled the loop for a
        # time slice (measured: 50-140 ms gaps in the stream on a loaded machine).
        prio = int(c['realtime_priority'])
        refused = set_realtime(prio) if prio > 0 else ''
        if refused:
            self.get_logger().warning(f'running at normal priority: {refused}')
        self.get_logger().info(f'omni_sim: profile {c["profile"]}, script {c["script"]}, '
                               f'{1.0 / self.period:.0f} Hz, faults {[x for x in c["faults"] if x] or "none"}')

    def _make_script(self, c: dict) -> Script:
        self.presses = parse_presses(c['presses'])
        if c['script'] == 'replay':
            if not c['replay_file']:
                raise ValueError('script replay needs replay_file')
            return load_replay(c['replay_file'])
        extent = c['workspace_half_extents'] if c['script'] == 'boundary_probe' else c['extent']
        return make_script(c['script'], centre=tuple(c['centre']), radius=c['radius'],
                           period=c['period'], turns=c['turns'], stroke=c['stroke'], move_time=c['stroke_time'],
                           max_speed=c['max_speed'],
                           seed=c['seed'], extent=tuple(extent))

    def _make_interfaces(self) -> None:
        t, q = self.topics, names.STATE_QOS
        self.pose_pub = self.create_publisher(PoseStamped, t['pose'], q)
        self.twist_pub = self.create_publisher(TwistStamped, t['twist'], q) if t['twist'] else None
        self.js_pub = self.create_publisher(JointState, t['joints'], q)
        self.button_pubs = [self.create_publisher(Joy, b, names.TRAJECTORY_QOS) for b in t['buttons']]
        self.extra_pub = self.create_publisher(Joy, t['extra'], q) if t['extra'] else None
        self.applied_pub = self.create_publisher(WrenchStamped, names.OMNI_SIM_APPLIED_FORCE, q)
        self.state_pub = self.create_publisher(String, names.OMNI_OPERATING_STATE, names.LATCHED_QOS)
        self.create_subscription(WrenchStamped, t['force'], self._on_force, names.COMMAND_QOS)
        self.create_service(Trigger, names.OMNI_SIM_START, self._on_start)

    def _on_force(self, msg: WrenchStamped) -> None:
        f = np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z])
        if not np.all(np.isfinite(f)):
            self.get_logger().warning('servo_cf refused: non-finite force', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._force = (vector_from_profile(self.prof, f), time.monotonic())
            self.forces_received += 1

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._started.set()
        response.success, response.message = True, 'script started'
        return response

    # ------------------------------------------------------------------ the loop
    def _step(self, mono: float) -> bool:
        """One publication: the device's 1 kHz samples up to now, then the newest one published."""
        jitter = abs(self.rng.gauss(0.0, self.cfg['jitter']))
        if self.rng.random() < self.cfg['stall_probability']:
            jitter += self.rng.uniform(0.005, 0.020)  # a non-real-time kernel's stall
        if jitter > 0:
            time.sleep(jitter)
            mono = time.monotonic()
        if self._t_script0 is None and self._started.is_set():
            self._t_script0 = self._t_dev
        stepped = False
        while self._t_dev + DEVICE_DT <= mono - self._t0:
            self._t_dev += DEVICE_DT
            self._device_step(self._t_dev, self._script_time())
            stepped = True
        ts = self._script_time()
        if not stepped or (self.cfg['duration'] > 0 and ts >= self.cfg['duration']):
            return True
        reading = self.device.read(self._t_dev, self.script.rotation(max(0.0, ts - self.cfg['lead_in'])))
        if self.prof.sample_stamps:  # the device sample's time on the ROS clock
            stamp_ns = self._ros_offset + int((self._t0 + self._t_dev) * 1e9)
        else:  # the drivers of these families stamp with the publish time
            stamp_ns = self.get_clock().now().nanoseconds
        self._prev_stamp = self._publish(ts, reading, stamp_ns, self._prev_stamp, self._n)
        self._n += 1
        return True

    def _script_time(self) -> float:
        return 0.0 if self._t_script0 is None else self._t_dev - self._t_script0

    def _loop_error(self, exc: BaseException) -> bool:
        self.get_logger().error(f'device loop failed: {exc!r}', throttle_duration_sec=1.0)
        return True

    def _clock_offset(self) -> int:
        """ROS time minus monotonic time [ns], from the tightest of a few paired readings."""
        best = None
        for _ in range(20):
            a = time.monotonic_ns()
            r = self.get_clock().now().nanoseconds
            b = time.monotonic_ns()
            if best is None or b - a < best[0]:
                best = (b - a, r - (a + b) // 2)
        return best[1]

    def _device_step(self, t_dev: float, ts: float) -> None:
        """One 1 kHz sample of the device's physics toward the script's target."""
        with self._lock:
            f, _ = self._force
        self.device.encoders_zero = self.output.encoders_zero(ts)
        self.device.command_force(self._driver_force(f), t_dev)
        self.device.step(t_dev, self.script.position(max(0.0, ts - self.cfg['lead_in'])), read=False)

    def _driver_force(self, f: np.ndarray) -> np.ndarray:
        """What the imitated driver does to a commanded force: omni_msgs adds -1 N·s/m damping, saw caps at 2 N."""
        if self.prof.name == 'omni_msgs':
            return f - 1.0 * np.array(self.device.vel)
        if self.prof.name == 'saw':
            n = float(np.linalg.norm(f))
            return f * (2.0 / n) if n > 2.0 else f
        return f

    def _publish(self, ts: float, r, stamp_ns: int, prev_stamp, n: int):
        sb = self.script.buttons(max(0.0, ts - self.cfg['lead_in']))
        pb = buttons_at(self.presses, ts)
        fr = self.output.frame(ts, r, (sb[0] or pb[0], sb[1] or pb[1]))
        if fr.duplicate_stamp and prev_stamp is not None:
            stamp_ns = prev_stamp
        stamp = ns_to_time(stamp_ns)
        for idx, state in fr.buttons:
            self._publish_button(idx, state, stamp)
        if fr.flags is not None and self.extra_pub is not None and self.prof.name == 'omni_msgs':
            self.extra_pub.publish(Joy(header=self._header(stamp, ''), buttons=[int(x) for x in fr.flags]))
        if n % 50 == 0:
            self.state_pub.publish(String(data='ENABLED' if fr.homed else 'ENABLED (not homed)'))
        if n % 5 == 0:
            w = WrenchStamped(header=self._header(stamp, names.OMNI_BASE_FRAME))
            w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = (float(x) for x in r.force)
            self.applied_pub.publish(w)
        if not self.output.publishing(ts):
            return prev_stamp
        self._publish_state(fr, stamp)
        return stamp_ns

    @staticmethod
    def _header(stamp, frame: str) -> Header:
        return Header(stamp=stamp, frame_id=frame)

    def _publish_button(self, idx: int, state, stamp) -> None:
        if idx == 0:
            self.button_pubs[0].publish(Joy(header=self._header(stamp, ''), buttons=[int(x) for x in state]))
        else:
            self.button_pubs[idx - 1].publish(Joy(header=self._header(stamp, ''), buttons=[int(state)]))

    def _publish_state(self, fr, stamp) -> None:
        pose = PoseStamped(header=self._header(stamp, self.prof.frame_id))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(x) for x in fr.position)
        (pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z,
         pose.pose.orientation.w) = matrix_to_quaternion(fr.rotation)
        self.pose_pub.publish(pose)
        if self.twist_pub is not None:
            tw = TwistStamped(header=self._header(stamp, self.prof.frame_id))
            tw.twist.linear.x, tw.twist.linear.y, tw.twist.linear.z = (float(x) for x in fr.velocity)
            tw.twist.angular.x, tw.twist.angular.y, tw.twist.angular.z = (float(x) for x in fr.angular)
            self.twist_pub.publish(tw)
        js = JointState(header=self._header(stamp, ''))
        js.name = list(JOINT_NAMES if self.prof.name == 'crtk' else DRIVER_JOINT_NAMES)
        js.position = [float(x) for x in fr.joints]
        if fr.effort is not None:
            js.effort = [float(x) for x in fr.effort]
        self.js_pub.publish(js)
        if self.prof.name == 'geomagic_control' and self.extra_pub is not None:
            joy = Joy(header=self._header(stamp, ''))
            joy.axes = [float(x) for x in fr.position] + [float(x) for x in fr.joints[3:]]
            joy.buttons = [int(b) for b in self.output.buttons]
            self.extra_pub.publish(joy)

    def destroy_node(self) -> None:
        """Stop the loop thread, then the node."""
        self._loop.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the simulated Omni until SIGINT or SIGTERM."""
    return run_node(OmniSim, args, schema=SCHEMA)


if __name__ == '__main__':
    sys.exit(main())

