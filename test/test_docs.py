"""The README and docs/ stay true: their parameter tables match the nodes' schemas, and CI runs the test command."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_parameter_tables_of_the_readme_and_docs_match_the_schemas():
    res = subprocess.run([sys.executable, '-P', str(ROOT / 'scripts' / 'update_readme.py'), '--check'],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr


def test_readme_shows_the_two_commands_and_ci_runs_the_test_command():
    readme = (ROOT / 'README.md').read_text(encoding='utf-8')
    assert 'make demo' in readme and 'make test' in readme
    assert 'make test' in (ROOT / '.ci' / 'run').read_text(encoding='utf-8')


def test_every_schema_in_the_code_is_documented():
    readme = (ROOT / 'README.md').read_text(encoding='utf-8')
    for module in ('pa10_driver.nodes.driver', 'pa10_kinematics.nodes.ik_service', 'pa10_kinematics.nodes.servo',
                   'pa10_dynamics.nodes.computed_torque', 'pa10_msgs_py.bag_record', 'pa10_msgs_py.bag_play',
                   'pa10_teleop.nodes.omni_sim'):
        assert f'<!-- params: {module} -->' in readme, module


def test_every_teleop_node_is_documented_in_docs_nodes():
    for node in ('omni_bridge', 'omni_sim', 'key_teleop'):
        doc = (ROOT / 'docs' / 'nodes' / f'{node}.md').read_text(encoding='utf-8')
        assert f'<!-- params: pa10_teleop.nodes.{node} -->' in doc, node
