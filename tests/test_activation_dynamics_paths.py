"""The float time derivatives of the activation dynamics (the compiled kernels) against the
AutoDiffXd instantiation, which runs the same kernels uncompiled.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractValue

from drake_hds.neural import ActivationDynamics, ActivationDynamicsParams


def _params(rng, n, kappa):
    W_i = rng.normal(size=(n, n))
    np.fill_diagonal(W_i, 3.6)
    return ActivationDynamicsParams(
        children=[f"c{i}" for i in range(n)],
        W_i=W_i.tolist(),
        W_g=rng.normal(size=(n, n)).tolist(),
        tau=list(rng.uniform(0.05, 0.2, n)),
        kappa=kappa,
        w_c=1.5,
    )


def _fix(system, context, values, scalar):
    """Fixes ``activation``, ``predicted_cost`` and, from ``g``, ``r``, ``p`` (N each), the
    children's signals."""
    ports = {"activation": values["activation"]}
    if "predicted_cost" in values:
        ports["predicted_cost"] = values["predicted_cost"]
    for i, name in enumerate(system.names):
        ports[f"{name}.signals"] = [values["g"][i], values["r"][i], values["p"][i]]
    for port, value in ports.items():
        value = np.asarray(value, dtype=float)
        if scalar is AutoDiffXd:
            value = np.array([AutoDiffXd(v) for v in value])
        system.GetInputPort(port).FixValue(context, value)


@pytest.mark.parametrize("kappa", [0.0, 0.3])
@pytest.mark.parametrize("with_cost", [False, True])
def test_float_derivatives_match_the_autodiff_instantiation(kappa, with_cost):
    rng = np.random.default_rng(11)
    n = 3
    ad = ActivationDynamics(_params(rng, n, kappa))
    ad_autodiff = ad.ToAutoDiffXd()
    context = ad.CreateDefaultContext()
    context_autodiff = ad_autodiff.CreateDefaultContext()
    for _ in range(10):
        x = 3.0 * rng.normal(size=2 * n)
        values = {
            "activation": [rng.random()],
            "g": rng.random(n),
            "r": rng.random(n),
            "p": rng.random(n),
        }
        if with_cost:
            values["predicted_cost"] = [3.0 * rng.random()]
        context.SetContinuousState(x)
        context_autodiff.SetContinuousState(np.array([AutoDiffXd(v) for v in x]))
        _fix(ad, context, values, float)
        _fix(ad_autodiff, context_autodiff, values, AutoDiffXd)
        expected = ExtractValue(
            ad_autodiff.EvalTimeDerivatives(context_autodiff).CopyToVector()
        ).reshape(-1)
        np.testing.assert_allclose(
            ad.EvalTimeDerivatives(context).CopyToVector(), expected, rtol=1e-12, atol=1e-12
        )


def test_float_derivatives_raise_on_a_nonfinite_input():
    from drake_hds.errors import SimulationDivergedError

    ad = ActivationDynamics(_params(np.random.default_rng(12), 2, 0.0))
    context = ad.CreateDefaultContext()
    _fix(
        ad,
        context,
        {
            "activation": [1.0],
            "g": [0.0, np.nan],
            "r": [1.0, 1.0],
            "p": [0.0, 0.0],
        },
        float,
    )
    with pytest.raises(SimulationDivergedError, match="non-finite time derivative"):
        ad.EvalTimeDerivatives(context)
