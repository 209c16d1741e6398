"""Conic programs for Clarabel's own interface, assembled block by block from sparse arrays.

The native (P4) steps (`fast`, `budgeted`) and the least-energy flight are built here
without a modelling layer: cvxpy's compilation of them costs more than Clarabel's solve.
Every constraint is written as s = b - A z in a cone (zero, nonnegative or second-order).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp

from wsnsim.planning.errors import InfeasibleError, SolverError
from wsnsim.planning.solve import clarabel_solve, interruptible, no_stdout

__all__ = ["Program", "Terms"]

# (entry k of each cone, cone indices i, variable columns, coefficients), broadcast together
Terms = list[tuple[int, Any, Any, Any]]


class Program:
    """A conic program min c.z s.t. b - A z in K."""

    def __init__(self) -> None:
        self.n = 0
        self.r = 0
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.vals: list[np.ndarray] = []
        self.b: list[np.ndarray] = []
        self.cones: list = []
        self.objective: tuple[np.ndarray, np.ndarray] = (np.zeros(0, int), np.zeros(0))

    def var(self, size: int) -> np.ndarray:
        """Columns of `size` new variables."""
        cols = np.arange(self.n, self.n + size)
        self.n += size
        return cols

    def add(
        self,
        kind: str,
        count: int,
        dim: int,
        terms: Sequence[tuple[int, Any, Any, Any]],
        const: Any,
    ) -> None:
        """`count` cones of `dim` entries; entry k of cone i is const[i, k] + the terms with
        (k, i, col, coef): coef z[col], arrays broadcast; kind "zero", "nonneg" or "soc"."""
        for k, i, col, coef in terms:
            i, col, coef = np.broadcast_arrays(np.asarray(i), np.asarray(col), np.asarray(coef))
            self.rows.append(self.r + i.ravel() * dim + k)
            self.cols.append(col.ravel())
            self.vals.append(-coef.ravel().astype(float))
        self.b.append(np.broadcast_to(np.asarray(const, float), (count, dim)).ravel())
        if kind == "zero":
            self.cones.append(clarabel.ZeroConeT(count * dim))
        elif kind == "nonneg":
            self.cones.append(clarabel.NonnegativeConeT(count * dim))
        else:
            self.cones += [clarabel.SecondOrderConeT(dim)] * count
        self.r += count * dim

    def solve(
        self, what: str, refinements: Sequence[bool] = (False, True), certify: bool = True
    ) -> tuple[np.ndarray, float]:
        """(z, seconds in Clarabel), one attempt per entry of `refinements` (whether
        Clarabel's iterative refinement is on) until one is Solved or AlmostSolved.

        The default tries without refinement first: for the energy programs it triples
        the time of each iteration for no change in the answer (every step is checked
        against the true energy and limits anyway), and with it only if that fails.
        `certify`: a certificate of infeasibility (to tolerance) is an InfeasibleError
        (the slow fallback solvers would only confirm it); any other status, or every
        status when not `certify`, a SolverError.
        """
        a = sp.csc_matrix(
            (np.concatenate(self.vals), (np.concatenate(self.rows), np.concatenate(self.cols))),
            shape=(self.r, self.n),
        )
        c = np.zeros(self.n)
        np.add.at(c, *self.objective)
        b = np.concatenate(self.b)
        seconds, status = 0.0, ""
        for refine in refinements:
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            settings.iterative_refinement_enable = refine
            t0 = time.perf_counter()
            problem = (sp.csc_matrix((self.n, self.n)), c, a, b, self.cones, settings)
            with no_stdout():
                sol = interruptible(functools.partial(clarabel_solve, problem), a.nnz)
            seconds += time.perf_counter() - t0
            status = str(sol.status)
            if status in ("Solved", "AlmostSolved"):
                return np.asarray(sol.x), seconds
            if certify and status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
                raise InfeasibleError(f"clarabel reports {what} infeasible ({status})")
        raise SolverError(f"clarabel ({what}): status {status}")
