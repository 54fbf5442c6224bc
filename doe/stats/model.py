"""Least-squares factorial model in coded units, with Minitab's adjusted sums of squares.

Model columns: the constant, block contrasts (sum-to-zero, b - 1 columns), one column per
factorial term (the product of its factors' -1/+1 codes) and, when there are center points as
well as factorial points, the center-point indicator ``Ct Pt`` whose test is the curvature test.
A term's adjusted (Type III) sum of squares is the rise in the residual sum of squares when its
columns are dropped; in an orthogonal design it equals the classical ``N * effect^2 / 4``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pandas as pd
from scipy import linalg, stats

Term = tuple[int, ...]
"""A factorial term as sorted factor indices: (0,) is A, (2, 3) is C:D."""

CONSTANT, CURVATURE = "Constant", "Ct Pt"
ORDER_NAMES = {1: "Linear", 2: "2-Way Interactions", 3: "3-Way Interactions"}


def term_label(term: Term, factors: Sequence[str]) -> str:
    """Factor names joined with ':' in spec order (``a3:a4``)."""
    return ":".join(factors[i] for i in term)


def term_column(coded: np.ndarray, term: Term) -> np.ndarray:
    """The contrast column of ``term``: the product of its factors' coded levels."""
    return coded[:, list(term)].prod(axis=1)


def candidate_terms(k: int, max_order: int | None = None) -> list[Term]:
    """Every term up to ``max_order`` (default: k), by order and then in spec order."""
    top = k if max_order is None else min(max_order, k)
    return [t for r in range(1, top + 1) for t in itertools.combinations(range(k), r)]


def closure(terms: Sequence[Term], allowed: Sequence[Term]) -> list[Term]:
    """``terms`` plus every lower-order term they contain that is in ``allowed`` (hierarchy)."""
    wanted = set(terms)
    for t in terms:
        for r in range(1, len(t)):
            wanted.update(s for s in itertools.combinations(t, r) if s in allowed)
    return [t for t in allowed if t in wanted]


def block_columns(block: np.ndarray | None) -> tuple[np.ndarray, list[str]]:
    """Sum-to-zero contrasts of the block labels: +1 in block j, -1 in the last block."""
    if block is None:
        return np.empty((0, 0)), []
    block = np.asarray(block)
    labels = np.unique(block)
    cols = [(block == b).astype(float) - (block == labels[-1]) for b in labels[:-1]]
    return np.column_stack(cols), [f"Block {b}" for b in labels[:-1]]


@dataclass
class Frame:
    """The units a model is fitted to: coded factor levels, factor names and block labels."""

    coded: np.ndarray
    factors: tuple[str, ...]
    block: np.ndarray | None = None

    @cached_property
    def center(self) -> np.ndarray:
        """True for center-point units."""
        return np.all(self.coded == 0, axis=1)

    @property
    def has_curvature(self) -> bool:
        """Center points and factorial points both present: curvature is testable."""
        return bool(self.center.any() and not self.center.all())

    def fixed(self) -> tuple[np.ndarray, list[str]]:
        """Constant and block columns."""
        blocks, names = block_columns(self.block)
        cols = [np.ones(len(self.coded))] + ([*blocks.T] if names else [])
        return np.column_stack(cols), [CONSTANT, *names]

    def matrix(self, terms: Sequence[Term], curvature: bool = True) -> tuple[np.ndarray, list[str]]:
        """Model matrix and column names for ``terms``."""
        fixed, names = self.fixed()
        cols = [fixed] + [term_column(self.coded, t)[:, None] for t in terms]
        names = names + [term_label(t, self.factors) for t in terms]
        if curvature and self.has_curvature:
            cols.append(self.center.astype(float)[:, None])
            names.append(CURVATURE)
        return np.hstack(cols), names

    def estimable(self, terms: Sequence[Term]) -> tuple[list[Term], dict[Term, Term | None]]:
        """Split ``terms`` into those the data can estimate (kept in order) and the others.

        A term is dropped when its column lies in the span of the columns kept before it, as
        Minitab drops aliased terms. The dropped ones map to the kept term they are fully
        aliased with (``None`` for a partial alias).
        """
        fixed, _ = self.fixed()
        basis = np.linalg.qr(fixed)[0]
        if self.has_curvature:
            c = self.center.astype(float)
            c -= basis @ (basis.T @ c)
            basis = np.column_stack([basis, c / np.linalg.norm(c)])
        kept: list[Term] = []
        dropped: dict[Term, Term | None] = {}
        for t in terms:
            col = term_column(self.coded, t)
            resid = col - basis @ (basis.T @ col)
            norm = np.linalg.norm(resid)
            if norm > 1e-8 * max(np.linalg.norm(col), 1.0):
                basis = np.column_stack([basis, resid / norm])
                kept.append(t)
                continue
            partner = next((u for u in kept
                            if abs(abs(term_column(self.coded, u) @ col) - col @ col) < 1e-9), None)
            dropped[t] = partner
        return kept, dropped


@dataclass
class Fit:
    """An ordinary least-squares fit of a factorial model."""

    design: Frame
    terms: list[Term]
    y: np.ndarray
    curvature: bool = True
    X: np.ndarray = field(init=False, repr=False)
    names: list[str] = field(init=False)

    def __post_init__(self) -> None:
        self.X, self.names = self.design.matrix(self.terms, self.curvature)
        q, r = np.linalg.qr(self.X)  # full column rank: Frame.estimable keeps only such terms
        self.coef = linalg.solve_triangular(r, q.T @ self.y)
        self.rss = float(np.sum((self.y - self.X @ self.coef) ** 2))
        r_inv = linalg.solve_triangular(r, np.eye(r.shape[0]))
        self.xtx_inv = r_inv @ r_inv.T
        self.leverage = np.sum(q**2, axis=1)
        labels = [term_label(t, self.design.factors) for t in self.terms]
        self._effect_columns = [self.names.index(label) for label in labels]

    @property
    def n(self) -> int:
        """Number of units."""
        return len(self.y)

    @property
    def df_resid(self) -> int:
        """Error degrees of freedom."""
        return self.n - self.X.shape[1]

    @property
    def mse(self) -> float:
        """Error mean square (NaN without error degrees of freedom)."""
        return self.rss / self.df_resid if self.df_resid > 0 else float("nan")

    @property
    def fitted(self) -> np.ndarray:
        """Fitted values."""
        return self.X @ self.coef

    @property
    def resid(self) -> np.ndarray:
        """Residuals."""
        return self.y - self.fitted

    @property
    def sst(self) -> float:
        """Total (corrected) sum of squares."""
        return float(np.sum((self.y - self.y.mean()) ** 2))

    def column(self, name: str) -> int:
        """Index of a model column by name."""
        return self.names.index(name)

    def effect_columns(self) -> list[int]:
        """Indices of the factorial-term columns, in the order of ``terms``."""
        return list(self._effect_columns)

    def adj_ss(self, columns: Sequence[int]) -> float:
        """Adjusted sum of squares of a group of columns: RSS without them minus RSS.

        Computed without refitting as b_G' [(X'X)^-1_GG]^-1 b_G (the Wald form, exact for OLS).
        """
        cols = list(columns)
        b = self.coef[cols]
        return float(b @ np.linalg.solve(self.xtx_inv[np.ix_(cols, cols)], b))

    def coefficients(self) -> pd.DataFrame:
        """Coded coefficients: term, effect (2 x coef for factorial terms), coef, se, t, p."""
        se = np.sqrt(np.diag(self.xtx_inv) * self.mse)
        t = self.coef / se
        p = 2 * stats.t.sf(np.abs(t), self.df_resid) if self.df_resid > 0 else t * np.nan
        effect = np.full(len(self.coef), np.nan)
        effect[self.effect_columns()] = 2 * self.coef[self.effect_columns()]
        return pd.DataFrame({"term": self.names, "effect": effect, "coef": self.coef,
                             "se_coef": se, "t_value": t, "p_value": p})

    def sources(self) -> list[tuple[str, list[int], bool]]:
        """ANOVA sources between Model and Error: (name, columns, is a group row)."""
        rows: list[tuple[str, list[int], bool]] = []
        block_cols = [j for j, n in enumerate(self.names) if n.startswith("Block ")]
        if block_cols:
            rows.append(("Blocks", block_cols, False))
        for order in sorted({len(t) for t in self.terms}):
            members = [t for t in self.terms if len(t) == order]
            cols = [self.column(term_label(t, self.design.factors)) for t in members]
            rows.append((ORDER_NAMES.get(order, f"{order}-Way Interactions"), cols, True))
            rows += [(term_label(t, self.design.factors), [c], False)
                     for t, c in zip(members, cols)]
        if CURVATURE in self.names:
            rows.append(("Curvature", [self.column(CURVATURE)], False))
        return rows

    def pure_error(self) -> tuple[float, int]:
        """Pure-error SS and df: spread of units sharing the settings of the model's factors."""
        used = sorted({i for t in self.terms for i in t})
        keys = self.design.coded[:, used]
        if self.design.block is not None:
            keys = np.column_stack([keys, self.design.block])
        if keys.shape[1] == 0:
            keys = np.zeros((self.n, 1))
        group = np.unique(keys, axis=0, return_inverse=True)[1].ravel()
        means = np.bincount(group, self.y) / np.bincount(group)
        return float(np.sum((self.y - means[group]) ** 2)), self.n - int(group.max() + 1)

    def anova(self) -> pd.DataFrame:
        """Minitab's ANOVA table: source, df, adj_ss, adj_ms, f_value, p_value."""
        rows = [("Model", self.X.shape[1] - 1, self.sst - self.rss)]
        rows += [(name, len(cols), self.adj_ss(cols)) for name, cols, _ in self.sources()]
        rows.append(("Error", self.df_resid, self.rss))
        ss_pe, df_pe = self.pure_error()
        df_lof = self.df_resid - df_pe
        if df_pe > 0 and df_lof > 0:
            rows += [("Lack-of-Fit", df_lof, self.rss - ss_pe), ("Pure Error", df_pe, ss_pe)]
        rows.append(("Total", self.n - 1, self.sst))
        table = pd.DataFrame(rows, columns=["source", "df", "adj_ss"])
        table["adj_ms"] = table.adj_ss / table.df.where(table.df > 0)
        denom = np.full(len(table), self.mse)
        if "Pure Error" in set(table.source):
            denom[table.index[table.source == "Lack-of-Fit"]] = ss_pe / df_pe
        table["f_value"] = table.adj_ms / denom
        table.loc[table.source.isin(["Error", "Pure Error", "Total"]), ["f_value"]] = np.nan
        dfd = np.where(table.source == "Lack-of-Fit", df_pe, self.df_resid)
        with np.errstate(invalid="ignore"):
            table["p_value"] = stats.f.sf(table.f_value, table.df, dfd)
        table.loc[table.source == "Total", "adj_ms"] = np.nan
        return table

    def summary(self) -> dict[str, float]:
        """S, R-sq, R-sq(adj) and R-sq(pred) (from PRESS; NaN where a leverage is 1)."""
        if self.sst <= 0:  # a constant response (every agent at 0 %, say): R-sq is undefined
            nan = float("nan")
            return {"s": float(np.sqrt(self.mse)), "r_sq": nan, "r_sq_adj": nan, "r_sq_pred": nan}
        r_sq = 1 - self.rss / self.sst
        adj = 1 - self.mse / (self.sst / (self.n - 1)) if self.df_resid > 0 else float("nan")
        if np.any(self.leverage > 1 - 1e-9):
            pred = float("nan")
        else:
            press = float(np.sum((self.resid / (1 - self.leverage)) ** 2))
            pred = 1 - press / self.sst
        return {"s": float(np.sqrt(self.mse)), "r_sq": float(r_sq), "r_sq_adj": float(adj),
                "r_sq_pred": pred}

    def row(self, coded_point: np.ndarray) -> np.ndarray:
        """Model-matrix row at a coded point: blocks averaged out, curvature term off."""
        x = np.zeros(self.X.shape[1])
        x[0] = 1.0
        point = np.asarray(coded_point, float)[None, :]
        for t, j in zip(self.terms, self.effect_columns()):
            x[j] = term_column(point, t)[0]
        return x

    def predict(self, coded_point: np.ndarray) -> tuple[float, float]:
        """Fitted mean at a coded point and its standard error."""
        x = self.row(coded_point)
        return float(x @ self.coef), float(np.sqrt(x @ self.xtx_inv @ x * self.mse))
