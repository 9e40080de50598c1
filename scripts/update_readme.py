#!/usr/bin/env python3
"""Regenerate the parameter tables in README.md and docs/**/*.md from the nodes' schema tables.

A block ``<!-- params: some.module -->`` ... ``<!-- /params -->`` in README.md or in a Markdown file
under docs/ is replaced by ``pa10_msgs_py.params.markdown_table(some.module.SCHEMA)``. ``--check``
exits 1 when a file is out of date (the test suite runs it, so the documented parameters cannot
drift from the code).
"""

from __future__ import annotations

import argparse
import importlib
import pathlib
import re
import sys

from pa10_msgs_py.params import markdown_table

ROOT = pathlib.Path(__file__).resolve().parent.parent
README = ROOT / 'README.md'
BLOCK = re.compile(r'(<!-- params: (?P<mod>[\w.]+) -->\n)(?P<body>.*?)(<!-- /params -->)', re.S)


def render(text: str) -> str:
    """Return ``text`` with every parameter block regenerated."""
    def repl(m: re.Match) -> str:
        module = importlib.import_module(m.group('mod'))
        return m.group(1) + markdown_table(module.SCHEMA) + '\n' + m.group(4)

    return BLOCK.sub(repl, text)


def documents() -> list[pathlib.Path]:
    """README.md and every Markdown file under docs/."""
    return [README, *sorted((ROOT / 'docs').rglob('*.md'))]


def main() -> int:
    """Rewrite the documents, or check them with ``--check``."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--check', action='store_true', help='exit 1 if a document is out of date')
    args = parser.parse_args()
    stale = []
    for path in documents():
        old = path.read_text(encoding='utf-8')
        new = render(old)
        if new == old:
            continue
        if args.check:
            stale.append(str(path.relative_to(ROOT)))
        else:
            path.write_text(new, encoding='utf-8')
    if stale:
        print(f'parameter tables out of date in {", ".join(stale)}: run scripts/with_env.sh python '
              'scripts/update_readme.py')
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
