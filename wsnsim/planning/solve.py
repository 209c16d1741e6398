"""Solving the planner's problems: a preferred solver, fallbacks, typed errors, no stdout.

Two entry points: `solve` for a cvxpy problem, and `solve_lp` for an LP in
matrix form handed to the solvers' own interfaces (no modelling layer: the
(P2) LPs are small and solved hundreds of times, where cvxpy's compilation
costs twenty times the solve). Neither lets a solver write to stdout: every
call runs with file descriptor 1 pointed at /dev/null (HiGHS prints its
banner there from C, past Python's sys.stdout). Every solver call is
`interruptible`: Ctrl-C and SIGTERM are honoured while it runs.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import scipy.sparse as sp

from wsnsim.planning.errors import InfeasibleError, SolverError

if TYPE_CHECKING:  # imported by `solve` only: the LPs and the paper's (P4) need no cvxpy
    import cvxpy as cp

__all__ = ["QCQP_SOLVERS", "interruptible", "lp_order", "no_stdout", "solve", "solve_lp"]

T = TypeVar("T")
# problems with fewer constraint entries are solved in milliseconds, where a signal can wait:
# a worker thread's two hand-offs per call would cost more (a fifth more CPU at K = 10,
# more wall time on a loaded machine), and the small (P2) LPs are solved hundreds of times
_SMALL = 20_000

# config name -> cvxpy solver name, then the fallbacks tried in order (the LPs go to
# the solvers' own interfaces: `_LP` below)
QCQP_SOLVERS = {"clarabel": "CLARABEL", "scs": "SCS"}

_lock = threading.Lock()
_depth = 0
_saved_fd: int | None = None


@contextlib.contextmanager
def no_stdout() -> Iterator[None]:
    """Point file descriptor 1 at /dev/null while solvers run (re-entrant, thread-safe)."""
    global _depth, _saved_fd
    with _lock:
        if _depth == 0:
            try:
                sys.stdout.flush()
            except (AttributeError, ValueError, OSError):
                pass
            try:
                _saved_fd = os.dup(1)
                null = os.open(os.devnull, os.O_WRONLY)
                os.dup2(null, 1)
                os.close(null)
            except OSError:  # no fd 1 (a closed stdout): nothing to guard
                _saved_fd = None
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0 and _saved_fd is not None:
                os.dup2(_saved_fd, 1)
                os.close(_saved_fd)
                _saved_fd = None


class Stop(threading.Event):
    """The stop flag a solver's callbacks poll (bound methods: no frame of ours between
    the native code and the flag)."""

    def poll(self, _info: object = None) -> bool:
        """True when the solver should stop (Clarabel's termination callback)."""
        return self.is_set()

    def poll_highs(self, event: Any) -> None:
        """HiGHS's interrupt callback: interrupt when the solver should stop."""
        if self.is_set():
            event.interrupt()


_DEFERRED = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def _signals_deferred(stop: Stop) -> Iterator[None]:
    """SIGINT and SIGTERM only noted (and the solver stopped) while a direct call runs, then
    raised again through their own handlers. The call's solver callbacks run Python on the
    main thread, where a handler that raises would raise inside them, and native code
    prints and drops such an exception. The calls are small (milliseconds)."""
    noted: list[int] = []

    def note(signum: int, _frame: object) -> None:
        noted.append(signum)
        stop.set()

    old = {s: signal.signal(s, note) for s in _DEFERRED}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        if noted:  # its own handler raises, here, outside native code
            signal.raise_signal(noted[0])


def interruptible(call: Callable[[Stop], T], nonzeros: float) -> T:
    """`call(stop)`, a native solver call on a problem of `nonzeros` constraint entries,
    run so that a signal is honoured while it runs.

    A signal's Python handler (Ctrl-C's KeyboardInterrupt, `progress.Terminated` for
    SIGTERM) runs only in the main thread and only between bytecodes: never during a
    solver's native call, which can last minutes at a thousand nodes. So, in the main
    thread, a call on a large problem runs in a worker thread (the solvers release the
    GIL) while the main thread waits, where the handler runs at once; its exception sets
    `stop`, which the solver's own callback polls (HiGHS's interrupt callbacks, Clarabel's
    termination callback) to return within an iteration; the worker gets a second to do
    so (one without such a callback is left to finish on its own), and the exception goes
    on. A small problem, done in milliseconds, runs directly with the signals deferred to
    its end (`_signals_deferred`); a call off the main thread runs directly (no handler
    runs there).
    """
    stop = Stop()
    if threading.current_thread() is not threading.main_thread():
        return call(stop)  # no handler runs off the main thread
    if nonzeros < _SMALL:
        with _signals_deferred(stop):
            return call(stop)
    out: dict[str, Any] = {}

    def work() -> None:
        try:
            out["value"] = call(stop)
        except BaseException as err:  # handed to the main thread
            out["error"] = err

    worker = threading.Thread(target=work, name="wsnsim-solver", daemon=True)
    try:
        worker.start()
        while worker.is_alive():
            worker.join(0.1)
    except BaseException:
        stop.set()
        worker.join(1.0)
        raise
    if "error" in out:
        raise out["error"]
    return out["value"]


def solve(problem: cp.Problem, solvers: Sequence[str]) -> float:
    """Solve `problem` with the first solver that succeeds; return seconds inside the solvers.

    An inaccurate answer (optimal or infeasible) passes to the next solver and
    is taken only from the last one. The time is the solvers' own report where
    they give one (wall time of the call otherwise), so that modelling overhead
    can be told apart.

    Raises InfeasibleError when a solver proves infeasibility, SolverError when
    every solver fails or returns an unusable status.
    """
    import cvxpy as cp

    failures, seconds = [], 0.0
    for i, name in enumerate(solvers):
        last = i == len(solvers) - 1
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings(), no_stdout():  # an inaccurate answer is handled here
                warnings.simplefilter("ignore", UserWarning)
                interruptible(functools.partial(_solve_cvxpy, problem, name), math.inf)
        except cp.error.SolverError as err:
            failures.append(f"{name}: {err}")
            continue
        finally:
            reported = problem.solver_stats.solve_time if problem.solver_stats else None
            seconds += float(reported) if reported else time.perf_counter() - t0
        status = problem.status
        if status == cp.INFEASIBLE or (status == cp.INFEASIBLE_INACCURATE and last):
            raise InfeasibleError(f"{name} reports the problem {status}")
        accurate = status == cp.OPTIMAL or (status == cp.OPTIMAL_INACCURATE and last)
        if accurate and problem.value is not None:
            return seconds
        failures.append(f"{name}: status {status}")
    raise SolverError("; ".join(failures) or "no solver given")


def _solve_cvxpy(problem: cp.Problem, name: str, stop: Stop) -> None:
    # cvxpy passes no callback to its solvers: an interrupted one finishes on its own
    problem.solve(solver=name, warm_start=True)


def lp_order(preferred: str) -> list[str]:
    """`preferred` LP solver (a `planner.lp_solver` name), then the others as fallbacks."""
    names = ("highs", "piqp", "clarabel")
    return [preferred, *(n for n in names if n != preferred)]


def solve_lp(
    c: np.ndarray,
    a_ub: sp.csc_array,
    b_ub: np.ndarray,
    lower: np.ndarray,
    solvers: Sequence[str],
) -> tuple[np.ndarray, np.ndarray, float]:
    """min c x s.t. a_ub x <= b_ub, x >= lower (lower may hold -inf): (x, u, seconds).

    u >= 0 are the multipliers of the rows (reduced costs are c + a_ub^T u).
    `solvers`: names among "highs", "highs-ipm", "piqp", "clarabel", tried in order; an
    inaccurate answer passes to the next. Raises InfeasibleError when a
    solver proves the LP infeasible, SolverError when every one fails.
    """
    failures, seconds = [], 0.0
    a_ub = sp.csc_array(a_ub)
    for name in solvers:
        t0 = time.perf_counter()
        try:
            with no_stdout():
                call = functools.partial(_LP[name], c, a_ub, b_ub, lower)
                status, x, u = interruptible(call, a_ub.nnz)
        except Exception as err:  # a solver's own exception: try the next one
            failures.append(f"{name}: {type(err).__name__}: {err}")
            continue
        finally:
            seconds += time.perf_counter() - t0
        if status == "infeasible":
            raise InfeasibleError(f"{name} reports the LP infeasible")
        if status == "optimal" and x is not None and u is not None and np.all(np.isfinite(x)):
            return x, np.maximum(u, 0.0), seconds
        failures.append(f"{name}: status {status}")
    raise SolverError("; ".join(failures) or "no solver given")


_Answer = tuple[str, np.ndarray | None, np.ndarray | None]  # (status, x, u) of an LP solver


def _highs(
    c: np.ndarray,
    a_ub: sp.csc_array,
    b_ub: np.ndarray,
    lower: np.ndarray,
    stop: Stop,
    method: str = "simplex",
    crossover: str = "on",
) -> _Answer:
    # highspy itself, not scipy's linprog: its argument checks cost four times the solve
    import highspy

    n, m = len(c), len(b_ub)
    inf = highspy.kHighsInf
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, m
    lp.col_cost_ = np.asarray(c, float)
    lp.col_lower_ = np.where(np.isinf(lower), -inf, lower)
    lp.col_upper_ = np.full(n, inf)
    lp.row_lower_ = np.full(m, -inf)
    lp.row_upper_ = np.asarray(b_ub, float)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = a_ub.indptr
    lp.a_matrix_.index_ = a_ub.indices
    lp.a_matrix_.value_ = a_ub.data
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("solver", method)
    h.setOptionValue("run_crossover", crossover)
    h.passModel(lp)
    # HiGHS returns (status kInterrupt) within an iteration of the stop
    h.cbSimplexInterrupt += stop.poll_highs
    h.cbIpmInterrupt += stop.poll_highs
    h.run()
    status = h.getModelStatus()
    if status in (  # our LPs are bounded below: "unbounded or infeasible" is infeasible
        highspy.HighsModelStatus.kInfeasible,
        highspy.HighsModelStatus.kUnboundedOrInfeasible,
    ):
        return "infeasible", None, None
    if status != highspy.HighsModelStatus.kOptimal:
        return h.modelStatusToString(status), np.full(n, np.nan), None
    sol = h.getSolution()
    return "optimal", np.asarray(sol.col_value), -np.asarray(sol.row_dual)


def _piqp(
    c: np.ndarray, a_ub: sp.csc_array, b_ub: np.ndarray, lower: np.ndarray, stop: Stop
) -> _Answer:
    import piqp  # no callback: an interrupted PIQP finishes on its own

    n = len(c)
    solver = piqp.SparseSolver()
    solver.settings.verbose = False
    solver.setup(
        sp.csc_matrix((n, n)),
        c,
        None,
        None,
        sp.csc_matrix(a_ub),
        np.full(len(b_ub), -np.inf),
        b_ub,
        lower,
        np.full(n, np.inf),
    )
    status = solver.solve()
    if status == piqp.PIQP_PRIMAL_INFEASIBLE:
        return "infeasible", None, None
    if status != piqp.PIQP_SOLVED:
        return str(status), np.full(n, np.nan), None
    return "optimal", np.asarray(solver.result.x), np.asarray(solver.result.z_u)


def _clarabel(
    c: np.ndarray, a_ub: sp.csc_array, b_ub: np.ndarray, lower: np.ndarray, stop: Stop
) -> _Answer:
    import clarabel

    n = len(c)
    bounded = np.flatnonzero(np.isfinite(lower))
    rows = sp.csc_array(
        (-np.ones(len(bounded)), (np.arange(len(bounded)), bounded)), (len(bounded), n)
    )
    a = sp.csc_matrix(sp.vstack([a_ub, rows]))
    b = np.r_[b_ub, -lower[bounded]]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    cones = [clarabel.NonnegativeConeT(a.shape[0])]
    sol = clarabel_solve((sp.csc_matrix((n, n)), c, a, b, cones, settings), stop)
    status = str(sol.status)
    if status == "PrimalInfeasible":
        return "infeasible", None, None
    if status != "Solved":
        return status, np.full(n, np.nan), None
    return "optimal", np.asarray(sol.x), np.asarray(sol.z)[: a_ub.shape[0]]


def clarabel_solve(problem: tuple, stop: Stop) -> Any:
    """clarabel.DefaultSolver(*problem).solve(), problem = (P, q, A, b, cones, settings),
    returning (status CallbackTerminated) within an iteration once `stop` is set: a call
    for `interruptible`."""
    import clarabel

    solver = clarabel.DefaultSolver(*problem)
    solver.set_termination_callback(stop.poll)
    return solver.solve()


# "highs-ipm": HiGHS's interior point with crossover, not a `planner.lp_solver` choice:
# two to four times faster than its simplex on the degenerate max-min LPs, for answers
# that need only an optimal value and duals, not the vertex the iterates follow;
# "highs-interior" stops before crossover, at a point inside the optimal face
# (`schedule.interior_schedule`)
_LP: dict[str, Callable[..., _Answer]] = {
    "highs": _highs,
    "highs-ipm": functools.partial(_highs, method="ipm"),
    "highs-interior": functools.partial(_highs, method="ipm", crossover="off"),
    "piqp": _piqp,
    "clarabel": _clarabel,
}
