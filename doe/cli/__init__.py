"""The ``doe`` command line: a thin layer over the Python API of sim, agent, doe and robot.

Each command group lives in its own module and registers itself here. Bad input -- an
``navdoe.errors.InputError`` from a command, or a flag, argument or command that click refuses --
is one line ``error: ...`` on stderr and exit status 2 (``main``).
"""

from __future__ import annotations

import sys
from typing import Any

import typer
from rich.console import Console
from rich.markup import escape

from doe.cli import augment as cli_augment
from doe.cli import optimize as cli_optimize
from doe.cli import report as cli_report
from doe.cli import robot as cli_robot
from doe.cli import run as cli_run
from doe.cli import scenario as cli_scenario
from doe.cli import stats as cli_stats
from doe.cli import train as cli_train
from navdoe.errors import InputError

# click's exception types, from the click typer runs on (recent typer vendors its own copy and
# re-exports only BadParameter, a UsageError)
_CLICK = {c.__name__: c for c in typer.BadParameter.__mro__}
UsageError: type[Any] = _CLICK["UsageError"]  # click's or typer's own: no static type
ClickException: type[Any] = _CLICK["ClickException"]

app = typer.Typer(
    name="doe",
    help="Find the reward weights of a DQN robot navigator by Design of Experiments.",
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    add_completion=False,
)
for module in (cli_run, cli_scenario, cli_stats, cli_augment, cli_train, cli_robot, cli_report,
               cli_optimize):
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


def error(message: str) -> None:
    """Print ``error: message`` on stderr, as every refused input is reported."""
    Console(stderr=True).print(f"[bold red]error:[/] {escape(message)}", highlight=False,
                               soft_wrap=True)


def main() -> None:
    """Entry point of the ``doe`` console script."""
    try:
        code = app(standalone_mode=False)
    except UsageError as err:
        ctx = getattr(err, "ctx", None)
        if type(err).__name__ == "NoArgsIsHelpError":  # `doe`, `doe robot`: their help
            help_text = err.format_message()  # rich help is printed already
            if help_text:
                typer.echo(help_text)
            sys.exit(2)
        where = f" (see `{ctx.command_path} --help`)" if ctx else ""
        error(f"{err.format_message()}{where}")
        code = 2
    except ClickException as err:
        error(err.format_message())
        code = err.exit_code
    except InputError as err:
        error(str(err))
        code = 2
    except (KeyboardInterrupt, typer.Abort) as err:
        Console(stderr=True).print("interrupted" + (f": {err}" if str(err) else ""),
                                   highlight=False)
        code = 130
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
