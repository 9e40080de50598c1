"""Every input profile: the simulator imitates a driver family, the bridge reads it through its adapter.

One run: a simulator and a bridge per family, each pair in a namespace of its own (their topics
differ by family anyway), no PA10. The device holds one pose with ideal sensors, so every adapter
must read the same position, the omni_msgs ``units: m`` trap (km) included once the bridge is told
(``pose_unit: km``); an engage press through the family's button topic must reach the bridge (which
refuses it: there is no robot); millimetres on an SI profile must be refused and fault.
"""

import numpy as np
import pytest
from std_srvs.srv import Trigger

from pa10_msgs_py import names
from pa10_msgs_py.msg import TeleopStatus
from pa10_msgs_py.testing import RosHarness

pytestmark = pytest.mark.integration

CENTRE = [0.010, 0.020, 0.030]  # [m] omni_base
#: namespace → (profile, extra parameters of both nodes)
PAIRS = {
    'crtk': ('crtk', {}),
    'saw': ('saw', {'saw_front_back': True}),
    'omni_msgs': ('omni_msgs', {}),
    'geomagic': ('geomagic_control', {}),
    'km': ('omni_msgs', {}),
}
#: Extra parameters of the simulator and of the bridge per pair.
SIM_EXTRA = {'km': {'omni_msgs_units': 'm'}}
BRIDGE_EXTRA = {'km': {'pose_unit': 'km'}}


def sim_params(profile, extra):
    return {'profile': profile, 'script': 'hold', 'centre': CENTRE, 'rigid_hand': True, 'sensor_noise': False,
            'stall_probability': 0.0, 'rate': 100.0, 'autostart': False, 'presses': ['2@0.2+0.6'], **extra}


def run_pair(ros, ns, sim, bridge):
    """Start a simulator and a bridge in namespace ``ns``, start the script; return the status collector."""
    procs = [ros.run('pa10_teleop', 'omni_sim', namespace=f'/{ns}', parameters=sim),
             ros.run('pa10_teleop', 'omni_bridge', namespace=f'/{ns}', parameters=bridge)]
    status = ros.collect(f'/{ns}/{names.TELEOP_STATUS}', TeleopStatus, keep=50)
    status.wait_for_count(1, 60.0)
    ros.call(ros.client(Trigger, f'/{ns}/{names.OMNI_SIM_START}'), Trigger.Request(), 60.0, attempts=3)
    return status, procs


def test_every_input_profile_reads_the_same_device_and_its_buttons_and_millimetres_fault():
    with RosHarness() as ros:
        read = {}
        for ns, (profile, extra) in PAIRS.items():  # one pair at a time: the machine has two cores
            status, procs = run_pair(ros, ns, sim_params(profile, {**extra, **SIM_EXTRA.get(ns, {})}),
                                     {'input_profile': profile, **extra, **BRIDGE_EXTRA.get(ns, {})})
            m = status.wait_for_message(lambda m: m.samples_accepted > 50, 60.0, f'{ns}: samples accepted')
            p = np.array([m.device_position.x, m.device_position.y, m.device_position.z])
            assert np.linalg.norm(p - CENTRE) < 2e-4, (ns, p)  # the encoders' quantisation
            assert m.frame_errors == 0 and m.unit_errors == 0 and m.non_finite_samples == 0, (ns, m.last_rejection)
            read[ns] = p
            status.wait_for_message(lambda m: 'engage refused' in m.reason, 30.0, f'{ns}: the engage press')
            for proc in procs:
                proc.stop()
        for ns, p in read.items():
            assert np.linalg.norm(p - read['crtk']) < 1e-6, ns  # one device, one reading, < 1 µm
        status, _ = run_pair(ros, 'mm', sim_params('crtk', {'faults': ['millimetres@0.0']}), {'input_profile': 'crtk'})
        m = status.wait_for_message(lambda m: m.state == TeleopStatus.FAULT, 30.0, 'millimetres: FAULT')
        assert m.unit_errors > 0 and 'millimetres' in m.last_rejection and m.samples_accepted == 0
