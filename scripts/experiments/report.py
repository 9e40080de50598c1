"""The report folder of a session: ``index.html`` (self-contained), ``report.md``, ``summary.json``.

Both documents are rendered from the same :class:`~experiments.result.Result` list: a header (what
ran, where, when), the summary table (one row per check), then one section per experiment with
its paragraph, tables and figures. ``index.html`` embeds its images as data URIs and its style
inline, so it opens with a double click anywhere; ``report.md`` links the PNG files beside it.
"""

from __future__ import annotations

import base64
import datetime
import html
import json
import pathlib
from collections.abc import Sequence

from experiments.result import Check, Result, fmt

CSS = """
body { font-family: -apple-system, 'Segoe UI', Roboto, Helvetica, Arial, sans-serif; max-width: 1100px;
       margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { margin-top: 2em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.6em; text-align: right; }
th { background: #f4f4f4; } td:first-child, th:first-child { text-align: left; }
.pass { color: #1a7f37; font-weight: 600; } .fail { color: #cf222e; font-weight: 600; }
figure { margin: 1em 0; } figcaption { font-size: 0.85em; color: #555; }
img { max-width: 100%; border: 1px solid #eee; } .meta { color: #555; font-size: 0.9em; }
"""


def write_report(out: pathlib.Path, results: Sequence[Result], title: str, meta: dict[str, str],
                 graph: str | None = None) -> dict[str, pathlib.Path]:
    """Write ``index.html``, ``report.md`` and ``summary.json`` into ``out``.

    Args:
        out: The report folder; the results' figures are files in it.
        results: The experiments, in order.
        title: The report's heading.
        meta: Header lines (``{'machine': ..., 'bag': ...}``).
        graph: File name (in ``out``) of the node-graph picture, if any.

    Returns:
        The paths written, by kind.
    """
    out.mkdir(parents=True, exist_ok=True)
    meta = {'written': datetime.datetime.now().astimezone().strftime('%Y-%m-%d %H:%M %Z'), **meta}
    paths = {'html': out / 'index.html', 'markdown': out / 'report.md', 'json': out / 'summary.json'}
    paths['html'].write_text(_html(out, results, title, meta, graph), encoding='utf-8')
    paths['markdown'].write_text(_markdown(results, title, meta, graph), encoding='utf-8')
    summary = {'title': title, 'ok': all(r.ok for r in results), 'meta': meta,
               'experiments': [r.to_json() for r in results]}
    paths['json'].write_text(json.dumps(summary, indent=2, default=str), encoding='utf-8')
    return paths


def check_rows(results: Sequence[Result]) -> list[tuple[str, Check]]:
    """Every check of every experiment, with its experiment's key (the summary table)."""
    return [(r.key.upper(), c) for r in results for c in r.checks]


# --- Markdown -------------------------------------------------------------------------------------

def _md_table(columns: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    lines += ['| ' + ' | '.join(fmt(c) for c in row) + ' |' for row in rows]
    return '\n'.join(lines)


def _markdown(results: Sequence[Result], title: str, meta: dict[str, str], graph: str | None) -> str:
    parts = [f'# {title}', '', *(f'* **{k}**: {v}' for k, v in meta.items()), '']
    verdict = 'every experiment met its targets' if all(r.ok for r in results) else 'some targets were missed'
    parts += ['## Summary', '', f'Result: **{verdict}**.', '',
              _md_table(['experiment', 'check', 'measured', 'target', 'result'],
                        [(k, c.name, f'{fmt(c.value)} {c.unit}', f'{"≤" if c.at_most else "≥"} {fmt(c.target)} '
                          f'{c.unit}', 'pass' if c.ok else '**FAIL**') for k, c in check_rows(results)]), '']
    if graph:
        parts += ['## The running system', '', f'![node graph]({graph})', '']
    for r in results:
        parts += [f'## {r.title}', '', r.summary, '', f'*{r.seconds:.1f} s; parameters: '
                  + ', '.join(f'{k} = {v}' for k, v in r.params.items()) + '*', '']
        for t in r.tables:
            parts += [f'**{t.title}**', '', _md_table(t.columns, t.rows), '']
        for f in r.figures:
            parts += [f'![{f.caption}]({f.file})', '', f'*{f.caption}*', '']
    return '\n'.join(parts) + '\n'


# --- HTML -----------------------------------------------------------------------------------------

def _h(x: object) -> str:
    return html.escape(fmt(x))


def _html_table(columns: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    head = ''.join(f'<th>{html.escape(c)}</th>' for c in columns)
    body = ''.join('<tr>' + ''.join(f'<td>{_h(c)}</td>' for c in row) + '</tr>' for row in rows)
    return f'<table><tr>{head}</tr>{body}</table>'


def _image(out: pathlib.Path, file: str, caption: str) -> str:
    data = base64.b64encode((out / file).read_bytes()).decode('ascii')
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(caption)}">'
            f'<figcaption>{html.escape(caption)}</figcaption></figure>')


def _summary_html(results: Sequence[Result]) -> str:
    rows = []
    for key, c in check_rows(results):
        verdict = '<span class="pass">pass</span>' if c.ok else '<span class="fail">FAIL</span>'
        op = '≤' if c.at_most else '≥'
        rows.append(f'<tr><td>{html.escape(key)}</td><td>{html.escape(c.name)}</td>'
                    f'<td>{_h(c.value)} {html.escape(c.unit)}</td><td>{op} {_h(c.target)} {html.escape(c.unit)}</td>'
                    f'<td>{verdict}</td></tr>')
    head = ''.join(f'<th>{c}</th>' for c in ('experiment', 'check', 'measured', 'target', 'result'))
    return f'<table><tr>{head}</tr>{"".join(rows)}</table>'


def _html(out: pathlib.Path, results: Sequence[Result], title: str, meta: dict[str, str], graph: str | None) -> str:
    ok = all(r.ok for r in results)
    verdict = ('<span class="pass">every experiment met its targets</span>' if ok
               else '<span class="fail">some targets were missed</span>')
    body = [f'<h1>{html.escape(title)}</h1>', '<p class="meta">'
            + '<br>'.join(f'<b>{html.escape(k)}</b>: {html.escape(str(v))}' for k, v in meta.items()) + '</p>',
            f'<h2>Summary</h2><p>Result: {verdict}.</p>', _summary_html(results)]
    if graph:
        body += ['<h2>The running system</h2>', _image(out, graph, 'Nodes, topics and services of the session')]
    for r in results:
        params = ', '.join(f'{k} = {v}' for k, v in r.params.items())
        body += [f'<h2>{html.escape(r.title)}</h2>', f'<p>{html.escape(r.summary)}</p>',
                 f'<p class="meta">{r.seconds:.1f} s; parameters: {html.escape(params)}</p>']
        for t in r.tables:
            body += [f'<p><b>{html.escape(t.title)}</b></p>', _html_table(t.columns, t.rows)]
        body += [_image(out, f.file, f.caption) for f in r.figures]
    return ('<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<title>{html.escape(title)}</title><style>{CSS}</style></head><body>'
            + '\n'.join(body) + '</body></html>\n')
