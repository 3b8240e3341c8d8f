"""P_coll models on hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.stats import chi2, ncx2

from planner.limits import ScoringParams
from planner.risk import (
    log10_p_coll_gaussian,
    max_p_coll,
    p_coll_gaussian,
    p_coll_seed,
    required_separation_m,
)

DEFAULTS = ScoringParams()


def test_seed_model_is_eta_at_d_safe_and_eta_e_to_minus_half_one_sigma_beyond():
    p = ScoringParams(eta=0.8, d_safe_m=1.2, sigma_m=0.25)
    assert p_coll_seed(1.2, p) == pytest.approx(0.8)
    assert p_coll_seed(1.2 + 0.25, p) == pytest.approx(0.8 * math.exp(-0.5))
    assert p_coll_seed(1.2 + 0.5, p) == pytest.approx(0.8 * math.exp(-2.0))


def test_seed_model_is_capped_so_a_crash_is_never_safer_than_a_near_miss():
    d = np.array([0.0, 0.3, 0.99, 1.0, 1.2, 1.5, 3.0])
    p = p_coll_seed(d, DEFAULTS)
    assert p[0] == p[1] == p[2] == p[3] == DEFAULTS.eta
    assert np.all(np.diff(p) <= 0)


def test_design_claim_a_pair_must_stay_about_1_65_m_apart_to_meet_epsilon():
    need = required_separation_m(DEFAULTS)
    assert need == pytest.approx(1.65, abs=0.01)
    assert p_coll_seed(need, DEFAULTS) == pytest.approx(DEFAULTS.epsilon, rel=1e-6)
    assert p_coll_seed(need + 0.01, DEFAULTS) < DEFAULTS.epsilon < p_coll_seed(need - 0.01,
                                                                               DEFAULTS)


def test_required_separation_is_d_safe_when_eta_already_meets_epsilon():
    p = ScoringParams(eta=1e-10, epsilon=1e-9)
    assert required_separation_m(p) == p.d_safe_m


def _s2(p: ScoringParams) -> float:
    return 2.0 * p.sigma_pos_m ** 2


def test_gaussian_model_at_zero_distance_is_the_central_chi_square():
    expect = chi2.cdf((2 * DEFAULTS.drone_radius_m) ** 2 / _s2(DEFAULTS), df=3)
    assert p_coll_gaussian(0.0, DEFAULTS) == pytest.approx(expect)
    assert expect > 0.999  # two drones at the same place with 2 cm errors: almost sure


@pytest.mark.parametrize("d", [0.1, 0.3, 0.35, 0.45, 0.6])
def test_gaussian_model_is_the_ncx2_formula_of_the_design(d):
    s2 = _s2(DEFAULTS)
    expect = ncx2.cdf((2 * DEFAULTS.drone_radius_m) ** 2 / s2, df=3, nc=d * d / s2)
    assert p_coll_gaussian(d, DEFAULTS) == pytest.approx(expect, rel=1e-9)


def _log10_by_quadrature(d: float, p: ScoringParams) -> float:
    """log10 P(|rel| < 2r) from the radial density of a 3-D Gaussian offset by d, integrated
    numerically with the integrand scaled by its peak (so the deep tail is representable)."""
    s, reach = math.sqrt(_s2(p)), 2 * p.drone_radius_m
    peak = -((reach - d) ** 2) / (2 * s * s)

    def density_scaled(rho: float) -> float:
        a = -((rho - d) ** 2) / (2 * s * s) - peak
        b = -((rho + d) ** 2) / (2 * s * s) - peak
        return rho / (d * s * math.sqrt(2 * math.pi)) * (math.exp(a) - math.exp(b))

    value, _ = quad(density_scaled, 0.0, reach, points=[reach], epsabs=0, epsrel=1e-12,
                    limit=200)
    return (math.log(value) + peak) / math.log(10)


@pytest.mark.parametrize("d", [0.5, 0.8, 1.0, 1.5])
def test_gaussian_model_deep_tail_matches_quadrature(d):
    assert float(log10_p_coll_gaussian(d, DEFAULTS)) == pytest.approx(
        _log10_by_quadrature(d, DEFAULTS), abs=1e-6)


def test_gaussian_model_at_one_metre_is_tiny_but_not_zero_in_log_space():
    log10_p = float(log10_p_coll_gaussian(1.0, DEFAULTS))
    assert -140 < log10_p < -130  # 1 m apart with 2 cm errors: about 1e-135
    assert p_coll_gaussian(1.0, DEFAULTS) == pytest.approx(10 ** log10_p)
    assert p_coll_gaussian(5.0, DEFAULTS) == 0.0  # below the float64 floor
    assert np.isfinite(log10_p_coll_gaussian(5.0, DEFAULTS))


def test_gaussian_model_decreases_smoothly_with_distance():
    d = np.linspace(0.0, 3.0, 601)
    log_p = log10_p_coll_gaussian(d, DEFAULTS)
    assert np.all(np.isfinite(log_p))
    assert np.all(np.diff(log_p) < 1e-12)
    # no jump where the computation switches from scipy's ncx2 to the closed form
    assert np.abs(np.diff(log_p, 2)).max() < 1.0


def test_max_p_coll_is_set_by_the_closest_pair_and_judged_against_epsilon():
    risk = max_p_coll(np.array([1.9, 1.2, 3.0]), np.array([0, 2, 4]), np.array([1, 3, 5]),
                      DEFAULTS)
    assert risk.pair == (2, 3)
    assert risk.d_min_m == 1.2
    assert risk.p_coll == pytest.approx(math.exp(-(0.2 ** 2) / (2 * 0.1 ** 2)))
    assert not risk.ok
    safe = max_p_coll(np.array([1.9, 2.5]), np.array([0, 1]), np.array([1, 2]), DEFAULTS)
    assert safe.ok and safe.pair == (0, 1)
    assert safe.p_coll_gaussian == pytest.approx(float(p_coll_gaussian(1.9, DEFAULTS)))


def test_max_p_coll_without_pairs_is_zero_and_passes():
    risk = max_p_coll(np.zeros(0), np.zeros(0, int), np.zeros(0, int), DEFAULTS)
    assert risk.p_coll == 0.0 and risk.ok and risk.pair == (-1, -1)
