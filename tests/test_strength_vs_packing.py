"""scripts/strength_vs_packing.py: the rim share of a circle by hand, and the
fit recovering the coefficients of strengths made from them exactly."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import strength_vs_packing as svp  # noqa: E402


def test_rim_share_of_a_circle_by_hand():
    # D 50, layer 2.5 mm: 1 - (45 / 50)^2 = 0.19; D 100: 1 - 0.95^2 = 0.0975
    np.testing.assert_allclose(svp.rim_share([50.0, 100.0], 2.5), [0.19, 0.0975])


def test_fit_recovers_the_coefficients_of_exact_strengths():
    d = np.array([50.0, 50.0, 50.0, 75.0, 100.0, 100.0, 100.0])
    s = np.array([0.674, 0.668, 0.657, 0.664, 0.656, 0.653, 0.656])
    # f = 42 + 150 (s - 0.66) - 38 a_rim, and with a diameter term -2 ln(D / 75)
    f = 42.0 + 150.0 * (s - 0.66) - 38.0 * svp.rim_share(d, 2.5)
    fit = svp.fit_packing(f, s, d)
    np.testing.assert_allclose(fit.coef, [42.0, 150.0, -38.0], rtol=1e-9)
    assert fit.rms_mpa < 1e-9 and fit.n_runs == 7
    g = f - 2.0 * np.log(d / 75.0)
    fit_d = svp.fit_packing(g, s, d, diameter_term=True)
    assert fit_d.value("c_D") == pytest.approx(-2.0, rel=1e-8)
    assert fit_d.names == ("c0", "c_core", "c_rim", "c_D")


def test_fit_without_degrees_of_freedom_has_no_standard_errors():
    fit = svp.fit_packing([40.0, 41.0, 39.0], [0.66, 0.67, 0.65], [50.0, 75.0, 100.0])
    assert all(math.isnan(e) for e in fit.stderr)


def test_standard_errors_of_a_residual_orthogonal_to_the_terms():
    # four runs, three terms: add eps times the unit vector orthogonal to the
    # columns of X to exact strengths; the coefficients stay, the residual sum of
    # squares is eps^2 with one degree of freedom, so stderr = eps sqrt(diag((X'X)^-1))
    d = np.array([50.0, 50.0, 75.0, 100.0])
    s = np.array([0.674, 0.657, 0.664, 0.655])
    x = np.column_stack([np.ones(4), s - svp.CORE_REFERENCE, svp.rim_share(d, 2.5)])
    q, _ = np.linalg.qr(x, mode="complete")
    normal = q[:, 3]
    eps = 0.3
    exact = x @ np.array([42.0, 150.0, -38.0])
    fit = svp.fit_packing(exact + eps * normal, s, d)
    np.testing.assert_allclose(fit.coef, [42.0, 150.0, -38.0], rtol=1e-9)
    np.testing.assert_allclose(fit.stderr, eps * np.sqrt(np.diag(np.linalg.inv(x.T @ x))),
                               rtol=1e-9)
    assert fit.rms_mpa == pytest.approx(eps / 2.0, rel=1e-9)  # sqrt(eps^2 / 4)


def test_runs_of_one_diameter_cannot_separate_the_rim_from_the_intercept():
    with pytest.raises(ValueError, match="cannot tell the terms"):
        svp.fit_packing([36.0, 35.0, 37.0], [0.66, 0.65, 0.67], [50.0, 50.0, 50.0])
    # three diameters in four runs can carry all four terms (rank 4)
    fit = svp.fit_packing([36.0, 35.0, 37.0, 38.0], [0.66, 0.65, 0.67, 0.66],
                          [50.0, 50.0, 75.0, 100.0], diameter_term=True)
    assert fit.names[-1] == "c_D"
    with pytest.raises(ValueError):  # two diameters: 1, a_rim and ln D are dependent
        svp.fit_packing([36.0, 35.0, 37.0, 38.0], [0.66, 0.65, 0.67, 0.66],
                        [50.0, 50.0, 100.0, 100.0], diameter_term=True)
