"""``report.html``: a run's ``report.md`` as a web page, with a viewer beside each figure.

The Markdown that ``albo_paper.report.write_report`` writes (headings, bullet lists,
tables, images, bold and code spans) is turned into HTML here, without a Markdown
package; after each figure's PNG comes its interactive viewer (an ``<iframe srcdoc>``
with the figure's meshes and fields, :func:`figure_view`). The PNGs stay: the page links
them from the same folder.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from albo.atomic import atomic_open
from albo.viz.view import Field, ViewerPage, view

__all__ = ["REPORT_VIEW_SIZE", "figure_view", "markdown_to_html", "write_report_html"]

REPORT_VIEW_SIZE = (300, 340)
"""Pixels per view of the viewers inside a report."""

_STYLE = """body { font: 14px/1.45 sans-serif; max-width: 1400px; margin: 1em auto; }
table { border-collapse: collapse; margin: 0.6em 0; } td, th { border: 1px solid #ccc;
padding: 2px 8px; } img { max-width: 100%; } code { background: #f3f3f3; }
.figure { display: flex; gap: 16px; flex-wrap: wrap; align-items: flex-start; }"""


def figure_view(panels: Any, *, size: tuple[int, int] = REPORT_VIEW_SIZE) -> ViewerPage:
    """The viewer of one rendered figure (a row of meshes coloured by per-vertex fields).

    Parameters
    ----------
    panels : Panels
        Any object with the attributes of ``albo_paper.figures.Panels``: its meshes,
        fields, titles, kind, cmap, clim and bar_title are used.
    size : (width, height)
        Pixels per view.

    Returns
    -------
    ViewerPage
        One view per panel, linked; scalar panels share one colour range (the union of
        the panels' limits), labelled panels show their region colours.
    """
    from albo.colors import label_colors

    if panels.kind == "labels":
        field = Field(panels.name, [label_colors(np.asarray(f)) for f in panels.fields], kind="rgb")
    else:
        limits = None
        if panels.clim is not None and all(c is not None for c in panels.clim):
            limits = [(min(c[0] for c in panels.clim), max(c[1] for c in panels.clim))]
        field = Field(
            panels.name,
            list(panels.fields),
            label=panels.bar_title or panels.name,
            cmap=panels.cmap,
            limits=limits,
        )
    return view(panels.meshes, [field], names=panels.titles, title=panels.name, size=size)


def write_report_html(report: str | Path, figures: Sequence[tuple[Any, Path]]) -> Path:
    """Write ``report.html`` beside ``report.md``, each figure's viewer after its PNG.

    Parameters
    ----------
    report : str or Path
        The Markdown report (``report.md``).
    figures : sequence of (Panels, Path)
        The figures and their PNGs, as passed to ``albo_paper.report.write_report``.

    Returns
    -------
    Path
        The page written (atomically), ``report.html`` in the report's folder.
    """
    report = Path(report)
    viewers = {Path(png).name: figure_view(panels) for panels, png in figures}
    body = markdown_to_html(report.read_text(encoding="utf-8"), viewers)
    title = html.escape(report.parent.name or "report")
    page = (
        f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{title}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n"
    )
    path = report.with_name("report.html")
    with atomic_open(path, "w") as handle:
        handle.write(page)
    return path


def markdown_to_html(text: str, viewers: dict[str, ViewerPage] | None = None) -> str:
    """The Markdown of albo's reports as HTML; an image named in ``viewers`` gets its viewer.

    Parameters
    ----------
    text : str
        Markdown: ``#`` headings, ``-`` bullets, ``|`` tables, ``![alt](file)`` images on
        their own line, paragraphs, ``**bold**`` and ```code``` spans.
    viewers : dict of str to ViewerPage, optional
        Image file name → the viewer shown beside that image.

    Returns
    -------
    str
        The HTML body.
    """
    viewers = viewers or {}
    out: list[str] = []
    blocks = re.split(r"\n\s*\n", text.strip())
    for block in blocks:
        lines = block.splitlines()
        first = lines[0]
        heading = re.match(r"(#{1,6}) (.*)", first)
        image = re.fullmatch(r"!\[(.*?)\]\((.*?)\)", first.strip())
        if heading and len(lines) == 1:
            level = len(heading.group(1))
            out.append(f"<h{level}>{_inline(heading.group(2))}</h{level}>")
        elif image and len(lines) == 1:
            alt, source = image.groups()
            picture = f'<img src="{html.escape(source)}" alt="{html.escape(alt)}">'
            viewer = viewers.get(Path(source).name)
            out.append(
                f'<div class="figure"><div>{picture}</div><div>{viewer.iframe()}</div></div>'
                if viewer
                else f"<p>{picture}</p>"
            )
        elif all(line.lstrip().startswith("|") for line in lines):
            out.append(_table(lines))
        elif all(line.startswith("- ") or line.startswith("  ") for line in lines):
            items = "\n".join(f"<li>{_inline(line[2:])}</li>" for line in lines if line[:2] == "- ")
            out.append(f"<ul>\n{items}\n</ul>")
        else:
            out.extend(_mixed(lines))
    return "\n".join(out)


def _mixed(lines: list[str]) -> list[str]:
    """A block of mixed lines: each heading on its own, the rest one paragraph."""
    out: list[str] = []
    paragraph: list[str] = []
    for line in lines:
        heading = re.match(r"(#{1,6}) (.*)", line)
        if heading:
            if paragraph:
                out.append(f"<p>{_inline(' '.join(paragraph))}</p>")
                paragraph = []
            level = len(heading.group(1))
            out.append(f"<h{level}>{_inline(heading.group(2))}</h{level}>")
        else:
            paragraph.append(line)
    if paragraph:
        out.append(f"<p>{_inline(' '.join(paragraph))}</p>")
    return out


def _table(lines: list[str]) -> str:
    rows = [[cell.strip() for cell in line.strip().strip("|").split("|")] for line in lines]
    body = [row for row in rows if not all(re.fullmatch(r":?-+:?", cell) for cell in row)]
    head, *rest = body
    cells = "".join(f"<th>{_inline(c)}</th>" for c in head)
    text = [f"<table>\n<tr>{cells}</tr>"]
    text += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in row) + "</tr>" for row in rest]
    return "\n".join(text) + "\n</table>"


def _inline(text: str) -> str:
    text = html.escape(text, quote=False)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    text = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", text)
    return re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", r'<a href="\2">\1</a>', text)
