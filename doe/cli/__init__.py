"""The ``doe`` command line: a thin layer over the Python API of sim, agent, doe and robot.

Each command group lives in its own module and registers itself here. Bad input raises
``navdoe.errors.InputError``; ``main`` turns it into one message on stderr and exit status 2.
"""

from __future__ import annotations

import sys

import typer
from rich.console import Console

from doe.cli import report as cli_report
from doe.cli import robot as cli_robot
from doe.cli import run as cli_run
from doe.cli import scenario as cli_scenario
from doe.cli import stats as cli_stats
from doe.cli import train as cli_train
from navdoe.errors import InputError

app = typer.Typer(
    name="doe",
    help="Find the reward weights of a DQN robot navigator by Design of Experiments.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    add_completion=False,
)
for module in (cli_run, cli_scenario, cli_stats, cli_train, cli_robot, cli_report):
    module.register(app)


def _print_version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"navdoe {version('navdoe')}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_print_version, is_eager=True, help="Print the version."
    ),
) -> None:
    """Find the reward weights of a DQN robot navigator by Design of Experiments."""


def main() -> None:
    """Entry point of the ``doe`` console script."""
    try:
        app()
    except InputError as err:
        Console(stderr=True).print(f"[bold red]error:[/] {err}", highlight=False, soft_wrap=True)
        sys.exit(2)
    except KeyboardInterrupt:
        Console(stderr=True).print("interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
