#!/usr/bin/env python3
"""Run scripts one after another and summarise their exit codes (``make bench``, ``make experiments``).

Usage: ``run_sequence.py bench ik dynamics`` runs ``bench/bench_ik.py`` then ``bench/bench_dynamics.py``;
``run_sequence.py experiments e1_ik e4_dynamics`` runs ``scripts/experiments/e1_ik.py`` and so on.
Benchmarks measure time, so run them on an otherwise idle machine; each compares against its peer
in the same run. Experiments write JSON/CSV under ``out/experiments/`` and plots to ``docs/figures/``.
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
#: Where each kind of script lives and how its files are named.
KINDS = {
    'bench': (ROOT / 'bench', 'bench_{}.py'),
    'experiments': (ROOT / 'scripts' / 'experiments', '{}.py'),
}


def main() -> int:
    """Run the named scripts of one kind; exit non-zero if one failed."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('kind', choices=sorted(KINDS))
    ap.add_argument('names', nargs='+', help='scripts to run, in order')
    args = ap.parse_args()
    folder, pattern = KINDS[args.kind]
    results = []
    for name in args.names:
        script = folder / pattern.format(name)
        if not script.is_file():
            print(f'no such script: {script}', file=sys.stderr)
            return 2
        print(f'\n===== {script.name} =====', flush=True)
        t0 = time.monotonic()
        code = subprocess.call([sys.executable, '-P', str(script)])
        results.append((name, code, time.monotonic() - t0))
    print(f'\n{"script":<14} exit  wall [s]')
    for name, code, wall in results:
        print(f'{name:<14} {code:>4}  {wall:8.1f}')
    return 0 if all(code == 0 for _, code, _ in results) else 1


if __name__ == '__main__':
    sys.exit(main())
