"""The pool options every training command takes (`doe run`, `doe confirm`, `doe tune`,
`doe compare`): checked by ``doe.run.backends.pool_spec``."""

from __future__ import annotations

import typer

JOBS = typer.Option(None, "--jobs", help="Worker processes (default: all cores; with "
                    "--scheduler: every worker of the cluster).")
BACKEND = typer.Option("loky", "--backend", help="loky (local processes) or dask.")
SCHEDULER = typer.Option(None, "--scheduler", help="Dask scheduler address, e.g. "
                         "tcp://HOST:8786 (default with --backend dask: a local cluster).")
