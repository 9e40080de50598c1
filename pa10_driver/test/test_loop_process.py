"""The servo loop in its own process: requests, refusals, status, snapshots, and either side dying."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from pa10_driver.backend import BackendError
from pa10_driver.controller import CommandRefused, ControllerConfig, Mode
from pa10_driver.loop_process import LoopProcess, LoopSpec, build_loop
from pa10_kinematics import load_model

MODEL = load_model()
WAIT = 30.0


def spec(**overrides) -> LoopSpec:
    values = dict(backend='sim', model_preset='pa10_7c', params={'initial_positions': list(MODEL.ready_pose)},
                  controller=ControllerConfig(), enabled=True, period=0.002, notify_period=0.002)
    values.update(overrides)
    return LoopSpec(**values)


def wait_until(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.005)  # polling a condition, bounded by the deadline
    raise AssertionError(f'timed out waiting for {what}')


@pytest.fixture
def loop():
    lp = LoopProcess(spec())
    lp.start()
    yield lp
    lp.stop()


def test_build_loop_matches_the_spec():
    sl = build_loop(spec(enabled=False, notify_period=0.01))
    assert sl.backend_name == 'sim' and sl.notify_period == 0.01
    assert not sl.controller.enabled


def test_snapshots_stream_and_commands_move_the_arm(loop):
    seen = threading.Event()
    loop.on_snapshot = seen.set
    assert seen.wait(WAIT)
    first = loop.snapshot
    assert first.cycle > 0 and first.state.position.shape == (7,)
    assert loop.call('request_mode', int(Mode.VELOCITY)) == Mode.VELOCITY
    q0 = loop.snapshot.state.position.copy()

    def moved():
        loop.call('command_velocity', np.array([6]), np.array([0.5]), time.monotonic(), reply=False)
        return loop.snapshot.state.position[6] - q0[6] > 0.02

    wait_until(moved, WAIT, 'W2 to move under the velocity stream')
    status = loop.status()
    assert status.process and status.controller.mode == Mode.VELOCITY
    assert status.controller.counters.commands_accepted > 0
    assert status.stats.cycles > 10 and status.stats.period_target == 0.002


def test_refusals_answer_the_caller_or_reach_on_refused(loop):
    with pytest.raises(CommandRefused, match='unknown mode'):
        loop.call('request_mode', 42)
    with pytest.raises(CommandRefused, match='no controller method'):
        loop.call('_switch', Mode.HOLD)
    refused: list[str] = []
    got = threading.Event()
    loop.on_refused = lambda reason: (refused.append(reason), got.set())
    # HOLD mode: a velocity command is the wrong mode, refused without a reply
    loop.call('command_velocity', np.array([0]), np.array([0.1]), time.monotonic(), reply=False)
    assert got.wait(WAIT)
    assert 'refused in mode HOLD' in refused[0]
    wait_until(lambda: loop.status().controller.counters.commands_wrong_mode == 1, WAIT, 'the wrong-mode count')
    # a malformed request reaches on_refused too, and the loop keeps running
    got.clear()
    loop.call('command_velocity', 'not', 'arrays', reply=False)
    assert got.wait(WAIT)
    assert loop.running and loop.call('request_mode', int(Mode.HOLD)) == Mode.HOLD


def test_estop_latches_in_the_process(loop):
    loop.call('estop')
    status = loop.status()
    assert status.controller.estop_latched and not status.controller.enabled
    with pytest.raises(CommandRefused, match='e-stop latched'):
        loop.call('enable')
    wait_until(lambda: loop.snapshot.state.brake_on.all(), WAIT, 'brakes on after the e-stop')
    loop.call('reset')
    loop.call('enable')
    assert loop.status().controller.enabled


def test_live_settings_reach_the_controller(loop):
    loop.call('configure', command_timeout=0.3)
    assert loop.status().controller.config.command_timeout == 0.3
    with pytest.raises(CommandRefused, match='unknown controller settings'):
        loop.call('configure', nonsense=1.0)


def test_a_backend_that_cannot_open_is_a_backend_error():
    lp = LoopProcess(spec(backend='nonsense'))
    with pytest.raises(BackendError, match='unknown backend'):
        lp.start()
    assert not lp.running


def kill_and_wait(signals: tuple[int, ...]) -> LoopProcess:
    """Start a loop process, send it ``signals``, return it once the node side has seen it gone."""
    lp = LoopProcess(spec())
    lp.start()
    gone: list[str] = []
    lp.on_gone = gone.append
    for sig in signals:
        os.kill(lp.pid, sig)
    wait_until(lambda: gone, WAIT, 'the node to notice')
    return lp


def test_a_dead_loop_process_is_a_latched_fault():
    lp = kill_and_wait((signal.SIGKILL,))
    status = lp.status()
    assert status.controller.fault_latched and not status.controller.enabled
    assert 'exited' in status.controller.fault_message
    with pytest.raises(CommandRefused, match='gone'):
        lp.call('enable')
    lp.stop()


def test_sigint_to_the_process_group_leaves_the_loop_running(loop):
    os.kill(loop.pid, signal.SIGINT)  # what Ctrl-C in a terminal sends to every process of the group
    c0 = loop.snapshot.cycle
    wait_until(lambda: loop.snapshot.cycle > c0 + 50, WAIT, 'cycles after SIGINT')
    assert loop.running


def test_the_loop_process_stops_when_the_node_dies():
    # a node process that starts a loop and is then killed: the loop process must exit by itself
    code = ('import time; from pa10_driver.controller import ControllerConfig; '
            'from pa10_driver.loop_process import LoopProcess, LoopSpec; '
            "lp = LoopProcess(LoopSpec('sim', 'pa10_7c', {}, ControllerConfig(), True, 0.002, 0.002)); "
            'lp.start(); print(lp.pid, flush=True); time.sleep(600)')
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    node = subprocess.Popen([sys.executable, '-P', '-c', code], stdout=subprocess.PIPE, text=True, env=env)
    try:
        child = int(node.stdout.readline())
        node.kill()
        node.wait(WAIT)

        def child_gone():
            try:
                with open(f'/proc/{child}/stat', encoding='ascii') as f:
                    return f.read().rsplit(')', 1)[1].split()[0] in ('Z', 'X')  # exited, not yet reaped
            except FileNotFoundError:
                return True

        wait_until(child_gone, WAIT, 'the loop process to exit after its node died')
    finally:
        node.kill()


def test_the_snapshot_datagram_round_trips_every_field():
    from pa10_driver.backend import ArmState, AxisCommand
    from pa10_driver.loop_process import decode_snapshot, encode_snapshot
    from pa10_driver.servo_loop import LoopSnapshot

    rng = np.random.default_rng(3)
    state = ArmState(position=rng.normal(size=7), velocity=rng.normal(size=7), effort=rng.normal(size=7),
                     stamp=12.5, powered=rng.random(7) > 0.5, brake_on=rng.random(7) > 0.5,
                     alarm_codes=rng.integers(0, 0xFFFF, 7), comm_alarm_code=0x1234, at_limit=rng.random(7) > 0.5,
                     fault='3 replies missed: ε', missed=True)
    command = AxisCommand(mode=rng.integers(0, 2, 7), value=rng.normal(size=7), servo_on=rng.random(7) > 0.5,
                          brake_on=rng.random(7) > 0.5)
    snap = LoopSnapshot(state, command, 123456, 1_700_000_000_123_456_789)
    back = decode_snapshot(encode_snapshot(snap))
    assert (back.cycle, back.wall_time_ns) == (snap.cycle, snap.wall_time_ns)
    for name in ('position', 'velocity', 'effort', 'powered', 'brake_on', 'alarm_codes', 'at_limit'):
        np.testing.assert_array_equal(getattr(back.state, name), getattr(state, name), err_msg=name)
    assert (back.state.stamp, back.state.comm_alarm_code, back.state.fault, back.state.missed) == \
        (12.5, 0x1234, state.fault, True)
    for name in ('mode', 'value', 'servo_on', 'brake_on'):
        np.testing.assert_array_equal(getattr(back.command, name), getattr(command, name), err_msg=name)


def test_a_failing_snapshot_handler_is_counted_and_reported_not_fatal(loop):
    def broken() -> None:
        raise RuntimeError('publisher gone')

    loop.on_snapshot = broken
    wait_until(lambda: loop.event_errors > 10, WAIT, 'handler errors')
    status = loop.status()
    assert 'publisher gone' in status.error and not status.controller.fault_latched
    loop.on_snapshot = None
    c0 = loop.snapshot.cycle
    wait_until(lambda: loop.snapshot.cycle > c0 + 10, WAIT, 'snapshots after the errors')


def test_an_unknown_method_without_reply_reaches_on_refused(loop):
    refused: list[str] = []
    got = threading.Event()
    loop.on_refused = lambda reason: (refused.append(reason), got.set())
    loop.call('no_such_method', reply=False)
    assert got.wait(WAIT)
    assert 'no controller method' in refused[0]


def test_sigterm_stops_the_loop_process_in_order():
    # a second SIGTERM (a cgroup kill plus the parent-death signal) must not cut the stop short
    lp = kill_and_wait((signal.SIGTERM, signal.SIGTERM))
    assert lp._proc.returncode == 0  # serve() returned after loop.stop(), not cut short by the signal
    lp.stop()


def test_a_long_prepared_trajectory_is_taken_and_followed(loop):
    from pa10_driver.controller import prepare_trajectory

    # 20 000 points: prepared on this side; the loop process only swaps the arrays in
    n = 20000
    times = np.linspace(0.01, 200.0, n)
    pts = MODEL.ready_pose[None, :] + 0.1 * np.sin(np.linspace(0, 20, n))[:, None]
    tr = prepare_trajectory(np.arange(7), times, pts, None, MODEL.q_min, MODEL.q_max,
                            np.asarray(MODEL.velocity_limits), 0.05)
    loop.call('request_mode', int(Mode.TRAJECTORY))
    q0 = loop.snapshot.state.position.copy()
    loop.call('command_prepared_trajectory', tr)
    status = loop.status()
    assert status.controller.trajectory_active and status.controller.counters.commands_accepted == 1
    # it is followed: every joint moves the same way as the first points do (sin rises from 0)
    wait_until(lambda: np.all(loop.snapshot.state.position - q0 > 1e-3), WAIT, 'the arm to follow the trajectory')
    assert loop.status().controller.trajectory_active


def test_an_unsendable_request_is_refused_and_the_channel_stays_usable(loop):
    with pytest.raises(CommandRefused, match='not sendable'):
        loop.call('configure', command_timeout=threading.Lock())
    with pytest.raises(CommandRefused, match='not sendable'):
        loop.call('refuse', threading.Lock(), reply=False)
    loop.call('configure', command_timeout=0.2)
    assert loop.status().controller.config.command_timeout == 0.2
