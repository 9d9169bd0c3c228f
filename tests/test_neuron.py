"""Single-neuron math and analysis (paper Eq. 3-4, Fig. 2), against independent answers."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from drake_hds.neural.analysis import (
    NeuronParams,
    bifurcation_stimuli,
    bifurcation_stimuli_by_scan,
    neuron_fixed_points,
    responsibility_threshold,
)
from drake_hds.neural.neuron import neuron_rate, sigmoid


def test_sigmoid_matches_logistic_formula():
    u = np.linspace(-3, 3, 61)
    expected = 1.0 / (1.0 + np.exp(-5.0 * u))
    np.testing.assert_allclose(sigmoid(u, 5.0), expected, rtol=1e-12, atol=1e-15)
    # Far tails do not overflow.
    assert sigmoid(np.array([-1e4]), 5.0)[0] == 0.0


def _rate(u, s, h, w0, beta, kappa):
    return -u - kappa * u**3 + h + w0 / (1.0 + math.exp(-beta * u)) + s


@pytest.mark.parametrize("kappa", [0.0, 0.1])
@pytest.mark.parametrize("s", [-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0])
def test_fixed_points_match_brent_root_finder(s, kappa):
    neuron = NeuronParams(kappa=kappa)
    f = lambda u: _rate(u, s, neuron.h, neuron.w0, neuron.beta, kappa)  # noqa: E731
    # Independent: Brent's method on every sign change of a coarse grid.
    grid = np.linspace(-8.0123, 8, 1601)  # no grid point on a root
    values = [f(u) for u in grid]
    expected = [
        brentq(f, a, b, xtol=1e-14)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True)
        if fa * fb < 0
    ]
    points = neuron_fixed_points(neuron, s)
    np.testing.assert_allclose([p.u for p in points], expected, atol=1e-10)
    for p in points:
        # Eigenvalue of du/dt = (1/tau) dF/du, written out.
        f_u = 1.0 / (1.0 + math.exp(-neuron.beta * p.u))
        lam = (-1 - 3 * kappa * p.u**2 + neuron.w0 * neuron.beta * f_u * (1 - f_u)) / neuron.tau
        assert p.eigenvalue == pytest.approx(lam, rel=1e-9, abs=1e-9)
        assert p.stable == (lam < 0)


def test_three_fixed_points_at_zero_stimulus_near_h_and_h_plus_w0():
    points = neuron_fixed_points(NeuronParams(), 0.0)
    assert [p.stable for p in points] == [True, False, True]
    # Paper: "the two stable fixed points occur at resting level h and at h + w0".
    assert points[0].u == pytest.approx(-1.8, abs=1e-3)
    assert points[2].u == pytest.approx(1.8, abs=1e-3)
    assert points[1].u == pytest.approx(0.0, abs=1e-12)


def _closed_form_folds(h, w0, beta):
    # kappa = 0: dF/du = 0 <=> f (1 - f) = 1 / (w0 beta); then s = u - h - w0 f.
    root = math.sqrt(1 - 4 / (w0 * beta))
    folds = []
    for f in ((1 - root) / 2, (1 + root) / 2):
        u = math.log(f / (1 - f)) / beta
        folds.append(u - h - w0 * f)
    return sorted(folds)


def test_bifurcation_stimuli_match_closed_form_and_scan():
    neuron = NeuronParams()
    expected = _closed_form_folds(neuron.h, neuron.w0, neuron.beta)
    np.testing.assert_allclose(bifurcation_stimuli(neuron), expected, atol=1e-9)
    np.testing.assert_allclose(bifurcation_stimuli_by_scan(neuron), expected, atol=1e-7)
    # Paper, Section III-A: upper point destabilised below about -1, lower above about +1.
    assert expected[0] == pytest.approx(-1.0337, abs=1e-4)


def test_bifurcation_stimuli_with_cubic_term_match_scan():
    neuron = NeuronParams(kappa=0.1)
    np.testing.assert_allclose(
        bifurcation_stimuli(neuron), bifurcation_stimuli_by_scan(neuron), atol=1e-7
    )
    # The number of fixed points really changes there.
    s_lower, s_upper = bifurcation_stimuli(neuron)
    assert len(neuron_fixed_points(neuron, s_upper - 1e-3)) == 3
    assert len(neuron_fixed_points(neuron, s_upper + 1e-3)) == 1
    assert len(neuron_fixed_points(neuron, s_lower + 1e-3)) == 3
    assert len(neuron_fixed_points(neuron, s_lower - 1e-3)) == 1


def test_monostable_neuron_has_no_bifurcation():
    neuron = NeuronParams(w0=0.5)  # w0 beta < 4: F is monotonic
    assert bifurcation_stimuli(neuron) == []
    assert len(neuron_fixed_points(neuron, 0.0)) == 1
    with pytest.raises(ValueError, match="monostable"):
        responsibility_threshold(neuron)


def test_responsibility_threshold_is_about_one_half_and_hysteretic():
    neuron = NeuronParams()
    t = responsibility_threshold(neuron, a_AD=1.0, w_e=2.0, w_r=2.0)
    s_upper = _closed_form_folds(neuron.h, neuron.w0, neuron.beta)[1]
    # w_e a - w_r (1 - r) = s_upper, solved by hand.
    assert t.r == pytest.approx(1 - (2.0 - s_upper) / 2.0, abs=1e-9)
    assert t.r == pytest.approx(0.5, abs=0.02)
    assert t.stays_on_at_zero


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("tau", 0.0, "NeuronParams.tau: expected tau > 0"),
        ("beta", -1.0, "NeuronParams.beta: expected beta > 0"),
        ("kappa", -0.1, "NeuronParams.kappa: expected kappa >= 0"),
        ("h", 0.5, "NeuronParams.h: expected a resting level h < 0"),
        ("w0", float("nan"), "NeuronParams.w0: expected a finite number"),
    ],
)
def test_bad_neuron_params_raise(field, value, message):
    with pytest.raises(ValueError, match=message):
        NeuronParams(**{field: value})


def test_rate_agrees_with_formula_for_arrays():
    u = np.linspace(-3, 3, 13)
    expected = [_rate(x, 0.7, -1.8, 3.6, 5.0, 0.1) for x in u]
    np.testing.assert_allclose(
        neuron_rate(u, 0.7, h=-1.8, w0=3.6, beta=5.0, kappa=0.1), expected, rtol=1e-13
    )
