"""The keyboard jog core: bindings, the repeat deadman, speed scale, focus reports."""

import pytest

from pa10_teleop.keyboard import Jog, JogParams, parse_keys


def test_a_held_key_moves_until_its_repeats_stop():
    j = Jog(JogParams())
    j.key_event('w', 0.0)
    assert j.command(0.5).twist[0] == pytest.approx(0.05)  # waiting for the terminal's first repeat
    assert j.command(0.61) is None  # never repeated: released
    j.key_event('w', 1.0)
    j.key_event('w', 1.4)
    j.key_event('w', 1.433)
    assert j.command(1.55) is not None
    assert j.command(1.6) is None  # 0.167 s without a repeat


def test_channels_speed_scale_frame_and_joint():
    j = Jog(JogParams())
    j.key_event(']', 0.0)
    j.key_event('t', 0.0)
    j.key_event('j', 0.1)
    c = j.command(0.1)
    assert c.frame == 'pa10_flange' and c.twist[5] == pytest.approx(0.3 * 1.1)
    j.key_event('3', 0.2)
    j.key_event('-', 0.3)
    c = j.command(0.3)
    assert (c.kind, c.joint, c.joint_velocity) == ('joint', 2, pytest.approx(-0.3 * 1.1))
    j.key_event('x', 0.4)
    assert j.command(0.4).psi_rate > 0
    for _ in range(100):
        j.key_event('[', 1.0)
    assert j.scale == pytest.approx(0.1)
    assert 'speed x0.10' in j.describe(1.0) and 'frame flange' in j.describe(1.0)


def test_focus_reports_and_escape_sequences_are_parsed():
    assert parse_keys('w\x1b[Ow\x1b[Ix\x1b[A') == ['w', 'FOCUS_OUT', 'w', 'FOCUS_IN', 'x']
