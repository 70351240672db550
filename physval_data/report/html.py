"""One self-contained HTML page: every table, the notices and every figure (base64 PNG).

The page loads nothing from outside (no scripts, fonts or style sheets), so it opens the same
from a mail attachment, a CI artifact or a ``file://`` URL.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from html import escape
from pathlib import Path

from physval_data.report.tables import GRADE_ORDER, Table

STYLE = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em;
       color: #1f2328; background: #ffffff; max-width: 1300px; }
h1 { font-size: 1.6em; } h2 { font-size: 1.2em; margin-top: 1.8em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.85em; }
thead th { border-top: 2px solid #1f2328; border-bottom: 1px solid #1f2328; }
tbody tr:last-child td { border-bottom: 2px solid #1f2328; }
th, td { padding: 0.25em 0.7em; text-align: left; vertical-align: top; }
td.r, th.r { text-align: right; } td.c, th.c { text-align: center; }
tbody tr:nth-child(even) { background: #f6f8fa; }
td.grade-pass { color: #1a7f37; font-weight: 600; }
td.grade-OK { color: #9a6700; font-weight: 600; }
td.grade-fail { color: #cf222e; font-weight: 600; }
td.grade-refine { color: #8250df; font-weight: 600; }
.notice { border-left: 4px solid #9a6700; background: #fff8c5; padding: 0.5em 1em;
          margin: 0.5em 0; }
.notice.synthetic { border-color: #cf222e; background: #ffebe9; font-weight: 600; }
.notes { font-size: 0.8em; color: #59636e; margin: 0; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #d1d9e0; }
figcaption { font-size: 0.85em; color: #59636e; }
"""


def _grade_class(cell: str) -> str:
    word = cell.split(" ", 1)[0].rstrip(",")
    return f" grade-{word}" if word in GRADE_ORDER else ""


def table_html(table: Table) -> str:
    """One table as an HTML section (heading, table, notes); cells escaped."""
    lines = [f'<section id="{escape(table.key)}">', f"<h2>{escape(table.caption)}</h2>",
             f'<table data-table="{escape(table.key)}">', "<thead><tr>"]
    lines.extend(f'<th class="{c.align}">{escape(c.markdown)}</th>' for c in table.columns)
    lines.append("</tr></thead>")
    lines.append("<tbody>")
    for row in table.rows:
        cells = "".join(f'<td class="{c.align}{_grade_class(cell)}">{escape(cell)}</td>'
                        for c, cell in zip(table.columns, row, strict=True))
        lines.append(f"<tr>{cells}</tr>")
    lines.append("</tbody></table>")
    for note in table.notes:
        lines.append(f'<p class="notes">{escape(note)}</p>')
    lines.append("</section>")
    return "\n".join(lines)


def figure_html(caption: str, png: Path) -> str:
    """A figure with its PNG embedded as a ``data:`` URI."""
    data = base64.b64encode(Path(png).read_bytes()).decode("ascii")
    return (f'<figure id="figure-{escape(Path(png).stem)}">'
            f'<img alt="{escape(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def render_html(tables: Sequence[Table], notices: Sequence[str],
                figures: Sequence[tuple[str, Path]], title: str = "physval report") -> str:
    """The whole report as one HTML document.

    Parameters
    ----------
    tables : sequence of Table
        Tables in report order.
    notices : sequence of str
        Notices shown at the top (synthetic data, grade rule).
    figures : sequence of (caption, png path)
        Figures to embed.
    title : str
        Page title.

    Returns
    -------
    str
        The HTML text (UTF-8, no external resources).
    """
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>{escape(title)}</title>", f"<style>{STYLE}</style>", "</head>", "<body>",
             f"<h1>{escape(title)}</h1>"]
    for note in notices:
        kind = " synthetic" if note.startswith("SYNTHETIC") else ""
        parts.append(f'<p class="notice{kind}">{escape(note)}</p>')
    nav = " · ".join(f'<a href="#{escape(t.key)}">{escape(t.caption)}</a>' for t in tables)
    parts.append(f"<nav><p>{nav}</p></nav>")
    by_key = {t.key: t for t in tables}
    results = [by_key.pop("results")] if "results" in by_key else []
    for table in results:
        parts.append(table_html(table))
    if figures:
        parts.append('<section id="figures"><h2>Figures</h2>')
        parts.extend(figure_html(caption, png) for caption, png in figures)
        parts.append("</section>")
    for table in tables:
        if table.key in by_key:
            parts.append(table_html(table))
    parts.extend(["</body>", "</html>"])
    return "\n".join(parts) + "\n"
