"""The experiment runner's pieces against hand-computed cases (no ROS): metrics, checks, report, options."""

import json
import math
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / 'scripts'))

from experiments import figures, metrics, report  # noqa: E402
from experiments.e1 import Params as E1Params  # noqa: E402
from experiments.result import Check, Figure, Result, Table  # noqa: E402
from experiments.runner import parse_override  # noqa: E402

from pa10_kinematics.paths import WORKSPACE_CENTRE, circle_yz  # noqa: E402


def test_distance_to_a_line_is_the_perpendicular_distance():
    p = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0], [5.0, -3.0, 4.0]])
    d = metrics.distance_to_line(p, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(d, [0.0, 2.0, 5.0])  # hand: |(y, z)|


def test_distance_to_the_circle_combines_the_radial_and_the_axial_error():
    centre, r = np.array([0.6, 0.0, 0.6]), 0.2
    p = np.array([[0.6, 0.2, 0.6],          # on the circle
                  [0.6, 0.0, 0.6 + 0.23],   # 30 mm outside, in the plane
                  [0.63, 0.0, 0.6 - 0.24]])  # 40 mm outside and 30 mm off the plane: 50 mm
    d = metrics.distance_to_circle(p, centre, r, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(d, [0.0, 0.03, 0.05], atol=1e-12)


def test_the_sampled_experiment_circle_lies_on_its_circle():
    _, T = circle_yz(WORKSPACE_CENTRE, 0.2, 10.0, 0.01)
    assert len(T) == 1001
    d = metrics.distance_to_circle(T[:, :3, 3], WORKSPACE_CENTRE, 0.2, [1.0, 0.0, 0.0])
    assert d.max() < 1e-12
    np.testing.assert_allclose(T[0, :3, 3], [0.6, 0.2, 0.6])
    assert T[25, 2, 3] > 0.6  # counter-clockwise seen from +x: z rises first


def test_rotation_angle_of_a_known_rotation():
    a = 0.3
    Rz = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(metrics.rotation_angle(np.stack([np.eye(3), Rz]), np.eye(3)), [0.0, a])


def test_zyz_angles_reproduce_the_rotation():
    rng = np.random.default_rng(3)
    for phi, theta, psi in rng.uniform([-3, 0.1, -3], [3, 3.0, 3], size=(20, 3)):
        def rz(x):
            return np.array([[math.cos(x), -math.sin(x), 0], [math.sin(x), math.cos(x), 0], [0, 0, 1]])

        ry = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
        np.testing.assert_allclose(metrics.zyz_angles(rz(phi) @ ry @ rz(psi))[0], [phi, theta, psi], atol=1e-9)


def test_time_lag_finds_the_delay_of_a_shifted_signal():
    t = np.linspace(0.0, 2.0, 401)
    ref = np.column_stack([np.sin(3 * t), np.cos(3 * t)])
    late = np.column_stack([np.interp(t - 0.04, t, ref[:, 0]), np.interp(t - 0.04, t, ref[:, 1])])
    lag, err = metrics.time_lag(t, late, t, ref, np.arange(0.0, 0.1, 0.002))
    assert lag == pytest.approx(0.04, abs=1e-9)
    assert err < 1e-9


def test_rms_peak_and_quantiles():
    assert metrics.rms([3.0, 4.0]) == pytest.approx(math.sqrt(12.5))
    assert metrics.peak([-5.0, 2.0]) == 5.0
    q = metrics.quantiles(np.arange(101.0))
    assert (q['median'], q['max']) == (50.0, 100.0)
    assert math.isnan(metrics.quantiles([])['median'])


def test_a_check_passes_only_on_a_finite_value_within_its_target():
    assert Check('a', 0.9, 1.0).ok and not Check('a', 1.1, 1.0).ok
    assert Check('b', 5.0, 3.0, at_most=False).ok
    assert not Check('c', float('nan'), 1.0).ok
    assert not Result('x', 'X').ok  # no checks: nothing was shown


def test_overrides_are_typed_as_the_parameters():
    assert parse_override(E1Params, 'arm_angles_deg=0,45') == ('arm_angles_deg', (0.0, 45.0))
    assert parse_override(E1Params, 'period=20') == ('period', 20.0)
    with pytest.raises(ValueError, match='arm_angles_deg'):
        parse_override(E1Params, 'no_such=1')


def test_the_report_is_self_contained_and_says_what_failed(tmp_path):
    fig, axes = figures.new()
    axes[0][0].plot([0, 1], [0, 1])
    axes[0][0].set_xlabel('t [s]')
    figures.save(fig, tmp_path / 'f.png')
    good = Result('e1', 'E1: x', 'ran', {'a': 1}, [Check('path', 0.4, 1.0, 'mm')],
                  [Table('t', ('c1', 'c2'), [(1, 2.5)])], [Figure('f.png', 'a figure')])
    bad = Result('e3', 'E3: y', 'ran', {}, [Check('drift', 2.0, 1.0, 'mm')])
    paths = report.write_report(tmp_path, [good, bad], 'T', {'arm': 'sim'})
    page = paths['html'].read_text()
    assert 'data:image/png;base64,' in page and 'src="f.png"' not in page  # the image is embedded
    assert 'FAIL' in page and 'some targets were missed' in page
    md = paths['markdown'].read_text()
    assert '![a figure](f.png)' in md and '**FAIL**' in md
    summary = json.loads(paths['json'].read_text())
    assert summary['ok'] is False
    assert [e['ok'] for e in summary['experiments']] == [True, False]
