"""A report as a list of blocks (headings, text, code, tables, figures), written as Markdown
(figures and table files linked relative to the report) and as one self-contained HTML file:
inline CSS, no scripts or web fonts, and every file it shows or links (figures, tables' CSV and
LaTeX) embedded as a ``data:`` URI, so that the page opens whole from any folder or as an e-mail
attachment.

Text may hold ``code`` spans and ``[label](href)`` links; tables and figures are numbered in
order of appearance.
"""

from __future__ import annotations

import base64
import html
import mimetypes
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from doe.report.tables import Table, to_html, to_markdown

_INLINE = re.compile(r"`([^`]+)`|\[([^\]]+)\]\(([^)\s]+)\)")

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
       max-width: 60rem; margin: 2rem auto; padding: 0 1rem; line-height: 1.45; color: #222; }
h1, h2, h3 { line-height: 1.2; }
code, pre { font-family: ui-monospace, Menlo, Consolas, monospace; font-size: 0.9em; }
pre { background: #f5f5f5; padding: 0.8rem; overflow-x: auto; }
table { border-collapse: collapse; margin: 0.5rem 0 0.3rem; font-size: 0.9em; }
thead { border-top: 2px solid #222; border-bottom: 1px solid #222; }
tbody { border-bottom: 2px solid #222; }
th, td { padding: 0.2rem 0.6rem; text-align: left; }
.num { text-align: right; font-variant-numeric: tabular-nums; }
.caption { font-size: 0.9em; margin: 1.2rem 0 0.2rem; }
.files { font-size: 0.8em; color: #666; margin-bottom: 1rem; }
figure { margin: 1rem 0; }
figure img { max-width: 100%; }
figcaption { font-size: 0.9em; }
"""


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2


@dataclass(frozen=True)
class Text:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: tuple[str, ...]


@dataclass(frozen=True)
class Code:
    text: str
    language: str = ""


@dataclass(frozen=True)
class TableBlock:
    """A table and where its CSV and LaTeX files are (relative to the report)."""

    table: Table
    folder: str = "tables"


@dataclass(frozen=True)
class Image:
    """A figure: a PNG (or GIF) path relative to the report, its caption, and the other formats
    written beside it (``("pdf", "svg")``: same name, other suffix)."""

    path: str
    caption: str
    formats: tuple[str, ...] = ()

    def beside(self) -> list[tuple[str, str]]:
        """(format, relative path) of the figure's other files."""
        stem = self.path.rsplit(".", 1)[0]
        return [(fmt.upper(), f"{stem}.{fmt}") for fmt in self.formats]


Block = Heading | Text | Bullets | Code | TableBlock | Image


def data_uri(path: Path) -> str:
    """The file as a ``data:`` URI (base64, its MIME type guessed from the suffix)."""
    kind = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
    if path.suffix == ".tex":
        kind = "text/x-tex"
    return f"data:{kind};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _link(href: str, label: str, embed: Callable[[str], str]) -> str:
    """An ``<a>`` to a report file, embedded (and downloaded under the file's name)."""
    name = html.escape(href.rsplit("/", 1)[-1])
    return f'<a href="{embed(href)}" download="{name}">{html.escape(label)}</a>'


def _inline_html(text: str, embed: Callable[[str], str]) -> str:
    out, end = [], 0
    for m in _INLINE.finditer(text):
        code, label, href = m.groups()
        out.append(html.escape(text[end:m.start()]))
        out.append(f"<code>{html.escape(code)}</code>" if code is not None
                   else _link(href, label, embed))
        end = m.end()
    return "".join(out) + html.escape(text[end:])


def _table_files(block: TableBlock) -> tuple[str, str]:
    name = f"{block.folder}/{block.table.name}"
    return f"{name}.csv", f"{name}.tex"


def to_markdown_document(title: str, blocks: list[Block]) -> str:
    """The report as Markdown."""
    out, tables, figures = [f"# {title}", ""], 0, 0
    for b in blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Text):
            out += [b.text, ""]
        elif isinstance(b, Bullets):
            out += [*(f"- {item}" for item in b.items), ""]
        elif isinstance(b, Code):
            out += [f"```{b.language}", b.text.rstrip("\n"), "```", ""]
        elif isinstance(b, TableBlock):
            tables += 1
            csv, tex = _table_files(b)
            out += [f"**Table {tables}.** {b.table.caption}", "", to_markdown(b.table), "",
                    f"<sub>[CSV]({csv}) · [LaTeX]({tex})</sub>", ""]
        else:
            figures += 1
            files = " · ".join(f"[{fmt}]({path})" for fmt, path in b.beside())
            out += [f"![Figure {figures}]({b.path})", "", f"*Figure {figures}.* {b.caption}"
                    + (f" <sub>{files}</sub>" if files else ""), ""]
    return "\n".join(out)


def to_html_document(title: str, blocks: list[Block], root: str | Path) -> str:
    """The report as one self-contained HTML page; ``root``: the folder that the blocks' paths
    are relative to (their files are embedded)."""
    root = Path(root)

    def embed(href: str) -> str:
        return html.escape(data_uri(root / href))

    body, tables, figures = [f"<h1>{html.escape(title)}</h1>"], 0, 0
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f"<h{b.level}>{html.escape(b.text)}</h{b.level}>")
        elif isinstance(b, Text):
            body.append(f"<p>{_inline_html(b.text, embed)}</p>")
        elif isinstance(b, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline_html(i, embed)}</li>" for i in b.items)
                        + "</ul>")
        elif isinstance(b, Code):
            body.append(f"<pre><code>{html.escape(b.text)}</code></pre>")
        elif isinstance(b, TableBlock):
            tables += 1
            csv, tex = _table_files(b)
            body += [f'<p class="caption"><b>Table {tables}.</b> '
                     f"{_inline_html(b.table.caption, embed)}</p>", to_html(b.table),
                     f'<p class="files">{_link(csv, "CSV", embed)} · '
                     f'{_link(tex, "LaTeX", embed)}</p>']
        else:
            figures += 1
            files = " · ".join(_link(path, fmt, embed) for fmt, path in b.beside())
            body.append(f'<figure><img src="{embed(b.path)}" alt="Figure {figures}">'
                        f"<figcaption><b>Figure {figures}.</b> {_inline_html(b.caption, embed)}"
                        + (f' <span class="files">{files}</span>' if files else "")
                        + "</figcaption></figure>")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
            + "\n".join(body) + "\n</body>\n</html>\n")
