"""The heading of every analysis `doe analyze` prints, the two-level one (``doe.cli.summary``)
and the second-order one (``doe.cli.surface``) alike."""

from __future__ import annotations

from rich.console import Console
from rich.markup import escape

from doe.stats.analysis import Analysis
from doe.stats.quadratic import SurfaceAnalysis


def print_heading(console: Console, title: str, a: Analysis | SurfaceAnalysis) -> None:
    """``title of <response> (<source>): n units, k factors, alpha`` and the warnings."""
    d = a.data
    unit = "trainings" if d.trainings else "observations"
    console.print(f"[bold]{title} of {escape(a.label)}[/] ({escape(d.source)}): {d.n} {unit}, "
                  f"{len(d.factors)} factors, alpha = {a.options.alpha}")
    for note in a.notes:
        console.print(f"[yellow]warning:[/] {escape(note)}", highlight=False)
