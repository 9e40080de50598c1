"""The experiment runner: any of E1-E4 with its parameters overridden, on the simulated arm or a real one.

Usage (inside the environment, e.g. ``scripts/with_env.sh scripts/experiment ...``)::

    scripts/experiment list
    scripts/experiment run e1 e3 [--short] [--set arm_angles_deg=0,30] [--out report/e1]
    scripts/experiment run e3 --attach 42 --real-arm --speed-scale 0.25

On the simulated arm (the default) the runner starts the nodes each experiment needs, records the
session as a bag, runs the experiments in order and writes a report folder (``index.html``,
``report.md``, ``summary.json``, the figures, the bag). With ``--attach DOMAIN`` it joins nodes that
already run on that ROS domain -- on a lab machine, the driver on the ``arcnet`` backend and the
other nodes started as usual -- and starts nothing; moving a real arm needs ``--real-arm`` as well,
and runs at ``--speed-scale`` (default 0.25 of the thesis's speeds) unless told otherwise. The exit
status is 0 only when every experiment met every target.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import pathlib
import platform
import sys
import time
import typing
from collections.abc import Iterator, Sequence

from rich.console import Console
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from experiments import EXPERIMENTS, graph, load, report
from experiments.result import Result, fmt
from experiments.suite import ALL_NODES, Suite

#: Where progress and the summary go (stderr would interleave with the nodes' logs the same way).
CONSOLE = Console()

#: Speed of a first run on a real arm, as a fraction of the thesis's.
REAL_ARM_SPEED_SCALE = 0.25


def parse_override(params_type: type, text: str) -> tuple[str, object]:
    """``'name=value'`` → ``(name, value)`` typed as the ``Params`` field (tuples from comma lists).

    Raises:
        ValueError: no such field, or a value of the wrong kind.
    """
    name, sep, raw = text.partition('=')
    hints = typing.get_type_hints(params_type)
    if not sep or name not in hints:
        known = ', '.join(f.name for f in dataclasses.fields(params_type))
        raise ValueError(f'--set {text!r}: expected name=value with name one of: {known}')
    kind = hints[name]
    if typing.get_origin(kind) is tuple:
        item = typing.get_args(kind)[0]
        return name, tuple(item(v) for v in raw.split(',') if v.strip())
    if kind is bool:
        if raw.lower() not in ('true', 'false', '1', '0'):
            raise ValueError(f'--set {name}: expected true or false, got {raw!r}')
        return name, raw.lower() in ('true', '1')
    return name, kind(raw)


def experiment_params(module, short: bool, overrides: Sequence[str], speed_scale: float):
    """The parameters of one experiment: defaults (or ``SHORT``), overrides, then the speed scale."""
    params = module.SHORT if short else module.Params()
    for text in overrides:
        name, value = parse_override(type(params), text)
        params = dataclasses.replace(params, **{name: value})
    return module.slowed(params, speed_scale) if speed_scale != 1.0 else params


def nodes_for(modules: Sequence) -> list[tuple[str, str, dict]]:
    """The driver and every node the experiments need, each once, in :data:`ALL_NODES` order."""
    wanted = {('pa10_driver', 'driver')} | {tuple(n[:2]) for m in modules for n in m.NODES}
    extra = [n for m in modules for n in m.NODES if tuple(n[:2]) not in {tuple(a[:2]) for a in ALL_NODES}]
    return [n for n in ALL_NODES if tuple(n[:2]) in wanted] + list({tuple(n[:2]): n for n in extra}.values())


@contextlib.contextmanager
def session(args: argparse.Namespace, modules: Sequence, out: pathlib.Path) -> Iterator[Suite]:
    """The suite the run drives: attached to a domain, or started here on the simulated arm."""
    if args.attach is not None:
        with Suite.attach(args.attach) as suite:
            yield suite
    else:
        with Suite.simulated_session(nodes_for(modules), bag=None if args.no_bag else out / 'bag') as suite:
            yield suite


def run_all(suite: Suite, keys: Sequence[str], params: dict, out: pathlib.Path) -> list[Result]:
    """Run the experiments ``keys`` in order on ``suite``, a progress bar each; each result carries its
    wall time."""
    results = []
    columns = (TextColumn('{task.description:<48}'), BarColumn(), TaskProgressColumn(), TimeElapsedColumn())
    with Progress(*columns, console=CONSOLE) as bars:
        for key in keys:
            module = load(key)
            task = bars.add_task(module.TITLE.split(':')[0], total=1.0)
            suite.progress = lambda f, text, task=task, key=key: bars.update(
                task, completed=min(max(f, 0.0), 1.0), description=f'{key.upper()}: {text}')
            t0 = time.monotonic()
            result = module.run(suite, params[key], out)
            result.seconds = time.monotonic() - t0
            verdict = 'met its targets' if result.ok else 'MISSED a target'
            bars.update(task, completed=1.0, description=f'{key.upper()}: {verdict} ({result.seconds:.0f} s)')
            results.append(result)
    return results


def print_summary(results: Sequence[Result]) -> None:
    """The summary table: every check, measured against its target."""
    table = Table(title='Summary', show_lines=False)
    for column in ('experiment', 'check', 'measured', 'target', 'result'):
        table.add_column(column, justify='left' if column in ('experiment', 'check') else 'right')
    for key, c in report.check_rows(results):
        table.add_row(key, c.name, f'{fmt(c.value)} {c.unit}', f'{"≤" if c.at_most else "≥"} {fmt(c.target)} {c.unit}',
                      '[green]pass[/green]' if c.ok else '[bold red]FAIL[/bold red]')
    CONSOLE.print(table)


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring)."""
    ap = argparse.ArgumentParser(prog='experiment', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog='\n\n'.join(__doc__.split('\n\n')[1:]))
    sub = ap.add_subparsers(dest='command', required=True)
    sub.add_parser('list', help='the experiments and their parameters')
    r = sub.add_parser('run', help='run experiments and write a report')
    r.add_argument('keys', nargs='+', choices=sorted(EXPERIMENTS), help='experiments to run, in order')
    r.add_argument('--short', action='store_true', help='the short versions (as make demo runs them)')
    r.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override a parameter of every named experiment that has it (repeatable)')
    r.add_argument('--out', type=pathlib.Path, default=None, help='report folder (default report/<time>)')
    r.add_argument('--attach', type=int, default=None, metavar='DOMAIN',
                   help='join the nodes running on this ROS domain instead of starting the simulated arm')
    r.add_argument('--real-arm', action='store_true', help='confirm that --attach drives a real arm and '
                   'that its workspace is clear and its hardware e-stop is at hand')
    r.add_argument('--speed-scale', type=float, default=None,
                   help=f'fraction of the thesis speeds (default 1 simulated, {REAL_ARM_SPEED_SCALE} real)')
    r.add_argument('--no-bag', action='store_true', help='do not record the session')
    args = ap.parse_args(argv)
    if args.command == 'list':
        for key in EXPERIMENTS:
            m = load(key)
            print(f'{key}: {m.TITLE}')
            for f in dataclasses.fields(m.Params):
                print(f'    {f.name} = {f.default!r}')
        return 0
    if args.attach is not None and not args.real_arm:
        ap.error('--attach drives whatever arm runs on that domain: add --real-arm to confirm')
    scale = args.speed_scale if args.speed_scale is not None else (REAL_ARM_SPEED_SCALE if args.attach else 1.0)
    modules = [load(k) for k in args.keys]
    try:
        params = {k: experiment_params(m, args.short, [s for s in args.set if _has(m, s)], scale)
                  for k, m in zip(args.keys, modules)}
    except ValueError as exc:
        ap.error(str(exc))
    out = args.out or pathlib.Path('report') / time.strftime('%Y%m%d_%H%M%S')
    out.mkdir(parents=True, exist_ok=True)
    with session(args, modules, out) as suite:
        results = run_all(suite, args.keys, params, out)
        graph.draw(graph.capture(suite.ros.node), out / 'node_graph.png')
    report.write_report(out, results, 'PA10-7C suite: thesis experiments', _meta(args, scale), 'node_graph.png')
    print_summary(results)
    CONSOLE.print(f'report: {out / "index.html"}')
    return 0 if all(r.ok for r in results) else 1


def _has(module, override: str) -> bool:
    return override.partition('=')[0] in {f.name for f in dataclasses.fields(module.Params)}


def _meta(args: argparse.Namespace, scale: float) -> dict[str, str]:
    arm = f'real arm on ROS domain {args.attach}' if args.attach is not None else 'simulated arm (driver sim backend)'
    return {'arm': arm, 'speed scale': f'{scale:g}', 'machine': f'{platform.node()} ({os.cpu_count()} cores, '
            f'{platform.machine()}, Python {platform.python_version()})'}


if __name__ == '__main__':
    sys.exit(main())
