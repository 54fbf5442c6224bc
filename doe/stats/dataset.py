"""What `doe analyze` works on: one row per experimental unit, with coded factor levels.

A unit is what was independently replicated. In a study's ``results.csv`` (one row per design
run x training seed x evaluation repeat) the unit is one trained agent: its evaluation repeats
measure that one agent, so they are averaged (and their successes summed for the binomial GLM);
treating them as replicates, as Minitab would, puts the small evaluation noise in place of the
seed-to-seed variance and makes every effect look significant (pseudo-replication). In any
other CSV each row is a unit, or each of the ``--replicates`` columns of a row.

Factor levels come from the study spec when there is one, else from the data: each factor takes
exactly two values, plus optionally their midpoint in center-point rows (all factors at the
midpoint). Every problem raises ``InputError`` naming the file, the column and what is expected.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from doe.design.spec import StudySpec
from navdoe.errors import InputError

RESULTS_KEYS = ("std_order", "seed")  # and repeat (DQN) or replicate (a trainer: function)
DEFAULT_RESPONSE = "success_rate"
RATE_SUFFIX = "_success_rate"  # a probe's success rate, <probe>_success_rate (agent.files)


def is_rate(response: str) -> bool:
    """Whether ``response`` is a success rate in percent: ``success_rate`` or a probe's."""
    return response == DEFAULT_RESPONSE or response.endswith(RATE_SUFFIX)


def count_prefix(response: str) -> str | None:
    """The prefix of the count columns (``successes``, ``episodes``, ...) behind the success rate
    ``response``: "" for ``success_rate``, ``"<probe>_"`` for a probe's (the agent's counts,
    repeated on each of its rows); None for a response that is no success rate."""
    return response.removesuffix(DEFAULT_RESPONSE) if is_rate(response) else None


def count_columns(response: str) -> tuple[str, str] | None:
    """The columns of successes and episodes behind the success rate ``response``; None for a
    response that is no success rate."""
    prefix = count_prefix(response)
    return None if prefix is None else (f"{prefix}successes", f"{prefix}episodes")


@dataclass(frozen=True)
class Dataset:
    """Analysis units: coded factors, the response and what the GLM and variance split need."""

    source: str
    factors: tuple[str, ...]
    levels: tuple[tuple[float, float], ...]
    coded: np.ndarray
    y: np.ndarray
    response: str
    order: np.ndarray
    block: np.ndarray | None = None
    successes: np.ndarray | None = None
    trials: np.ndarray | None = None
    repeats: np.ndarray | None = None
    within_ss: float | None = None
    percent: bool = False
    trainings: bool = False
    planned: int | None = None

    @property
    def n(self) -> int:
        """Number of units."""
        return len(self.y)

    @property
    def center(self) -> np.ndarray:
        """True for center-point units."""
        return np.all(self.coded == 0, axis=1)

    def settings(self) -> np.ndarray:
        """An integer id per unit; units with the same id share all factor settings."""
        return np.unique(self.coded, axis=0, return_inverse=True)[1].ravel()

    def actual(self, j: int, coded: float) -> float:
        """Actual level of factor ``j`` at a coded level."""
        low, high = self.levels[j]
        corners: dict[float, float] = {-1: low, 1: high}
        return corners.get(coded, (low + high) / 2 + coded * (high - low) / 2)


def load_dataset(
    csv: Path,
    spec: StudySpec | None = None,
    factors: list[str] | None = None,
    response: str | None = None,
    replicates: list[str] | None = None,
    surface: bool = False,
) -> Dataset:
    """Read ``csv`` as a Dataset: a results.csv (``from_results``, with the study's ``spec``
    when there is one) or any other CSV (``from_table``, which needs ``factors``). ``surface``
    accepts the levels of a response-surface design (see ``_code``)."""
    table = read_csv(csv)
    if set(RESULTS_KEYS) <= set(table.columns):
        if replicates:
            raise InputError("--replicates", None, "a plain CSV; a results.csv has one row per "
                             "evaluation repeat already (use --response)")
        return from_results(table, str(csv), spec, factors, response, surface)
    if spec is not None:
        raise InputError(csv, "std_order", f"a results.csv with columns {', '.join(RESULTS_KEYS)} "
                         "as `doe run` writes it")
    if not factors:
        raise InputError("--factors", None, f"the factor columns of {csv}, e.g. --factors A,B,C")
    return from_table(table, str(csv), factors, response, replicates, surface)


def read_csv(path: Path) -> pd.DataFrame:
    """Read a CSV file; InputError if it is missing, unreadable or empty."""
    if not path.exists():
        hint = " (run the study first: `doe run`)" if path.name == "results.csv" else ""
        raise InputError(path, None, f"an existing CSV file{hint}")
    try:
        table = pd.read_csv(path)
        with open(path, newline="", encoding="utf-8") as f:
            header = next(csv.reader(f), [])
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise InputError(path, None, f"a readable CSV file ({err})") from None
    if table.empty:
        raise InputError(path, None, "a CSV file with a header and at least one row")
    twice = [c for c in dict.fromkeys(header) if header.count(c) > 1]
    if twice:
        raise InputError(path, twice[0], "column names that appear once in the header (this one "
                         f"appears {header.count(twice[0])} times)")
    return table


def from_results(
    table: pd.DataFrame,
    source: str,
    spec: StudySpec | None,
    factors: list[str] | None = None,
    response: str | None = None,
    surface: bool = False,
) -> Dataset:
    """Units = trained agents (std_order, seed) of a results.csv; repeats are averaged."""
    table = table.copy()
    response = response or DEFAULT_RESPONSE
    if factors is None:
        factors = spec.factor_names if spec else _layout_factors(table)
    if spec is not None:
        unknown = [f for f in factors if f not in spec.factors]
        if unknown:
            raise InputError("--factors", unknown[0], f"factors of study {spec.name} "
                             f"({', '.join(spec.factor_names)})")
    pair = count_columns(response)
    counts = pair if pair is not None and set(pair) <= set(table.columns) else None
    numeric = [*RESULTS_KEYS, *factors, response, *(counts or ())]
    numeric += [c for c in ("run_order", "block") if c in table.columns]
    _check_numeric(table, source, numeric)
    if counts:
        _check_counts(table, source, response, counts)
    groups = table.groupby(["std_order", "seed"], sort=True)
    successes = trials = None
    if counts:
        if response == DEFAULT_RESPONSE:  # a count per evaluation repeat
            successes, trials = (groups[c].sum().to_numpy(float) for c in counts)
        else:  # the agent's, on each of its rows
            for c in counts:
                if (groups[c].nunique() > 1).any():
                    raise InputError(source, c, "the agent's count, the same on each of its rows "
                                     "(std_order, seed)")
            successes, trials = (groups[c].first().to_numpy(float) for c in counts)
    first = groups.first()
    for f in factors:
        if (groups[f].nunique() > 1).any():
            raise InputError(source, f, "one level per training (std_order, seed): its repeats "
                             "differ")
    levels = [(spec.factors[f].low, spec.factors[f].high) for f in factors] if spec else None
    surface = surface or (spec is not None and not spec.is_factorial)
    coded, levels = _code(first[factors], source, levels, surface)
    y = groups[response].mean().to_numpy(float)
    resid = table[response] - groups[response].transform("mean")
    repeats = groups.size().to_numpy()
    block = None
    if spec is not None and spec.blocked:
        plan = spec.runs.set_index("std_order")["block"]
        std = first.index.get_level_values("std_order")
        missing = sorted(set(std) - set(plan.index))
        if missing:
            raise InputError(source, "std_order", f"std_order values of study {spec.name}'s plan "
                             f"(got {missing[0]})")
        block = plan.loc[std].to_numpy()
    elif "block" in table.columns:
        block = first["block"].to_numpy()
    order = (first["run_order"].to_numpy() if "run_order" in first
             else first.index.get_level_values("std_order").to_numpy())
    data = Dataset(
        source=source,
        factors=tuple(factors),
        levels=tuple(levels),
        coded=coded,
        y=y,
        response=response,
        order=order,
        block=_blocks_or_none(block),
        successes=successes,
        trials=trials,
        repeats=repeats,
        within_ss=float((resid**2).sum()),
        percent=is_rate(response) or bool(np.nanmax(y) > 1),
        trainings=True,
        planned=spec.trainings if spec else None,
    )
    _check_enough(data, source)
    return data


def from_table(
    table: pd.DataFrame,
    source: str,
    factors: list[str],
    response: str | None = None,
    replicates: list[str] | None = None,
    surface: bool = False,
) -> Dataset:
    """Units = rows of any CSV (or row x replicate column with ``replicates``); a success rate
    with its count columns (``count_columns``) gets its binomial counts."""
    table = table.copy()
    if response and replicates:
        raise InputError("--replicates", None, "either --response or --replicates, not both")
    columns = replicates or [response or DEFAULT_RESPONSE]
    pair = None if replicates else count_columns(columns[0])
    counts = pair if pair is not None and set(pair) <= set(table.columns) else None
    order = ["run_order"] if "run_order" in table.columns else []
    blocks = ["block"] if "block" in table.columns else []
    numeric = [*factors, *columns, *(counts or ()), *order, *blocks]
    _check_numeric(table, source, numeric)
    if counts:
        _check_counts(table, source, columns[0], counts)
    coded, levels = _code(table[factors], source, None, surface)
    r = len(columns)
    y = table[columns].to_numpy(float).ravel()  # row-major: row 1's replicates, row 2's, ...
    base_order = table["run_order"].to_numpy() if order else np.arange(1, len(table) + 1)
    data = Dataset(
        source=source,
        factors=tuple(factors),
        levels=tuple(levels),
        coded=np.repeat(coded, r, axis=0),
        y=y,
        response=columns[0] if r == 1 else "response",
        order=(np.repeat(base_order, r) - 1) * r + np.tile(np.arange(1, r + 1), len(table)),
        block=_blocks_or_none(np.repeat(table["block"].to_numpy(), r) if blocks else None),
        successes=table[counts[0]].to_numpy(float) if counts else None,
        trials=table[counts[1]].to_numpy(float) if counts else None,
        percent=is_rate(columns[0]) or bool(np.nanmax(y) > 1),
    )
    _check_enough(data, source)
    return data


def _layout_factors(table: pd.DataFrame) -> list[str]:
    """Factor columns of a results.csv without a spec: those between run_order and seed."""
    cols = list(table.columns)
    start = cols.index("run_order") + 1 if "run_order" in cols else cols.index("std_order") + 1
    factors = cols[start:cols.index("seed")]
    if not factors:
        raise InputError("--factors", None, "the factor columns (none stand between run_order "
                         "and seed in this results.csv)")
    return factors


def _check_numeric(table: pd.DataFrame, source: str, columns: list[str]) -> None:
    for col in dict.fromkeys(columns):
        if col not in table.columns:
            raise InputError(source, col, f"a column named {col!r} (columns: "
                             f"{', '.join(map(str, table.columns))})")
        values = pd.to_numeric(table[col], errors="coerce")
        bad = values.isna() | ~np.isfinite(values.to_numpy(float))
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            cell = table[col].iloc[row]
            what = "an empty cell" if pd.isna(cell) else repr(str(cell))
            raise InputError(source, col, f"a number in every row (row {row + 2} of the file "
                             f"holds {what})")
        table[col] = values


def _check_counts(table: pd.DataFrame, source: str, response: str,
                  counts: tuple[str, str] = ("successes", "episodes")) -> None:
    """successes within 0..episodes (the columns ``counts``), and a success rate ``response`` of
    100 successes / episodes."""
    s_col, n_col = counts
    s, n = table[s_col].to_numpy(float), table[n_col].to_numpy(float)
    for bad, col, expected in (
            ((n <= 0) | (n != np.round(n)), n_col, "a positive whole number of episodes"),
            ((s < 0) | (s > n) | (s != np.round(s)), s_col,
             f"a whole number of successes between 0 and {n_col}")):
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise InputError(source, col, f"{expected} (row {row + 2} of the file: "
                             f"{s[row]:g} successes of {n[row]:g} episodes)")
    if is_rate(response):
        rate = table[response].to_numpy(float)
        off = ~np.isclose(rate, 100 * s / n, rtol=0, atol=0.051)  # allows rates rounded to 0.1
        if off.any():
            row = int(np.flatnonzero(off)[0])
            raise InputError(source, response, f"100 x {s_col} / {n_col} in percent (row "
                             f"{row + 2} of the file holds {rate[row]:g}, but {s[row]:g} of "
                             f"{n[row]:g} episodes is {100 * s[row] / n[row]:g})")


def _code(
    values: pd.DataFrame, source: str, levels: list[tuple[float, float]] | None,
    surface: bool = False,
) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """Coded -1/0/+1 levels of each factor column, and the (low, high) actual levels.

    With ``surface`` (a response-surface design), a factor may also take axial levels (coded
    beyond +/-1, symmetric about the center: 4 or 5 distinct values, low and high the inner
    two) and be at its midpoint in any row (Box-Behnken); coded levels are then floats.
    """
    coded = np.zeros(values.shape)
    found = []
    for j, col in enumerate(values.columns):
        x = values[col].to_numpy(float)
        if levels is None:
            distinct = np.unique(x)
            if len(distinct) == 3 and np.isclose(distinct[1], distinct[[0, 2]].mean()):
                low, high = distinct[0], distinct[2]
            elif len(distinct) == 2:
                low, high = distinct
            elif surface and len(distinct) in (4, 5) and np.isclose(
                    distinct[0] + distinct[-1], distinct[1] + distinct[-2]) and (
                    len(distinct) == 4 or np.isclose(distinct[2], distinct[[1, 3]].mean())):
                low, high = distinct[1], distinct[-2]
            elif surface:
                raise InputError(source, col, "two levels, optionally their midpoint and axial "
                                 "levels symmetric about it (2 to 5 distinct values; got "
                                 f"{len(distinct)}: {', '.join(f'{v:g}' for v in distinct[:6])})")
            else:
                raise InputError(source, col, "exactly two levels, plus optionally their midpoint "
                                 f"for center points (got {len(distinct)} distinct values: "
                                 f"{', '.join(f'{v:g}' for v in distinct[:6])})")
        else:
            low, high = levels[j]
        c = (x - (low + high) / 2) / ((high - low) / 2)
        snapped = np.round(c)
        if surface:
            coded[:, j] = np.where(np.isclose(c, snapped, atol=1e-6), snapped, c)
            found.append((float(low), float(high)))
            continue
        bad = ~np.isclose(c, snapped, atol=1e-6) | (np.abs(snapped) > 1)
        if bad.any():
            raise InputError(source, col, f"the levels {low:g} or {high:g} (or their midpoint) "
                             f"(got {x[np.flatnonzero(bad)[0]]:g})")
        coded[:, j] = snapped
        found.append((float(low), float(high)))
    partial = (coded == 0).any(axis=1) & ~(coded == 0).all(axis=1)
    if partial.any() and not surface:
        column = int(np.argmax((coded[partial] == 0).any(axis=0)))
        raise InputError(source, str(values.columns[column]),
                         "midpoint levels only in center-point rows, where every factor is at its "
                         "midpoint")
    return coded, found


def _blocks_or_none(block: np.ndarray | None) -> np.ndarray | None:
    return block if block is not None and len(np.unique(block)) > 1 else None


def _check_enough(data: Dataset, source: str) -> None:
    corners = np.unique(data.coded[~data.center], axis=0)
    k = len(data.factors)
    if len(corners) < k + 1:
        raise InputError(source, "rows", f"at least {k + 1} distinct factor settings to estimate "
                         f"{k} main effects (got {len(corners)})")
