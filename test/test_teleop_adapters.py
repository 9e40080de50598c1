"""Every input profile: the simulator imitates a driver family, the bridge reads it through its adapter.

One run: a simulator and a bridge per family, each pair in a namespace of its own (their topics
differ by family anyway), no PA10. The device holds one pose with ideal sensors, so every adapter
must read the same position; an engage press through the family's button topic must reach the
bridge (which refuses it: there is no robot); the omni_msgs ``units: m`` trap must be refused.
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
}


def sim_params(profile, extra):
    return {'profile': profile, 'script': 'hold', 'centre': CENTRE, 'rigid_hand': True, 'sensor_noise': False,
            'stall_probability': 0.0, 'rate': 100.0, 'autostart': False, 'presses': ['2@0.2+0.6'], **extra}


def test_every_input_profile_reads_the_same_device_its_buttons_and_refuses_the_km_trap():
    with RosHarness() as ros:
        status = {}
        for ns, (profile, extra) in PAIRS.items():
            ros.run('pa10_teleop', 'omni_sim', namespace=f'/{ns}', parameters=sim_params(profile, extra))
            ros.run('pa10_teleop', 'omni_bridge', namespace=f'/{ns}',
                    parameters={'input_profile': profile, **extra})
            status[ns] = ros.collect(f'/{ns}/{names.TELEOP_STATUS}', TeleopStatus, keep=50)
        ros.run('pa10_teleop', 'omni_sim', namespace='/km',
                parameters=sim_params('omni_msgs', {'omni_msgs_units': 'm'}))
        ros.run('pa10_teleop', 'omni_bridge', namespace='/km', parameters={'input_profile': 'omni_msgs'})
        km = ros.collect(f'/km/{names.TELEOP_STATUS}', TeleopStatus, keep=50)
        for ns in (*PAIRS, 'km'):
            ros.call(ros.client(Trigger, f'/{ns}/{names.OMNI_SIM_START}'), Trigger.Request(), 60.0)
        read = {}
        for ns, st in status.items():
            m = st.wait_for_message(lambda m: m.samples_accepted > 50, 60.0, f'{ns}: samples accepted')
            p = np.array([m.device_position.x, m.device_position.y, m.device_position.z])
            assert np.linalg.norm(p - CENTRE) < 2e-4, (ns, p)  # the encoders' quantisation
            assert m.frame_errors == 0 and m.unit_errors == 0 and m.non_finite_samples == 0, (ns, m.last_rejection)
            read[ns] = p
            st.wait_for_message(lambda m: 'engage refused' in m.reason, 30.0, f'{ns}: the engage press')
        for ns, p in read.items():
            assert np.linalg.norm(p - read['crtk']) < 1e-6, ns  # one device, one reading, < 1 µm
        m = km.wait_for_message(lambda m: m.state == TeleopStatus.FAULT, 30.0, 'km trap: FAULT')
        assert m.unit_errors > 0 and 'millimetres' in m.last_rejection
