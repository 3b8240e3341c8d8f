"""Collision probability P_coll of a pair from its minimum distance (DESIGN.md, "Scoring").

Two models, both functions of the continuous minimum distance ``d_min`` (metres):

* **Seed model** (capped): ``eta`` for ``d_min <= d_safe``, else
  ``eta * exp(-(d_min - d_safe)^2 / (2 sigma^2))``.  The seed writes the Gaussian without the
  cap, which would rate a head-on crash (d = 0) safer than a near miss at d_safe; we cap it.
* **Gaussian position error**: each drone's position error is N(0, sigma_pos^2) per axis and
  independent, so the relative error has variance ``s^2 = 2 sigma_pos^2`` per axis and
  ``P(|rel| < 2r) = ncx2.cdf((2r)^2 / s^2, df=3, nc=d^2 / s^2)`` (``scipy.special.chndtr``, the
  function ``scipy.stats.ncx2.cdf`` evaluates, without importing scipy.stats: a second of
  start-up for every server and grader process).  Deep in the tail (below 1e-60, where it
  underflows early) the exact 3-D closed form is evaluated in log
  space; :func:`log10_p_coll_gaussian` stays finite there, :func:`p_coll_gaussian` reaches
  the float64 floor (0.0 below about 1e-308; far below any epsilon, so pass/fail holds).

Requirement: ``max P_coll < epsilon``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import chdtr, chndtr, erfcx

from planner.limits import ScoringParams

DEFAULT_PARAMS = ScoringParams()

#: What the report says about the seed model's cap.
SEED_CAP_NOTE = ("seed model capped: P_coll = eta for d_min <= d_safe, "
                 "eta * exp(-(d_min - d_safe)^2 / (2 sigma^2)) above")


def p_coll_seed(d_min_m: np.ndarray | float, params: ScoringParams = DEFAULT_PARAMS) -> np.ndarray:
    """Seed-model P_coll (capped at eta) for minimum distances in metres; same shape out."""
    d = np.asarray(d_min_m, dtype=np.float64)
    excess = np.maximum(d - params.d_safe_m, 0.0)
    return params.eta * np.exp(-(excess ** 2) / (2.0 * params.sigma_m ** 2))


def log10_p_coll_gaussian(d_min_m: np.ndarray | float,
                          params: ScoringParams = DEFAULT_PARAMS) -> np.ndarray:
    """log10 of :func:`p_coll_gaussian`, finite far below the float64 floor (1e-308).

    The non-central chi-square CDF (``scipy.special.chndtr``) is used while it is above 1e-60
    (it is accurate there); deeper in the tail it underflows early, so the exact closed form
    of the 3-D non-central chi distribution is used instead, in log space:
    ``P = Phi(-x1) - Phi(-x2) - (s/d) (phi(x1) - phi(x2))``, ``x1 = (d - 2r)/s``,
    ``x2 = (d + 2r)/s`` (see :func:`_log_tail`)."""
    d = np.atleast_1d(np.asarray(d_min_m, dtype=np.float64))
    s = np.sqrt(2.0) * params.sigma_pos_m
    reach = 2.0 * params.drone_radius_m
    nc = (d / s) ** 2
    with np.errstate(under="ignore", divide="ignore", invalid="ignore"):
        # with nc = 0 it is the central chi-square; chndtr wants nc > 0.
        direct = np.where(nc > 0, chndtr((reach / s) ** 2, 3, np.maximum(nc, 1e-300)),
                          chdtr(3, (reach / s) ** 2))
        out = np.log10(direct)
        tail = (direct < 1e-60) & (d > reach)
        if tail.any():
            out[tail] = _log_tail(d[tail], reach, s) / np.log(10.0)
    return out.reshape(np.shape(d_min_m))


def _log_tail(d: np.ndarray, reach: float, s: float) -> np.ndarray:
    """ln P for d > reach from the closed form ``P = phi(x1) b(x1) - phi(x2) b(x2)``,
    ``b(x) = M(x) - s/d`` with ``M`` the Mills ratio, factored as
    ``phi(x1) * (b(x1) - exp(-2 d reach / s^2) * b(x2))`` so nothing underflows."""
    x1, x2 = (d - reach) / s, (d + reach) / s

    def bracket(x: np.ndarray) -> np.ndarray:
        return np.sqrt(np.pi / 2.0) * erfcx(x / np.sqrt(2.0)) - s / d

    inner = bracket(x1) - np.exp(-2.0 * d * reach / s ** 2) * bracket(x2)
    return -0.5 * x1 ** 2 - 0.5 * np.log(2.0 * np.pi) + np.log(inner)


def p_coll_gaussian(d_min_m: np.ndarray | float,
                    params: ScoringParams = DEFAULT_PARAMS) -> np.ndarray:
    """Probability that two drones with independent Gaussian position errors (std sigma_pos
    per axis each) whose nominal positions are d_min metres apart actually touch (|rel| < 2r).
    Values below the float64 floor (about 1e-308) are 0.0; use
    :func:`log10_p_coll_gaussian` for their exponent."""
    with np.errstate(under="ignore"):
        return np.power(10.0, log10_p_coll_gaussian(d_min_m, params))


def required_separation_m(params: ScoringParams = DEFAULT_PARAMS) -> float:
    """The distance a pair must keep for the seed model to meet epsilon (metres):
    ``d_safe + sigma * sqrt(2 ln(eta / epsilon))`` (``d_safe`` when eta < epsilon already)."""
    ratio = params.eta / params.epsilon
    return params.d_safe_m + params.sigma_m * float(np.sqrt(2.0 * np.log(ratio))) if ratio > 1 \
        else params.d_safe_m


@dataclass(frozen=True)
class MaxPColl:
    """The riskiest pair under both models and the pass/fail verdict (seed model < epsilon)."""

    p_coll: float
    p_coll_gaussian: float
    pair: tuple[int, int]
    d_min_m: float
    ok: bool


def max_p_coll(d_min_m: np.ndarray, i: np.ndarray, j: np.ndarray,
               params: ScoringParams = DEFAULT_PARAMS) -> MaxPColl:
    """The largest P_coll over pairs (i[k], j[k]) with minimum distances d_min_m[k].

    Both models decrease with distance, so the riskiest pair is the closest one.  With no pairs
    at all (fewer than two drones) the risk is 0 and the show passes."""
    d = np.asarray(d_min_m, dtype=np.float64)
    if d.size == 0 or not np.isfinite(d).any():
        return MaxPColl(0.0, 0.0, (-1, -1), float("inf"), True)
    k = int(np.nanargmin(d))
    p = float(p_coll_seed(d[k], params))
    return MaxPColl(p, float(p_coll_gaussian(d[k], params)), (int(i[k]), int(j[k])),
                    float(d[k]), p < params.epsilon)
