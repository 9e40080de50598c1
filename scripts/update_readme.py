#!/usr/bin/env python3
"""Regenerate the parameter tables in README.md from the nodes' schema tables.

A block ``<!-- params: some.module -->`` ... ``<!-- /params -->`` in README.md is replaced by
``pa10_msgs_py.params.markdown_table(some.module.SCHEMA)``. ``--check`` exits 1 when the README is
out of date (the test suite runs it, so the documented parameters cannot drift from the code).
"""

from __future__ import annotations

import argparse
import importlib
import pathlib
import re
import sys

from pa10_msgs_py.params import markdown_table

README = pathlib.Path(__file__).resolve().parent.parent / 'README.md'
BLOCK = re.compile(r'(<!-- params: (?P<mod>[\w.]+) -->\n)(?P<body>.*?)(<!-- /params -->)', re.S)


def render(text: str) -> str:
    """Return ``text`` with every parameter block regenerated."""
    def repl(m: re.Match) -> str:
        module = importlib.import_module(m.group('mod'))
        return m.group(1) + markdown_table(module.SCHEMA) + '\n' + m.group(4)

    return BLOCK.sub(repl, text)


def main() -> int:
    """Rewrite README.md, or check it with ``--check``."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--check', action='store_true', help='exit 1 if README.md is out of date')
    args = parser.parse_args()
    old = README.read_text(encoding='utf-8')
    new = render(old)
    if args.check:
        if new != old:
            print('README.md parameter tables are out of date: run scripts/with_env.sh python scripts/update_readme.py')
            return 1
        return 0
    README.write_text(new, encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
