"""Least-squares factorial model in coded units, with Minitab's adjusted sums of squares.

Model columns: the constant, block contrasts (sum-to-zero, b - 1 columns), one column per
factorial term (the product of its factors' -1/+1 codes) and, when there are center points as
well as factorial points, the center-point indicator ``Ct Pt`` whose test is the curvature test.
A term's adjusted (Type III) sum of squares is the rise in the residual sum of squares when its
columns are dropped; in an orthogonal design it equals the classical ``N * effect^2 / 4``.

The least-squares fit itself (coefficients, standard errors, t and p, leverages, predictions and
their intervals) is statsmodels' OLS. Written here is what statsmodels does not give: the model
matrix with blocks and curvature, estimability (aliased terms), and Minitab's ANOVA table
(adjusted sums of squares by groups, curvature, lack-of-fit and pure error).
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd
from scipy import stats
from statsmodels.regression.linear_model import OLS, RegressionResults

from doe.design.terms import Term, term_label
from doe.design.terms import candidate_terms as candidate_terms  # the model's terms, re-exported

CONSTANT, CURVATURE = "Constant", "Ct Pt"
ORDER_NAMES = {1: "Linear", 2: "2-Way Interactions", 3: "3-Way Interactions"}


def term_column(coded: np.ndarray, term: Term) -> np.ndarray:
    """The contrast column of ``term``: the product of its factors' coded levels."""
    return coded[:, sorted(term)].prod(axis=1)


def closure(terms: Sequence[Term], allowed: Sequence[Term]) -> list[Term]:
    """The terms of ``allowed`` that are in ``terms`` or contained in one of them (hierarchy)."""
    return [t for t in allowed if any(t <= u for u in terms)]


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

    @cached_property
    def has_curvature(self) -> bool:
        """Center points and factorial points both present, and not told apart by the blocks
        alone (a block of center points only confounds curvature with it): curvature is
        testable."""
        if not (self.center.any() and not self.center.all()):
            return False
        fixed, _ = self.fixed()
        c = self.center.astype(float)
        return bool(np.linalg.norm(c - fixed @ np.linalg.lstsq(fixed, c, rcond=None)[0]) > 1e-8)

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
            if norm > 1e-8 * max(float(np.linalg.norm(col)), 1.0):
                basis = np.column_stack([basis, resid / norm])
                kept.append(t)
                continue
            partner = next((u for u in kept
                            if abs(abs(term_column(self.coded, u) @ col) - col @ col) < 1e-9), None)
            dropped[t] = partner
        return kept, dropped


class Fit:
    """An ordinary least-squares fit (statsmodels OLS) of a factorial model.

    ``terms`` may be given as any iterables of factor indices; they are kept as ``Term``. ``X``
    and ``names`` are the model matrix and its column names, ``result`` the statsmodels fit.
    """

    def __init__(self, design: Frame, terms: Iterable[Iterable[int]], y: np.ndarray,
                 curvature: bool = True) -> None:
        self.design, self.y, self.curvature = design, y, curvature
        self.terms: list[Term] = [frozenset(t) for t in terms]
        self.X, self.names = design.matrix(self.terms, curvature)
        # Full column rank: Frame.estimable keeps only such terms. QR, not the default pinv: the
        # SVD leaves ~1e-15 noise in effects that are exactly 0 in an orthogonal design, which
        # Lenth's method on an exact fit would read as active.
        self.result: RegressionResults = OLS(y, self.X).fit(method="qr")
        self._effect_columns = [self.column(term_label(t, design.factors)) for t in self.terms]

    def refit(self, y: np.ndarray) -> Fit:
        """The same model (design, terms, columns, class) fitted to another response."""
        new = copy.copy(self)
        new.__dict__ = {k: v for k, v in self.__dict__.items()
                        if not isinstance(getattr(type(self), k, None), cached_property)}
        new.y, new.result = y, OLS(y, self.X).fit(method="qr")
        return new

    @property
    def coef(self) -> np.ndarray:
        """Coefficients of the model columns."""
        return np.asarray(self.result.params)

    @property
    def n(self) -> int:
        """Number of units."""
        return len(self.y)

    @property
    def df_resid(self) -> int:
        """Error degrees of freedom."""
        return int(self.result.df_resid)

    @property
    def rss(self) -> float:
        """Residual sum of squares."""
        return float(self.result.ssr)

    @property
    def mse(self) -> float:
        """Error mean square (NaN without error degrees of freedom)."""
        return float(self.result.mse_resid) if self.df_resid > 0 else float("nan")

    @property
    def fitted(self) -> np.ndarray:
        """Fitted values."""
        return np.asarray(self.result.fittedvalues)

    @property
    def resid(self) -> np.ndarray:
        """Residuals."""
        return np.asarray(self.result.resid)

    @property
    def sst(self) -> float:
        """Total (corrected) sum of squares."""
        return float(self.result.centered_tss)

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
        xtx_inv = self.result.normalized_cov_params[np.ix_(cols, cols)]
        return float(b @ np.linalg.solve(xtx_inv, b))

    def coefficients(self) -> pd.DataFrame:
        """Coded coefficients: term, effect (2 x coef for factorial terms), coef, se, t, p."""
        nan = np.full(len(self.coef), np.nan)
        if self.df_resid > 0:
            with np.errstate(divide="ignore", invalid="ignore"):  # a constant response: se = 0
                se, t, p = self.result.bse, self.result.tvalues, self.result.pvalues
        else:
            se, t, p = nan, nan, nan
        effect = nan.copy()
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
        rows = [("Model", self.X.shape[1] - 1, float(self.result.ess))]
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
        nan = float("nan")
        s = float(np.sqrt(self.mse))
        if self.sst <= 0:  # a constant response (every agent at 0 %, say): R-sq is undefined
            return {"s": s, "r_sq": nan, "r_sq_adj": nan, "r_sq_pred": nan}
        if self.df_resid == 0:
            return {"s": s, "r_sq": float(self.result.rsquared), "r_sq_adj": nan, "r_sq_pred": nan}
        influence = self.result.get_influence()
        pred = nan
        if not np.any(influence.hat_matrix_diag > 1 - 1e-9):
            pred = 1 - float(np.sum(influence.resid_press**2)) / self.sst
        return {"s": s, "r_sq": float(self.result.rsquared),
                "r_sq_adj": float(self.result.rsquared_adj), "r_sq_pred": pred}

    def rows(self, coded_points: np.ndarray) -> np.ndarray:
        """Model-matrix rows at coded points (one per row): blocks averaged out, curvature off."""
        points = np.atleast_2d(np.asarray(coded_points, float))
        x = np.zeros((len(points), self.X.shape[1]))
        x[:, 0] = 1.0
        for t, j in zip(self.terms, self._effect_columns):
            x[:, j] = term_column(points, t)
        return x

    def predict(self, coded_point: np.ndarray) -> tuple[float, float]:
        """Fitted mean at a coded point and its standard error (NaN without error df)."""
        x = self.rows(coded_point)
        if self.df_resid == 0:
            return float(self.result.predict(x)[0]) + 0.0, float("nan")
        p = self.result.get_prediction(x)
        # "+ 0.0" writes the negative zero of a constant response's fit as 0.0
        return float(p.predicted_mean[0]) + 0.0, float(p.se_mean[0])

    def intervals(self, coded_point: np.ndarray, level: float = 0.95
                  ) -> tuple[tuple[float, float], tuple[float, float]]:
        """Confidence interval of the mean and prediction interval of one new unit at a coded
        point (NaN without error df)."""
        if self.df_resid == 0:
            nan = float("nan")
            return (nan, nan), (nan, nan)
        p = self.result.get_prediction(self.rows(coded_point))
        ci, pi = p.conf_int(alpha=1 - level)[0], p.conf_int(obs=True, alpha=1 - level)[0]
        return (float(ci[0]) + 0.0, float(ci[1]) + 0.0), (float(pi[0]) + 0.0, float(pi[1]) + 0.0)
