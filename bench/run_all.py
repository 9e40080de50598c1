#!/usr/bin/env python3
"""Run every benchmark in sequence (``make bench``), each printing its own table, and summarise.

Benchmarks measure time, so run them on an otherwise idle machine; each compares against its peer
in the same run (pinocchio's numeric IK, rosbags' writer, the thesis's plain pseudo-inverse, the
thesis Lagrange model vs pinocchio, the sim vs the ARCNET emulator). Options after ``--`` go to
every benchmark; ``--only ik,bag`` selects some.
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
ORDER = ('ik', 'dynamics', 'servo', 'driver', 'arcnet', 'bag')


def main() -> int:
    """Run the selected benchmarks; exit non-zero if one failed."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--only', default='', help='comma-separated subset of: ' + ', '.join(ORDER))
    args = ap.parse_args()
    chosen = [n for n in ORDER if not args.only or n in args.only.split(',')]
    results = []
    for name in chosen:
        script = HERE / f'bench_{name}.py'
        print(f'\n===== bench_{name} =====', flush=True)
        t0 = time.monotonic()
        code = subprocess.call([sys.executable, str(script)])
        results.append((name, code, time.monotonic() - t0))
    print('\nbenchmark  exit  wall [s]')
    for name, code, wall in results:
        print(f'{name:<10} {code:>4}  {wall:8.1f}')
    return 0 if all(code == 0 for _, code, _ in results) else 1


if __name__ == '__main__':
    sys.exit(main())
