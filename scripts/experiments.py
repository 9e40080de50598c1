#!/usr/bin/env python3
"""Run the thesis experiments (``make experiments``): E1 (IK and simulated arm), E3, E4.

Each script writes JSON/CSV under ``out/experiments/<id>/``, PNG plots into ``docs/figures/`` and
prints its own table (thesis_experiments.md says what each measures). ``--only e1_ik,e4_dynamics``
selects some. Takes several minutes: E3 alone is 32 runs of 10 s through the real driver node.
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent / 'experiments'
ORDER = ('e1_ik', 'e1_sim', 'e3_servo', 'e4_dynamics')


def main() -> int:
    """Run the selected experiments; exit non-zero if one failed."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--only', default='', help='comma-separated subset of: ' + ', '.join(ORDER))
    args = ap.parse_args()
    chosen = [n for n in ORDER if not args.only or n in args.only.split(',')]
    results = []
    for name in chosen:
        print(f'\n===== {name} =====', flush=True)
        t0 = time.monotonic()
        code = subprocess.call([sys.executable, str(HERE / f'{name}.py')])
        results.append((name, code, time.monotonic() - t0))
    print('\nexperiment   exit  wall [s]')
    for name, code, wall in results:
        print(f'{name:<12} {code:>4}  {wall:8.1f}')
    return 0 if all(code == 0 for _, code, _ in results) else 1


if __name__ == '__main__':
    sys.exit(main())
