"""Cost of the movement primitives, Python LeafSystem vs C++ SymbolicVectorSystem, in us.

Each primitive kind is built as its Python LeafSystem and as the SymbolicVectorSystem of
``MakeSymbolicSystem`` (the same equations, evaluated in C++). Each figure is the least over
repeats (the one least disturbed by other load) of the mean over N evaluations, with the
context's continuous state changed before every evaluation so that Drake's caches recompute,
less the cost of that change alone:

- ``deriv``: EvalTimeDerivatives;
- ``output``: every output the symbolic system's one output port carries (Python: the
  task_command, command_weight, goal_distance, responsibility, prediction_error and state
  ports; symbolic: its output port once). The attractors' Python task_command depends on the
  task state, not on the state, so there it is a cache hit;
- ``step``: one simulation step of an MP: the state and the task state both change, then the
  derivatives and the outputs a hierarchy reads are evaluated (Python: the five signal
  ports; symbolic: the output port).

The baseline is a trivial Python LeafSystem (xdot = u), measured in the same run, so that
ratios do not depend on the machine.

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
    FingersOpenPrimitive,
    GaussianMixtureResponsibility,
    LinearAttractorConfig,
    LinearAttractorPrimitive,
    OrientationAttractorConfig,
    OrientationAttractorPrimitive,
    SigmoidResponsibility,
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


def _median_us(run, setter, n, repeats):
    """Least over repeats of the mean cost of run() after setter(k), less setter alone."""
    means = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(n):
            setter(k)
            run()
        means.append((time.perf_counter() - start) / n)
    overheads = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(n):
            setter(k)
        overheads.append((time.perf_counter() - start) / n)
    return 1e6 * (min(means) - min(overheads))


def _state_setter(context, x0, n, seed=0):
    dx = 1e-6 * np.random.default_rng(seed).standard_normal((n, x0.size))
    return lambda k: context.SetContinuousState(x0 + dx[k])


def _primitives():
    n = 3
    t = np.linspace(0, 1, 201)
    demo = np.stack([(10 * t**3 - 15 * t**4 + 6 * t**5) * (k + 1) * 0.1 for k in range(n)], 1)
    gmm = GaussianMixtureResponsibility(
        centers=[[0.6, 0.0, 0.3], [0.4, 0.4, 0.2]], widths=[[0.2, 0.3, 0.15], [0.1] * 3]
    )
    upright = SigmoidResponsibility(direction=[0.0, 0.0, 1.0], threshold=0.7)
    goal_q = [0.9, 0.1, 0.3, 0.2]
    return {
        "linear": LinearAttractorPrimitive(LinearAttractorConfig(name="linear", goal=[0.1] * n)),
        "linear_latched": LinearAttractorPrimitive(
            LinearAttractorConfig(name="latched", goal=[0.0, 0.0, 0.18], goal_reference="latched")
        ),
        "linear_gmm": LinearAttractorPrimitive(
            LinearAttractorConfig(name="gmm", goal=[0.1] * n, responsibility=gmm)
        ),
        "orientation": OrientationAttractorPrimitive(
            OrientationAttractorConfig(name="orientation", goal=goal_q, responsibility=upright)
        ),
        "orient_latched_id": OrientationAttractorPrimitive(
            OrientationAttractorConfig(name="orient_latched", goal_reference="latched")
        ),
        "orient_latched_goal": OrientationAttractorPrimitive(
            OrientationAttractorConfig(name="orient_goal", goal=goal_q, goal_reference="latched")
        ),
        "fingers_open": FingersOpenPrimitive(FingersConfig(name="fingers_open", goal=[0.0] * n)),
        "fingers_close": FingersClosePrimitive(FingersConfig(name="fingers_close", goal=[1.5] * n)),
        "dmp_30_basis": DmpPrimitive(fit_dmp(t, demo, num_basis=30, name="dmp")),
    }


def _inputs(mp):
    """Task state, situation and extra inputs of the measurement, by name."""
    if mp.num_y == 4:  # a unit quaternion, about 1 rad from the goals
        y = np.array([0.8, 0.2, -0.3, 0.5]) / np.linalg.norm([0.8, 0.2, -0.3, 0.5])
    else:
        y = 0.3 * np.ones(mp.num_y)
    inputs = {"task_state": np.r_[y, 0.1 * np.ones(mp.num_ydot)]}
    situation = mp.get_situation_input_port()
    if situation is not None:
        inputs["situation"] = np.linspace(0.2, 0.8, situation.size())
    if isinstance(mp, FingersClosePrimitive):
        inputs["grasp_force"] = np.array([2.0])
    return inputs


def _measure_python(mp, inputs, n, repeats):
    context = mp.CreateDefaultContext()
    mp.get_activation_input_port().FixValue(context, [0.7])
    for name, value in inputs.items():
        mp.GetInputPort(name).FixValue(context, value)
    y = inputs["task_state"][: mp.num_y]
    extra = {k: v for k, v in inputs.items() if k == "grasp_force"}
    x0 = mp.InitialState(y, extra) + 1e-3
    set_state = _state_setter(context, x0, n)
    signals = [
        mp.get_task_command_output_port(),
        mp.get_command_weight_output_port(),
        mp.get_goal_distance_output_port(),
        mp.get_responsibility_output_port(),
        mp.get_prediction_error_output_port(),
    ]
    outputs = [*signals, mp.get_state_output_port()]

    def eval_outputs():
        for port in outputs:
            port.Eval(context)

    def step():
        mp.EvalTimeDerivatives(context)
        for port in signals:
            port.Eval(context)

    task_port = mp.get_task_state_input_port()
    task0 = inputs["task_state"]
    dtask = 1e-6 * np.random.default_rng(1).standard_normal((n, task0.size))

    def set_state_and_task(k):
        set_state(k)
        task_port.FixValue(context, task0 + dtask[k])

    return {
        "deriv": _median_us(lambda: mp.EvalTimeDerivatives(context), set_state, n, repeats),
        "output": _median_us(eval_outputs, set_state, n, repeats),
        "step": _median_us(step, set_state_and_task, n, repeats),
    }


def _measure_symbolic(mp, inputs, n, repeats):
    sp = mp.MakeSymbolicSystem(1)
    system = sp.system
    context = system.CreateDefaultContext()
    u0 = np.zeros(sp.num_inputs)
    u0[sp.activation] = 0.7
    for name, value in inputs.items():
        u0[sp.input_slice(name)] = value
    input_port = system.get_input_port()
    input_port.FixValue(context, u0)
    y = inputs["task_state"][: mp.num_y]
    extra = {k: v for k, v in inputs.items() if k == "grasp_force"}
    x0 = mp.InitialState(y, extra) + 1e-3
    set_state = _state_setter(context, x0, n)
    output = system.get_output_port()
    du = np.zeros((n, u0.size))
    du[:, sp.task_state] = 1e-6 * np.random.default_rng(1).standard_normal(
        (n, sp.task_state.stop - sp.task_state.start)
    )

    def set_state_and_task(k):
        set_state(k)
        input_port.FixValue(context, u0 + du[k])

    def step():
        system.EvalTimeDerivatives(context)
        output.Eval(context)

    return {
        "deriv": _median_us(lambda: system.EvalTimeDerivatives(context), set_state, n, repeats),
        "output": _median_us(lambda: output.Eval(context), set_state, n, repeats),
        "step": _median_us(step, set_state_and_task, n, repeats),
    }


def run(n: int, repeats: int) -> dict:
    baseline = _Baseline(3)
    context = baseline.CreateDefaultContext()
    baseline.get_input_port().FixValue(context, np.ones(3))
    set_state = _state_setter(context, np.zeros(3), n)
    output = baseline.get_output_port()
    results = {
        "baseline": {
            "deriv": _median_us(
                lambda: baseline.EvalTimeDerivatives(context), set_state, n, repeats
            ),
            "output": _median_us(lambda: output.Eval(context), set_state, n, repeats),
        }
    }
    for name, mp in _primitives().items():
        inputs = _inputs(mp)
        results[name] = {
            "python": _measure_python(mp, inputs, n, repeats),
            "symbolic": _measure_symbolic(mp, inputs, n, repeats),
        }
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
        f"baseline Python system (xdot = u): derivatives {base['deriv']:.2f} us, "
        f"output {base['output']:.2f} us"
    )
    columns = [
        (f"{label} {what}", kind, what)
        for what in ("deriv", "output", "step")
        for label, kind in (("py", "python"), ("svs", "symbolic"))
    ]
    print(f"{'us per call':<20}" + "".join(f"{label:>12}" for label, _, _ in columns))
    for name, entry in results.items():
        print(f"{name:<20}" + "".join(f"{entry[k][w]:>12.2f}" for _, k, w in columns))


if __name__ == "__main__":
    main()
