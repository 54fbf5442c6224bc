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

from collections.abc import Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any, Literal

import matplotlib
from cycler import cycler
from matplotlib.figure import Figure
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
