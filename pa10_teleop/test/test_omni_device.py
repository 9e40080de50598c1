"""The simulated device: coupling, force path, sensors."""

import math

import numpy as np
import pytest

from pa10_teleop.omni_device import DeviceParams, OmniDevice
from pa10_teleop.scripted import make_script

I3 = np.eye(3)


def run(dev, target, seconds, force=None):
    n = int(round(seconds / dev.dt))
    r = None
    for i in range(n):
        if force is not None:
            dev.command_force(force, i * dev.dt)
        r = dev.step(i * dev.dt, target, I3)
    return r


def test_commanded_force_pushes_the_stylus_by_force_over_hand_stiffness():
    dev = OmniDevice(DeviceParams(gimbal_noise=0.0, gimbal_walk=0.0), np.zeros(3), I3)
    r = run(dev, np.zeros(3), 2.0, force=np.array([0.0, 0.0, 1.5]))
    assert r.position[2] == pytest.approx(1.5 / 300.0, abs=1e-4)  # 5 mm up
    assert abs(r.position[0]) < 1e-4


def test_force_is_capped_and_flagged():
    dev = OmniDevice(DeviceParams(), np.zeros(3), I3)
    dev.command_force(np.array([5.0, 0.0, 0.0]), 0.0)
    r = dev.step(0.0, np.zeros(3), I3)
    assert r.exceeded_max_force and np.linalg.norm(r.force) == pytest.approx(3.3)


def test_thermal_guard_switches_off_a_sustained_force_and_recovers():
    dev = OmniDevice(DeviceParams(rigid_hand=True), np.zeros(3), I3)
    r = run(dev, np.zeros(3), 11.5, force=np.array([1.0, 0.0, 0.0]))
    assert r.warm_motors and np.all(r.force == 0)
    r = run(dev, np.zeros(3), 7.0, force=np.zeros(3))
    assert not r.warm_motors


def test_rigid_hand_follows_the_script_and_encoders_are_quantised():
    dev = OmniDevice(DeviceParams(rigid_hand=True), np.zeros(3), I3)
    s = make_script('pa10_circle')
    errs = []
    for i in range(2000):
        t = i * 1e-3
        r = dev.step(t, s.position(t), I3)
        errs.append(np.linalg.norm(r.position - s.position(t)))
    assert 0 < max(errs) < 1e-4  # quantisation: tens of micrometres, not zero


def test_encoders_zero_sticks_the_position_while_the_gimbal_moves():
    dev = OmniDevice(DeviceParams(), np.zeros(3), I3)
    dev.encoders_zero = True
    a = dev.step(0.0, np.array([0.0, 0.02, 0.0]), I3).position
    b = run(dev, np.array([0.0, -0.02, 0.01]), 0.5).position
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_driver_velocity_lags_the_model_velocity():
    dev = OmniDevice(DeviceParams(rigid_hand=True, velocity_noise=0.0), np.zeros(3), I3, driver_velocity=True)
    vs, vd = [], []
    for i in range(3000):
        t = i * 1e-3
        r = dev.step(t, np.array([0.0, 0.02 * math.sin(2 * math.pi * t), 0.0]), I3)
        vs.append(r.velocity[1])
        vd.append(r.driver_velocity[1])
    vs, vd = np.array(vs[1000:]), np.array(vd[1000:])
    lags = [np.mean((vd[k:] - vs[:len(vs) - k]) ** 2) for k in range(40)]
    assert 10 <= int(np.argmin(lags)) <= 25  # about 16 ms of group delay
