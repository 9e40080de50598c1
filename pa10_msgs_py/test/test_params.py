"""The parameter schema helper on a real in-process node: descriptors, ranges, read-only, choices."""

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from pa10_msgs_py.params import Param, declare, markdown_table, values

SCHEMA = (
    Param('rate', 500.0, 'publish rate', 'Hz', (1.0, 1000.0)),
    Param('count', 3, 'a count', '', (0, 10)),
    Param('mode', 'sim', 'backend', read_only=True, choices=('sim', 'arcnet')),
    Param('gains', [1.0, 2.0], 'per-joint gains', '1/s', (0.0, 100.0)),
    Param('flag', True, 'a switch'),
)


@pytest.fixture
def node():
    ctx = Context()
    rclpy.init(context=ctx)
    n = Node('params_test', context=ctx)
    yield n
    n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def test_declared_with_defaults_and_descriptors(node):
    declare(node, SCHEMA)
    assert values(node, SCHEMA) == {'rate': 500.0, 'count': 3, 'mode': 'sim', 'gains': [1.0, 2.0], 'flag': True}
    d = node.describe_parameter('rate')
    assert d.description == 'publish rate [Hz]'
    assert d.floating_point_range[0].to_value == 1000.0
    assert node.describe_parameter('mode').read_only


def test_out_of_range_read_only_and_bad_choice_are_refused(node):
    declare(node, SCHEMA)
    assert not node.set_parameters([Parameter('rate', value=5000.0)])[0].successful
    assert not node.set_parameters([Parameter('count', value=11)])[0].successful
    assert not node.set_parameters([Parameter('mode', value='arcnet')])[0].successful
    assert not node.set_parameters([Parameter('gains', value=[1.0, -1.0])])[0].successful
    assert node.set_parameters([Parameter('rate', value=250.0)])[0].successful
    assert values(node, SCHEMA)['rate'] == 250.0


def test_bad_override_fails_at_declaration(node):
    with pytest.raises(ValueError, match='not one of'):
        declare(node, SCHEMA, overrides={'mode': 'serial'})


def test_markdown_table_lists_every_parameter():
    table = markdown_table(SCHEMA)
    for p in SCHEMA:
        assert f'`{p.name}`' in table
    assert '(read-only)' in table
