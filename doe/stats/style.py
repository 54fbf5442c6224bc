"""One look for every figure of an analysis or a report, sized for a paper.

    with styled():
        fig = Figure(figsize=size("one", 2.6))
        ...
    save_figure(fig, folder / "pareto")   # pareto.png (300 dpi), pareto.pdf, pareto.svg

Widths are those of a one-column (3.5 in) and a two-column (7.16 in) journal layout; text is
8 pt at those widths. Colours are Okabe and Ito's colour-blind-safe palette. Fonts survive LaTeX:
the PDF embeds TrueType fonts (``pdf.fonttype`` 42, not Type 3) and the SVG keeps text as text
(``svg.fonttype`` none). The files carry no creation date, so the same figure gives the same
bytes.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any, Literal

import matplotlib
from cycler import cycler
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.text import Text
from matplotlib.textpath import TextToPath
from matplotlib.typing import RcKeyType

from navdoe.atomic import write_with

# Okabe & Ito (2008), "Color universal design"
BLUE, ORANGE, GREEN, VERMILLION = "#0072B2", "#E69F00", "#009E73", "#D55E00"
SKY, PURPLE, YELLOW, BLACK = "#56B4E9", "#CC79A7", "#F0E442", "#000000"
PALETTE = (BLUE, ORANGE, GREEN, VERMILLION, SKY, PURPLE, BLACK, YELLOW)
GREY = "#7f7f7f"

WIDTHS = {"one": 3.5, "two": 7.16}  # inches
DPI = 300
FORMATS = ("png", "pdf", "svg")
MINUS = "\u2212"  # the minus sign of coded levels (the font's, as tick labels use)

RC: dict[RcKeyType, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "legend.fontsize": 7,
    "figure.titlesize": 9,
    "figure.labelsize": 8,
    "axes.prop_cycle": cycler(color=PALETTE),
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.2,
    "lines.markersize": 4,
    "axes.linewidth": 0.6,
    "legend.frameon": False,
    "savefig.dpi": DPI,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,
    "svg.fonttype": "none",
    "svg.hashsalt": "navdoe",
}

_METADATA = {"png": {"Software": None}, "pdf": {"CreationDate": None, "Producer": None},
             "svg": {"Date": None}}


@contextmanager
def styled() -> Iterator[None]:
    """Draw figures inside this block to get the report style."""
    with matplotlib.rc_context(RC):
        yield


def size(width: Literal["one", "two"], height: float) -> tuple[float, float]:
    """(width, height) in inches for a one- or two-column figure ``height`` inches high."""
    return WIDTHS[width], height


def text_width(text: str, fontsize: float) -> float:
    """The width in points of one line of ``text`` at ``fontsize`` points in the style's font."""
    prop = FontProperties(family=RC["font.family"], size=fontsize)
    return float(TextToPath().get_text_width_height_descent(text, prop, ismath=False)[0])


HINTED = 1.06  # text drawn to a PNG (hinted glyphs) is up to this much wider than its outline


def wrap(text: str, width: float, fontsize: float) -> str:
    """``text`` broken at spaces into lines at most ``width`` inches wide at ``fontsize`` points
    as drawn (``HINTED``; a word wider than that stays whole on its own line); its own line
    breaks are kept."""
    lines = []
    for paragraph in text.split("\n"):
        line = ""
        for word in paragraph.split(" "):
            longer = f"{line} {word}" if line else word
            if line and HINTED * text_width(longer, fontsize) > 72 * width:
                lines.append(line)
                line = word
            else:
                line = longer
        lines.append(line)
    return "\n".join(lines)


def overlapping(texts: Iterable[Text], pad: float = 0.5) -> list[tuple[str, str]]:
    """The pairs of visible, non-empty ``texts`` (of a figure drawn since its last change, e.g.
    by ``fig.draw_without_rendering()``) whose boxes, grown by ``pad`` points, overlap."""
    boxes = []
    for t in texts:
        if t.get_visible() and t.get_text():
            dpi = t.figure.dpi if t.figure is not None else 72
            boxes.append((t.get_text(), t.get_window_extent().padded(pad * dpi / 72)))
    return [(a, b) for i, (a, p) in enumerate(boxes) for b, q in boxes[i + 1:] if p.overlaps(q)]


def save_figure(fig: Figure, stem: str | Path) -> list[Path]:
    """Write ``fig`` as ``stem``.png (300 dpi), .pdf and .svg, each atomically; return the
    paths (the PNG first)."""
    stem = Path(stem)
    paths = []
    with styled():
        for fmt in FORMATS:
            path = stem.with_name(f"{stem.name}.{fmt}")
            write_with(path, partial(fig.savefig, format=fmt, dpi=DPI, metadata=_METADATA[fmt]))
            paths.append(path)
    return paths
