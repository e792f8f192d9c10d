"""The report page: sections of plain text, tables, PNG figures and embedded pages, laid out as HTML.

A page is a list of :class:`Section`: a title, paragraphs, bullet items, :class:`Table`, :class:`Image`
and at most one :class:`Embed` (a whole self-contained page inside an ``<iframe srcdoc>``, its scripts
sandboxed). :func:`page_html` lays them out and escapes every string (``html.escape``): the text comes
from the user's data (study values, file names, link and joint names, warnings) and is shown, never run.
The page loads nothing: its Content-Security-Policy (:data:`CSP`, which an embedded ``srcdoc`` frame
inherits) forbids every fetch but ``data:`` and ``blob:`` ones.
"""

from __future__ import annotations

import base64
import html
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from flexpin.errors import UsageError, short_text

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["CSP", "Embed", "Image", "Section", "Table", "image", "page_html"]

#: The page's Content-Security-Policy: inline scripts and styles, images and workers from ``data:`` or
#: ``blob:`` only; no request to any server (an embedded ``srcdoc`` frame inherits it).
CSP = (
    "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
    "img-src data: blob:; worker-src blob:; connect-src data: blob:; font-src data:; frame-src 'none'; "
    "base-uri 'none'; form-action 'none'"
)

_STYLE = """
body {font: 14px/1.45 sans-serif; margin: 0 auto; max-width: 1100px; padding: 12px 24px; color: #222}
h1 {font-size: 22px} h2 {font-size: 18px; border-bottom: 1px solid #ccc; padding-bottom: 2px}
table {border-collapse: collapse; margin: 6px 0 14px} caption {text-align: left; font-weight: bold}
td, th {border: 1px solid #ccc; padding: 2px 8px; text-align: left; vertical-align: top}
td.n {text-align: right; font-variant-numeric: tabular-nums} figure {margin: 8px 0 18px}
figure img {max-width: 100%; border: 1px solid #eee} figcaption {color: #555}
div.wide {overflow-x: auto}
iframe {width: 100%; height: 560px; border: 1px solid #ccc} li.warning {color: #8a4b00}
"""


@dataclass(frozen=True)
class Table:
    """A table of the page: every cell is shown as text (numbers with 6 significant digits).

    Attributes:
        header: Column titles.
        rows: One tuple of cells per row, as many cells as titles.
        caption: Shown above the table.
    """

    header: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    caption: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "header", tuple(str(h) for h in self.header))
        object.__setattr__(self, "rows", tuple(tuple(r) for r in self.rows))
        for k, row in enumerate(self.rows):
            if len(row) != len(self.header):
                raise UsageError(
                    f"report table {short_text(self.caption)}: row {k} has {len(row)} cells, "
                    f"the header {len(self.header)}"
                )


@dataclass(frozen=True)
class Image:
    """A PNG figure of the page (embedded as base64).

    Attributes:
        name: Its name (the file name ``--plots`` gives it, e.g. ``path.png``).
        png: The PNG bytes.
        caption: Shown below it.
    """

    name: str
    png: bytes
    caption: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.png, bytes) or not self.png.startswith(b"\x89PNG\r\n\x1a\n"):
            raise UsageError(f"report image {short_text(self.name)}: png must be the bytes of a PNG file")


@dataclass(frozen=True)
class Embed:
    """A whole self-contained page shown inside the report (``<iframe srcdoc>``, scripts sandboxed).

    Attributes:
        name: Its id in the page (letters, digits, ``-``).
        page: The page's HTML text; it must load nothing itself (the report's policy forbids it).
        caption: Shown below it.
    """

    name: str
    page: str
    caption: str = ""

    def __post_init__(self) -> None:
        if not self.name or not all(c.isalnum() or c == "-" for c in self.name):
            raise UsageError(
                f"report embed: name must be letters, digits and '-', got {short_text(self.name)}"
            )


@dataclass(frozen=True)
class Section:
    """One section of the page; everything in it is plain text, escaped when the page is laid out.

    Attributes:
        title: The heading.
        paragraphs: Text paragraphs, first.
        items: A bullet list (e.g. warnings), after the paragraphs.
        tables: Tables, then ``figures``, then ``embed``.
        figures: PNG figures.
        embed: A page shown inside this one (the animation).
    """

    title: str
    paragraphs: tuple[str, ...] = ()
    items: tuple[str, ...] = ()
    tables: tuple[Table, ...] = ()
    figures: tuple[Image, ...] = ()
    embed: Embed | None = None


def image(name: str, fig: Figure, caption: str = "", dpi: int = 110) -> Image:
    """A matplotlib figure as an :class:`Image` (rendered to PNG at ``dpi``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return Image(name, buf.getvalue(), caption)


def _esc(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _cell(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return f"<td>{_esc(value)}</td>"
    if isinstance(value, int | float | np.integer | np.floating):
        shown = f"{float(value):.6g}" if isinstance(value, float | np.floating) else str(value)
        return f'<td class="n">{_esc(shown)}</td>'
    if isinstance(value, list | tuple | dict):
        return f"<td>{_esc(json.dumps(value, default=str))}</td>"
    return f"<td>{_esc(value)}</td>"


def _table(table: Table) -> str:
    head = "".join(f"<th>{_esc(h)}</th>" for h in table.header)
    body = "".join("<tr>" + "".join(_cell(c) for c in row) + "</tr>\n" for row in table.rows)
    caption = f"<caption>{_esc(table.caption)}</caption>" if table.caption else ""
    table_html = f"<table>{caption}<thead><tr>{head}</tr></thead><tbody>\n{body}</tbody></table>"
    return f'<div class="wide">{table_html}</div>\n'


def _figure(fig: Image) -> str:
    data = base64.b64encode(fig.png).decode("ascii")
    caption = f"<figcaption>{_esc(fig.caption or fig.name)}</figcaption>"
    return (
        f'<figure data-name="{_esc(fig.name)}"><img class="flexpin-figure" alt="{_esc(fig.name)}" '
        f'src="data:image/png;base64,{data}">{caption}</figure>\n'
    )


#: Told to the report by the embedded animation once its commands ran (for the page's own checks).
_READY_SCRIPT = """<script>
(function () {
  var a = (typeof viewer !== "undefined") && viewer.animator;
  parent.postMessage({flexpinEmbed: true, actions: a ? a.actions.length : 0,
                      duration: a ? a.duration : 0}, "*");
})();
</script>
</body>"""

_LISTEN_SCRIPT = """<script>
window.addEventListener("message", function (e) {
  var d = e.data;
  if (!d || d.flexpinEmbed !== true) return;
  var frames = document.getElementsByTagName("iframe");
  for (var i = 0; i < frames.length; i++) {
    if (frames[i].contentWindow === e.source) {
      frames[i].setAttribute("data-actions", String(Number(d.actions)));
      frames[i].setAttribute("data-duration", String(Number(d.duration)));
    }
  }
});
</script>"""


def _embed(embed: Embed) -> str:
    page = embed.page
    if "</body>" in page:  # the embedded page reports that it ran (the report's test reads it)
        head, _, tail = page.rpartition("</body>")
        page = head + _READY_SCRIPT + tail
    caption = f"<figcaption>{_esc(embed.caption)}</figcaption>" if embed.caption else ""
    return (
        f'<figure><iframe id="{_esc(embed.name)}" sandbox="allow-scripts" '
        f'title="{_esc(embed.caption or embed.name)}" srcdoc="{_esc(page)}"></iframe>{caption}</figure>\n'
    )


def _section(section: Section) -> str:
    parts = [f"<section><h2>{_esc(section.title)}</h2>\n"]
    parts += [f"<p>{_esc(p)}</p>\n" for p in section.paragraphs]
    if section.items:
        parts.append(
            "<ul>" + "".join(f'<li class="warning">{_esc(i)}</li>' for i in section.items) + "</ul>\n"
        )
    parts += [_table(t) for t in section.tables]
    parts += [_figure(f) for f in section.figures]
    if section.embed is not None:
        parts.append(_embed(section.embed))
    parts.append("</section>\n")
    return "".join(parts)


def page_html(title: str, sections: Sequence[Section]) -> str:
    """Lay out sections as one self-contained HTML page (every string escaped here).

    Args:
        title: The page's title and first heading (plain text).
        sections: The sections, in order.

    Returns:
        The HTML text.

    Raises:
        UsageError: A section is not a :class:`Section`.
    """
    for s in sections:
        if not isinstance(s, Section):
            raise UsageError(f"report: sections must be flexpin.reports.Section, got {type(s).__name__}")
    body = "".join(_section(s) for s in sections)
    return f"""<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{_esc(CSP)}">
<title>{_esc(title)}</title>
<style>{_STYLE}</style>
</head>
<body>
<h1>{_esc(title)}</h1>
<p>Made by flexpin. This page is self-contained and works offline.</p>
{body}{_LISTEN_SCRIPT}
</body>
</html>
"""
