"""Scripted operator motions of the simulated Omni."""

import math

import numpy as np
import pytest

from pa10_teleop.scripted import CircleScript, make_script


def test_pa10_circle_starts_at_plus_y_and_turns_counter_clockwise_from_plus_x():
    c = CircleScript()
    np.testing.assert_allclose(c.position(0.0), [0, 0.05, 0], atol=1e-15)
    # A quarter turn later the stylus is at +z: counter-clockwise seen from +x (y → z).
    np.testing.assert_allclose(c.position(2.5), [0, 0, 0.05], atol=1e-15)
    for t in np.linspace(0, 10, 101):
        assert math.isclose(np.linalg.norm(c.position(t)), 0.05, abs_tol=1e-15)


def test_unknown_script_is_refused():
    with pytest.raises(ValueError, match='known'):
        make_script('zigzag')
