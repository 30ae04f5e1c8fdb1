"""The fit: one model's free parameters (and the runs' time offsets) by robust least squares
from several starts (``fit_spec``), and a pool that fits many candidate models in worker
processes (``FitPool``).

A fit returns a plain dict: ``key``, ``x`` (the parameter vector, ``problem``), ``cost``,
``nfev``, ``ci`` ({(effect, sensor): {param: [lo, hi]}}, 95 %), ``corr`` (the parameters'
correlation matrix), ``at_bound``, ``grid_spread``, ``seconds``, and ``failed`` / ``pruned``
(a candidate whose grid brought no improvement is not fitted further).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import qmc

from .effects import CATALOGUE
from .problem import Problem, Spec, free_params, soft_l1


class FitTask(NamedTuple):
    """What ``fit_spec`` fits besides the problem: the model, where the offsets start, the
    values of effects already named (their start), and the cost to beat (pruning)."""

    spec: Spec
    offsets0: np.ndarray
    start_vals: dict | None = None
    ref_cost: float | None = None


class FitPool:
    """Fits of candidate models: in ``workers`` processes when there are several to do.

    Each task is sent with the problem it fits (pickled without its simulation cache,
    ``RunModel.__getstate__``), so the workers keep no state: any worker can fit any task,
    and what it fits is what the caller passed. The processes are started (forked) at the
    first parallel fit and stopped when the pool is closed (use it as a context manager).
    With one worker, or one task, the fit runs in this process on the caller's problem.
    """

    def __init__(self, workers: int = 1):
        self.workers = int(workers)
        self._executor: ProcessPoolExecutor | None = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown()
            self._executor = None

    def fit(self, prob: Problem, tasks: list) -> list:
        """``fit_spec(prob, *task)`` for each task, in order."""
        tasks = [FitTask(*t) for t in tasks]
        if self.workers <= 1 or len(tasks) <= 1:
            return [fit_spec(prob, *t) for t in tasks]
        if self._executor is None:
            self._executor = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=mp.get_context("fork")
            )
        # the longest first, so that no worker is left with a long fit at the end (the
        # results are independent of the order: each task is fitted on its own copy)
        order = sorted(range(len(tasks)), key=lambda i: -expected_cost(tasks[i].spec))
        futures = {i: self._executor.submit(fit_task, prob, tasks[i]) for i in order}
        return [futures[i].result() for i in range(len(tasks))]


def expected_cost(spec: Spec) -> float:
    """A rough cost of fitting ``spec``: simulations grow with the free plant parameters; a
    sensor effect needs none (the plant's simulation is shared)."""
    cost = 0.0
    for name, _sensor in spec.effects:
        eff = CATALOGUE[name]
        cost += 1.0 + len(eff.fitted) if eff.kind == "plant" else 0.1
    return cost


def fit_task(prob: Problem, task: FitTask) -> dict:
    """``fit_spec`` in a worker: an exception is a failed candidate, not a crash."""
    try:
        return fit_spec(prob, *task)
    except Exception as exc:  # noqa: BLE001 - reported as a failed candidate, not a crash
        return {
            "key": task.spec.key(),
            "failed": True,
            "error": f"{type(exc).__name__}: {exc}",
            "seconds": 0.0,
        }


def fit_spec(
    prob: Problem,
    spec: Spec,
    offsets0: np.ndarray,
    start_vals: dict | None = None,
    ref_cost: float | None = None,
    max_nfev: int | None = None,
):
    """Fit the free parameters of ``spec`` (plus the runs' time offsets): several starts.

    The new effect's parameters start from a quasi-random grid over their bounds (the time
    offsets re-aligned at each grid point); least squares (robust loss) runs from the best
    ``n_starts`` grid points. With ``ref_cost`` (the cost of the model without the new
    effect), a candidate whose best grid point does not improve on it by a fifth of the
    evidence threshold is not fitted further ("no improvement").
    """
    t0 = time.perf_counter()
    opts = prob.opts
    free = free_params(spec)
    nf = len(free)
    off_lo = -np.ones(len(prob.models))
    off_hi = np.ones(len(prob.models))
    offsets0 = np.asarray(offsets0, dtype=float) / prob.off_scale
    lo = np.concatenate([np.zeros(nf), off_lo])
    hi = np.concatenate([np.ones(nf), off_hi])
    nfev = 0

    def fun(x):
        nonlocal nfev
        nfev += 1
        return prob.fit_vector(spec, x)

    # starts: given values for already-named effects, a quasi-random grid for the new one
    start_u: list[float] = []
    new_idx = []
    for i, (name, sensor, p) in enumerate(free):
        sv = (start_vals or {}).get((name, sensor), {})
        if p.name in sv:
            start_u.append(p.to_u(sv[p.name]))
        else:
            start_u.append(0.5)
            new_idx.append(i)
    base_u = np.array(start_u)
    starts = []
    if new_idx:
        d = len(new_idx)
        if d == 1:
            grid = np.linspace(0.04, 0.96, int(1.5 * opts.grid_points))[:, None]
        else:
            grid = qmc.Sobol(d, scramble=True, seed=1234).random(
                2 ** int(math.ceil(math.log2(max(opts.grid_points + 2, 4))))
            )
            grid = 0.05 + 0.9 * grid
        scored = []
        for g in grid:
            u = base_u.copy()
            u[new_idx] = g
            # the time offset is re-aligned at each grid point (a shift the local fit could
            # not undo), by the same integer-sample cross-correlation as the baseline
            offs = prob.coarse_offsets(spec, np.concatenate([u, offsets0]))
            x = np.concatenate([u, offs])
            c = float(np.sum(soft_l1(fun(x), opts.f_scale)))
            scored.append((c, x))
        scored.sort(key=lambda s: s[0])
        starts = [s[1] for s in scored[: opts.n_starts]]
        spread = scored[-1][0] - scored[0][0]
        if ref_cost is not None:
            n = sum(len(m.names) and sum(int(m.fit[c].sum()) for c in m.names) for m in prob.models)
            need = 0.2 * opts.min_delta_bic * prob.correlation_factor / max(n, 1)
            if scored[0][0] > ref_cost * (1.0 - need):
                return {
                    "key": spec.key(),
                    "failed": False,
                    "pruned": True,
                    "x": scored[0][1].tolist(),
                    "nfev": nfev,
                    "ci": {},
                    "corr": None,
                    "seconds": time.perf_counter() - t0,
                    "grid_spread": spread,
                    "at_bound": [False] * nf,
                }
    else:
        starts = [np.concatenate([base_u, offsets0])]
        spread = None
    best = None
    for x0 in starts:
        x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
        try:
            r = least_squares(
                fun,
                x0,
                bounds=(lo, hi),
                loss=opts.loss,
                f_scale=opts.f_scale,
                diff_step=3e-3,
                max_nfev=max_nfev or opts.max_nfev,
                x_scale="jac",
            )
        except Exception:  # noqa: BLE001 - a failed start is skipped, others remain
            continue
        if best is None or r.cost < best.cost:
            best = r
        # at the noise already (soft-l1 cost of pure noise ~ 0.49 per sample): the other
        # starts cannot do better
        if best.cost < 0.55 * len(best.fun):
            break
    if best is None:
        return {"key": spec.key(), "failed": True, "seconds": time.perf_counter() - t0}
    # second stage: a finer finite-difference step from the best solution (a well-measured
    # parameter's valley can be narrower than the first stage's step)
    try:
        r2 = least_squares(
            fun,
            np.clip(best.x, lo + 1e-12, hi - 1e-12),
            bounds=(lo, hi),
            loss=opts.loss,
            f_scale=opts.f_scale,
            diff_step=3e-4,
            max_nfev=max(10, opts.max_nfev // 2),
            x_scale="jac",
        )
        if r2.cost < best.cost:
            best = r2
    except Exception:  # noqa: BLE001 - keep the first stage's solution
        pass
    x = best.x
    ci, corr = confidence_intervals(best.jac, best.fun, x, free, prob.correlation_factor)
    return {
        "key": spec.key(),
        "x": x.tolist(),
        "cost": float(best.cost),
        "nfev": nfev,
        "pruned": False,
        "ci": ci,
        "corr": corr,
        "seconds": time.perf_counter() - t0,
        "failed": False,
        "grid_spread": spread,
        "at_bound": [bool(x[i] < 1e-3 or x[i] > 1 - 1e-3) for i in range(nf)],
    }


def confidence_intervals(
    J: np.ndarray, z: np.ndarray, x: np.ndarray, free: list, correlation_factor: float
):
    """95 % intervals of the free parameters, and their correlation matrix, at a solution.

    The Gauss-Newton covariance from the Jacobian J of the residuals z, inflated by the
    correlation of the residuals; an interval is mapped through each parameter's normalised
    coordinate (an undetermined parameter gets its whole range). Returns (ci, corr): ci as
    {(effect, sensor): {param: [lo, hi]}}, corr over the effect parameters (None without)."""
    nf = len(free)
    N, k = J.shape
    s2 = float(np.sum(z**2)) / max(N - k, 1) * correlation_factor
    ci: dict[tuple[str, str | None], dict[str, list[float]]] = {}
    cov_u = None
    try:
        cov = np.linalg.pinv(J.T @ J) * s2
        cov_u = cov
    except np.linalg.LinAlgError:
        cov = None
    for i, (name, sensor, p) in enumerate(free):
        u = float(x[i])
        if cov is not None and np.isfinite(cov[i, i]) and cov[i, i] >= 0:
            su = math.sqrt(cov[i, i])
            lo_v, hi_v = p.from_u(u - 1.96 * su), p.from_u(u + 1.96 * su)
        else:
            lo_v, hi_v = p.low, p.high
        ci.setdefault((name, sensor), {})[p.name] = [lo_v, hi_v]
    corr = None
    if cov_u is not None and nf >= 1:
        d = np.sqrt(np.clip(np.diag(cov_u), 1e-300, None))
        corr = (cov_u / np.outer(d, d))[:nf, :nf].tolist()
    return ci, corr
