"""The HTML of report.html, knowing nothing of gears: the page's style, escaping, value
formatting, tables and the Page that collects sections and figures (harness/report.py writes
the sections with these)."""
from __future__ import annotations

import html
import math
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1.5em auto;
       max-width: 1200px; padding: 0 1em; color: #1d1d1f; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { border-bottom: 2px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
h3 { margin-top: 1.5em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.86em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
.v-holds { background: #d4f4d4; }
.v-partly { background: #fdf0c2; }
.v-does-not-hold { background: #f8d0d0; }
.v-not-measured { background: #e4e4e4; }
.ok { background: #d4f4d4; }
.failed { background: #f8d0d0; font-weight: bold; }
.coexist { background: #fff2c0; }
.skipped { background: #e4e4e4; }
figure { margin: 1em 0 1.6em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.88em; color: #333; max-width: 1000px; }
.missing { color: #a00; font-style: italic; }
.small { font-size: 0.85em; color: #444; }
.measured { font-family: ui-monospace, monospace; font-size: 0.85em; }
details summary { cursor: pointer; color: #333; }
details div { margin: 0.2em 0 0.2em 1em; font-size: 0.9em; }
nav ul { columns: 2; }
.figs { display: grid; grid-template-columns: 1fr 1fr; gap: 0 1.2em; }
.figs figure { margin-bottom: 1em; }
"""


def esc(x: Any) -> str:
    return html.escape(str(x), quote=True)


def fmt(x: Any, digits: int = 4) -> str:
    """A value as short text: floats to `digits` significant digits, lists and dicts inline."""
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        if not math.isfinite(x):
            return str(x)
        if x != 0 and (abs(x) >= 1e5 or abs(x) < 1e-3):
            return f"{x:.{digits - 1}e}"
        return f"{x:.{digits}g}"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    if isinstance(x, dict):
        return "; ".join(f"{k}: {fmt(v, digits)}" for k, v in x.items())
    return str(x)


class Raw(str):
    """A table cell that is already HTML (built from escaped parts), put in as it is."""


def details(summary: str, parts: Sequence[tuple[str, str]]) -> Raw:
    """A collapsed <details>: the summary, then each (label, text) as a line; escaped."""
    lines = "".join(f"<div><b>{esc(label)}</b> {esc(text)}</div>" for label, text in parts
                    if text)
    return Raw(f"<details><summary>{esc(summary)}</summary>{lines}</details>")


def table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """An HTML table; cells are escaped text (numbers right-aligned), (text, css class), or
    Raw HTML."""
    out = ["<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>"]
    for row in rows:
        cells = []
        for cell in row:
            cls = None
            if isinstance(cell, tuple):
                cell, cls = cell
            if isinstance(cell, Raw):
                cells.append(f"<td>{cell}</td>")
                continue
            if cls is None and isinstance(cell, (int, float)) and not isinstance(cell, bool):
                cls = "num"
            text = cell if isinstance(cell, str) else fmt(cell)
            cells.append(f"<td class=\"{esc(cls)}\">{esc(text)}</td>" if cls
                         else f"<td>{esc(text)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def verdict_class(verdict: str) -> str:
    return "v-" + verdict.replace(" ", "-")


class Page:
    """Collects sections and the figures referenced (relative to the report's folder)."""

    def __init__(self, root: Path):
        self.root = root
        self.parts: list[str] = []
        self.figures: list[Path] = []
        self.toc: list[tuple[str, str]] = []

    def add(self, text: str) -> None:
        self.parts.append(text)

    def section(self, anchor: str, title: str) -> None:
        self.toc.append((anchor, title))
        self.add(f"<h2 id=\"{esc(anchor)}\">{esc(title)}</h2>")

    def figure(self, path: Optional[Path], caption: str) -> None:
        if path is None or not Path(path).is_file():
            self.add(f"<p class=\"missing\">figure missing: {esc(path)}</p>")
            return
        path = Path(path).resolve()
        try:
            rel = path.relative_to(self.root.resolve())
        except ValueError:
            rel = path
        self.figures.append(path)
        self.add(f"<figure><a href=\"{esc(rel.as_posix())}\"><img src=\"{esc(rel.as_posix())}\""
                 f" alt=\"{esc(caption[:120])}\"></a>"
                 f"<figcaption>{esc(caption)}</figcaption></figure>")

    def html(self, title: str) -> str:
        nav = "<nav><ul>" + "".join(f"<li><a href=\"#{esc(a)}\">{esc(t)}</a></li>"
                                    for a, t in self.toc) + "</ul></nav>"
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{esc(title)}</title><style>{CSS}</style></head><body>\n"
                f"<h1>{esc(title)}</h1>\n{nav}\n" + "\n".join(self.parts) + "\n</body></html>\n")
