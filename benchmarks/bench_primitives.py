"""Cost of the movement primitives: derivative and output evaluation per MP, in microseconds.

Each figure is the median over repeats of the mean over N evaluations, with the context's
continuous state changed before every evaluation so that Drake's caches recompute (the
attractors' task_command depends on the task state, not on the MP's state, so for them that
figure is a cache hit). ``step_us`` is what one simulation step costs an MP: the state and
the ``task_state`` input both change, then the derivatives and every output the hierarchy
reads (task_command, command_weight, goal_distance, responsibility, prediction_error) are
evaluated. The baseline is a trivial Python LeafSystem (xdot = u), measured in the same run,
so that the ratios do not depend on the machine.

    python3 benchmarks/bench_primitives.py [--n 2000] [--repeats 5] [--json]
"""

import argparse
import json
import time

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_hds.primitives import (
    DmpPrimitive,
    FingersClosePrimitive,
    FingersConfig,
    LinearAttractorConfig,
    LinearAttractorPrimitive,
    OrientationAttractorConfig,
    OrientationAttractorPrimitive,
    fit_dmp,
)


class _Baseline(LeafSystem):
    """xdot = u, y = x: the cheapest Python system with the same kind of ports."""

    def __init__(self, n):
        super().__init__()
        self._u = self.DeclareVectorInputPort("u", n)
        self.DeclareContinuousState(n)
        self.DeclareVectorOutputPort(
            "y",
            n,
            lambda c, o: o.SetFromVector(c.get_continuous_state_vector().value()),
            prerequisites_of_calc={self.xc_ticket()},
        )

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector(self._u.Eval(context))


def _time_per_call(context, x0, fn, n, repeats):
    rng = np.random.default_rng(0)
    perturbations = 1e-6 * rng.standard_normal((n, x0.size))
    means = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(n):
            context.SetContinuousState(x0 + perturbations[k])
            fn()
        means.append((time.perf_counter() - start) / n)
    # The cost of SetContinuousState alone, to subtract.
    start = time.perf_counter()
    for k in range(n):
        context.SetContinuousState(x0 + perturbations[k])
    overhead = (time.perf_counter() - start) / n
    return 1e6 * (float(np.median(means)) - overhead)


def _time_per_step(mp, context, x0, task_state0, n, repeats):
    """Mean cost of one step's evaluations, with the state and the task state changed."""
    rng = np.random.default_rng(1)
    dx = 1e-6 * rng.standard_normal((n, x0.size))
    dtask = 1e-6 * rng.standard_normal((n, task_state0.size))
    task_port = mp.get_task_state_input_port()
    ports = [
        mp.get_task_command_output_port(),
        mp.get_command_weight_output_port(),
        mp.get_goal_distance_output_port(),
        mp.get_responsibility_output_port(),
        mp.get_prediction_error_output_port(),
    ]

    def setters(k):
        context.SetContinuousState(x0 + dx[k])
        task_port.FixValue(context, task_state0 + dtask[k])

    means = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(n):
            setters(k)
            mp.EvalTimeDerivatives(context)
            for port in ports:
                port.Eval(context)
        means.append((time.perf_counter() - start) / n)
    start = time.perf_counter()
    for k in range(n):
        setters(k)
    overhead = (time.perf_counter() - start) / n
    return 1e6 * (float(np.median(means)) - overhead)


def _primitives():
    n = 3
    attractor = LinearAttractorPrimitive(LinearAttractorConfig(name="attractor", goal=[0.1] * n))
    t = np.linspace(0, 1, 201)
    s = t
    demo = np.stack([(10 * s**3 - 15 * s**4 + 6 * s**5) * (k + 1) * 0.1 for k in range(n)], 1)
    dmp = DmpPrimitive(fit_dmp(t, demo, num_basis=30, name="dmp"))
    close = FingersClosePrimitive(FingersConfig(name="fingers_close", goal=[1.5] * n))
    orientation = OrientationAttractorPrimitive(
        OrientationAttractorConfig(name="orientation", goal=[0.9, 0.1, 0.3, 0.2])
    )
    return {
        "linear_attractor": attractor,
        "orientation": orientation,
        "dmp_30_basis": dmp,
        "fingers_close": close,
    }


def run(n: int, repeats: int) -> dict:
    results = {}
    baseline = _Baseline(3)
    context = baseline.CreateDefaultContext()
    baseline.get_input_port().FixValue(context, np.ones(3))
    x0 = np.zeros(3)
    base_deriv = _time_per_call(
        context, x0, lambda: baseline.EvalTimeDerivatives(context), n, repeats
    )
    base_output = _time_per_call(
        context, x0, lambda: baseline.get_output_port().Eval(context), n, repeats
    )
    results["baseline"] = {"derivatives_us": base_deriv, "output_us": base_output}
    for name, mp in _primitives().items():
        context = mp.CreateDefaultContext()
        mp.get_activation_input_port().FixValue(context, [0.7])
        y = np.array([1.0, 0.0, 0.0, 0.0]) if mp.num_y == 4 else np.zeros(mp.num_y)
        task_state0 = np.r_[y, 0.1 * np.ones(mp.num_ydot)]
        mp.get_task_state_input_port().FixValue(context, task_state0)
        if isinstance(mp, FingersClosePrimitive):
            mp.get_grasp_force_input_port().FixValue(context, [2.0])
        x0 = context.get_continuous_state_vector().CopyToVector()
        entry = {
            "derivatives_us": _time_per_call(
                context, x0, lambda mp=mp, c=context: mp.EvalTimeDerivatives(c), n, repeats
            )
        }
        for port in (
            mp.get_task_command_output_port(),
            mp.get_goal_distance_output_port(),
            mp.get_responsibility_output_port(),
            mp.get_prediction_error_output_port(),
        ):
            entry[f"{port.get_name()}_us"] = _time_per_call(
                context, x0, lambda p=port, c=context: p.Eval(c), n, repeats
            )
        entry["step_us"] = _time_per_step(mp, context, x0, task_state0, n, repeats)
        entry["derivatives_vs_baseline"] = entry["derivatives_us"] / base_deriv
        entry["step_vs_baseline"] = entry["step_us"] / base_deriv
        results[name] = entry
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="evaluations per repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args()
    results = run(args.n, args.repeats)
    if args.json:
        print(json.dumps(results, indent=2))
        return
    base = results.pop("baseline")
    print(
        f"baseline (xdot = u): derivatives {base['derivatives_us']:.2f} us, "
        f"output {base['output_us']:.2f} us"
    )
    keys = list(results["linear_attractor"])
    width = max(len(k) for k in keys) + 2
    print(f"{'primitive':<18}" + "".join(f"{k:>{width}}" for k in keys))
    for name, entry in results.items():
        print(f"{name:<18}" + "".join(f"{entry[k]:>{width}.2f}" for k in keys))


if __name__ == "__main__":
    main()
