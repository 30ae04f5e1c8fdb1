"""The noise floor of a measured channel, from its own samples (no model).

``noise_floor`` / ``noise_estimate``: the noise std (and its autocorrelation) of a channel
robust to the signal it carries; ``adc_step``: the channel's resolution.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import chi2


def noise_floor(
    values: np.ndarray,
    window: int = 32,
    max_lag: int = 6,
    degree: int = 5,
    truncate: float = 0.995,
    stride: int | None = 16,
    rounds: int = 4,
) -> float:
    """Noise std of a channel from its own samples (no model): robust to the signal.

    The samples are cut into windows of ``window`` (overlapping by ``window - stride``); a
    quintic is fitted and removed in each (smooth signals vanish, including a ringing of a
    few cycles per window; edges, impacts and kinks raise a minority of windows). For noise
    of std sigma and autocorrelation rho_k, the detrended window's lag-k sums have the
    expectation sum_j s_j trace(Q S_j Q, k) (Q the detrend projector, S_j the lag-j shift
    pair, s_0 = sigma^2, s_j = sigma^2 rho_j): a linear system, solved by least squares over
    the lags whose correlation is significant (4.5 standard errors), in the windows taken for
    noise. Those windows: the detrended sum of squares of a window of noise is a weighted
    chi^2, approximated (Satterthwaite) by a scaled chi^2 of nu = (sum lambda)^2 / sum
    lambda^2 degrees of freedom (lambda the eigenvalues of Q R Q); sigma^2 is the lowest fixed
    point of "the mean of the windows below the 99.5 % point, corrected for the truncation",
    approached from below (a start at the 10 % quantile), so that a run with few quiet windows
    (a drop test, a rig that rings) is not pulled up by its many windows of signal. Windows
    that are exactly constant (a dead band, a held value) are not noise and are left out.
    The floor is at least the ADC step's q / sqrt(12) (``adc_step``): a channel whose noise is
    below its step reads constant over long stretches, but no model can match it closer.
    """
    return noise_estimate(values, window, max_lag, degree, truncate, stride, rounds)[0]


def noise_estimate(
    values: np.ndarray,
    window: int = 32,
    max_lag: int = 6,
    degree: int = 5,
    truncate: float = 0.995,
    stride: int | None = 16,
    rounds: int = 4,
) -> tuple[float, np.ndarray]:
    """(std, autocorrelation at lags 0..max_lag) of a channel's noise (see ``noise_floor``)."""
    v = np.asarray(values, dtype=float)
    sigma, rho = _noise_std(v, window, max_lag, degree, truncate, stride, rounds)
    out = np.zeros(max_lag + 1)
    out[0] = 1.0
    out[1 : len(rho)] = rho[1 : max_lag + 1]
    return max(sigma, adc_step(v) / math.sqrt(12.0)), out


def adc_step(values: np.ndarray) -> float:
    """The smallest step between distinct values of a channel (its resolution), 0 if none.

    Values equal to 1e-9 of the channel's scale count as one (a unit conversion's rounding)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) < 2:
        return 0.0
    scale = float(np.max(np.abs(v)))
    u = np.unique(v)
    gaps = np.diff(u)
    gaps = gaps[gaps > 1e-9 * scale]
    return float(gaps.min()) if len(gaps) else 0.0


def _noise_std(v, window, max_lag, degree, truncate, stride, rounds):
    white = np.ones(1)
    if len(v) < 3 * window:
        window = max(8, len(v) // 3)
    if len(v) // window < 1 or window < 8:
        return (float(np.std(v)) if len(v) > 1 else 0.0), white
    degree = min(degree, window // 4)
    K = min(max_lag, window // 4)
    x = np.linspace(-1.0, 1.0, window)
    A = np.vstack([x**d for d in range(degree + 1)]).T
    Pm = A @ np.linalg.pinv(A)
    Q = np.eye(window) - Pm
    step = stride if stride and stride < window else window
    segs = np.lib.stride_tricks.sliding_window_view(v, window)[::step]
    res = segs - segs @ Pm.T
    s2 = np.sum(res**2, axis=1)
    scale = max(float(np.max(np.abs(v))), 1e-300)
    live = s2 > window * (1e-12 * scale) ** 2
    if not live.any():
        return 0.0, white
    res, s2 = res[live], s2[live]
    QSQ = [Q @ Q] + [Q @ (np.eye(window, k=k) + np.eye(window, k=-k)) @ Q for k in range(1, K + 1)]
    T = np.array([[np.trace(M, offset=k) for M in QSQ] for k in range(K + 1)])
    use = np.argsort(s2)[: max(2, len(s2) // 4)]
    sig2: float | None = None
    for _ in range(rounds):
        q = res[use]
        c = np.array([np.mean(np.sum(q[:, : window - k] * q[:, k:], axis=1)) for k in range(K + 1)])
        thr = 4.5 / math.sqrt(q.size)
        lags = (
            [k for k in range(1, K + 1) if abs(c[k] / c[0] - T[k, 0] / T[0, 0]) > thr]
            if c[0] > 0
            else []
        )
        cols = list(range(max(lags, default=0) + 1))
        sol = np.linalg.lstsq(T[:, cols], c, rcond=None)[0]
        rho = np.zeros(K + 1)
        rho[cols] = sol / sol[0] if sol[0] > 0 else 0.0
        rho[0] = 1.0
        lam = np.linalg.eigvalsh(sum(r * m for r, m in zip(rho, QSQ)))
        lam = lam[lam > 1e-12]
        tot = float(lam.sum())
        nu = tot * tot / float(np.sum(lam * lam))
        a = tot / nu
        if sig2 is None:
            sig2 = float(np.quantile(s2, 0.1)) / (a * chi2.ppf(0.1, nu))
        cut = chi2.ppf(truncate, nu)
        mean_acc = nu * chi2.cdf(cut, nu + 2) / chi2.cdf(cut, nu)
        for _ in range(60):
            acc = s2 < a * sig2 * cut
            if not acc.any():
                break
            new = float(np.mean(s2[acc])) / (a * mean_acc)
            done = abs(new - sig2) <= 1e-10 * sig2
            sig2 = new
            if done:
                break
        acc = np.flatnonzero(s2 < a * sig2 * cut)
        if len(acc) < 2 or np.array_equal(acc, use):
            break
        use = acc
    if sig2 is None:
        raise ValueError(f"noise estimate: rounds must be >= 1, got {rounds}")
    return float(math.sqrt(max(sig2, 0.0))), rho
