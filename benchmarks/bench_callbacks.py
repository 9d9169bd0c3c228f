"""Python callbacks per plant step, and their cost by system kind, for the lean hierarchy and
the Python reference hierarchy of the same scenario, measured back to back.

A callback is a call from Drake's C++ into a Python function (a LeafSystem's calc, its
derivatives, a cache entry's value producer, the simulator's monitor): cProfile records it
as a call whose caller is a built-in. Its cost is the time spent in it and below, including
any C++ it calls back (a plant Jacobian, say). The figures come from cProfile and carry its
overhead (roughly 1 µs per Python function call), so they are for comparing kinds and the two
hierarchies with each other, not absolute wall times; ``drake-hds bench`` gives those. The C++
SymbolicVectorSystems of the lean hierarchy make no callbacks; they are timed one by one.

    python3 benchmarks/bench_callbacks.py [--scenario undisturbed] [--duration 1.0] [--json]
        [--set key=value ...]
"""

import argparse
import cProfile
import dataclasses
import json
import pstats
import time
from collections import defaultdict

from drake_hds.scenario import build_scenario_diagram, load_scenario, simulate

#: (module path fragment, function name prefix or None) -> kind, first match wins.
KINDS = (
    ("primitives/movement_primitive.py", "DoCalcTimeDerivatives", "MP derivatives"),
    ("primitives/movement_primitive.py", None, "MP outputs"),
    ("primitives/attractor.py", None, "MP outputs"),
    ("primitives/hand.py", "_calc_grasp_force", "grasp-force sensor"),
    ("primitives/hand.py", None, "MP outputs"),
    ("primitives/dmp.py", None, "MP outputs"),
    ("neural/activation_dynamics.py", None, "ADs"),
    ("primitives/task_coordinates.py", None, "task coordinates"),
    ("skills/builder.py", "_calc", "combiners and situation"),
    ("skills/builder.py", None, "combiners and situation"),
    ("control/task_space_inverse_dynamics.py", None, "controller"),
    ("scenario.py", None, "monitor and root activation"),
)


def _kind(filename: str, function: str) -> str:
    for fragment, prefix, kind in KINDS:
        if fragment in filename and (prefix is None or function.startswith(prefix)):
            return kind
    return "other Python"


def measure(scenario) -> dict:
    built = build_scenario_diagram(scenario, meshcat=None, log_signals=False)
    profiler = cProfile.Profile()
    profiler.enable()
    _, wall, error = simulate(built)
    profiler.disable()
    if error is not None:
        raise error
    steps = scenario.duration / scenario.plant_config.time_step
    stats = pstats.Stats(profiler).stats
    calls, cost = defaultdict(int), defaultdict(float)
    advance = 0.0
    for (filename, _, function), (_, _, tottime, cumtime, callers) in stats.items():
        if filename == "~":
            if "AdvanceTo" in function:
                advance = cumtime
            if "AdvanceTo" in function or ".Eval" in function or function.endswith("Eval}"):
                continue  # C++ framework and C++ systems: the rest
            # Other built-ins (plant kinematics, numpy) count for the kind that calls them.
            for (caller_file, _, caller_function), edge in callers.items():
                if caller_file != "~":
                    cost[_kind(caller_file, caller_function)] += edge[2]
            continue
        kind = _kind(filename, function)
        cost[kind] += tottime
        # A callback: a call from C++ (a built-in caller).
        calls[kind] += sum(edge[0] for (f, _, _), edge in callers.items() if f == "~")
    python_total = sum(cost.values())
    per_step = {
        kind: {"callbacks": calls[kind] / steps, "us": 1e6 * cost[kind] / steps}
        for kind in sorted(calls, key=lambda k: -cost[k])
    }
    return {
        "hierarchy": scenario.hierarchy,
        "steps": steps,
        "python_callbacks_per_step": sum(calls.values()) / steps,
        "python_us_per_step": 1e6 * python_total / steps,
        "rest_us_per_step": 1e6 * (advance - python_total) / steps,
        "profiled_wall_ms_per_step": 1e3 * wall / steps,
        "by_kind": per_step,
    }


def symbolic_costs(scenario, repeats: int = 5, count: int = 300) -> dict:
    """µs per evaluation of the lean hierarchy's C++ systems, by kind, each timed on its own
    context with its inputs fixed at the start state (no upstream evaluation): what the
    SymbolicVectorSystems themselves cost, without the diagram's wiring."""
    from drake_hds.scenario import initialize_context

    built = build_scenario_diagram(scenario, meshcat=None, log_signals=False)
    hierarchy = built.hierarchy
    root = built.diagram.CreateDefaultContext()
    initialize_context(scenario, built.scene, root)
    hierarchy.InitializeState(root)
    kinds = defaultdict(lambda: [0.0, 0.0, 0])
    systems = [("MP", s) for s in hierarchy.mp_systems.values()]
    systems += [("AD", s) for s in hierarchy.ad_systems.values()]
    for kind, system in systems:
        live = system.GetMyContextFromRoot(root)
        context = system.CreateDefaultContext()
        context.SetContinuousState(live.get_continuous_state_vector().CopyToVector())
        system.get_input_port().FixValue(context, system.get_input_port().Eval(live))
        best = [1e9, 1e9]
        for _ in range(repeats):
            for j, call in enumerate((
                lambda s=system, c=context: s.EvalTimeDerivatives(c),
                lambda s=system, c=context: s.get_output_port().Eval(c),
            )):
                start = time.perf_counter()
                for i in range(count):
                    context.SetTime(i * 1e-3)  # invalidates the output's cache
                    call()
                best[j] = min(best[j], (time.perf_counter() - start) / count)
        kinds[kind][0] += 1e6 * best[0]
        kinds[kind][1] += 1e6 * best[1]
        kinds[kind][2] += 1
    return {k: {"systems": v[2], "derivatives_us": v[0], "outputs_us": v[1]}
            for k, v in kinds.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="undisturbed")
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--set", action="append", default=[], dest="overrides")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, args.overrides)
    scenario = dataclasses.replace(scenario, duration=args.duration)
    results = [
        measure(dataclasses.replace(scenario, hierarchy=kind, controller_period=0.0))
        for kind in ("python", "lean")
    ]
    symbolic = symbolic_costs(dataclasses.replace(scenario, hierarchy="lean"))
    if args.json:
        print(json.dumps({"profiles": results, "lean_symbolic_systems": symbolic}, indent=2))
        return
    for r in results:
        print(f"{r['hierarchy']} hierarchy, {r['steps']:.0f} plant steps (profiled):")
        print(f"  Python callbacks per step {r['python_callbacks_per_step']:.1f}, "
              f"{r['python_us_per_step']:.0f} µs per step in Python, "
              f"{r['rest_us_per_step']:.0f} µs in the rest (plant, C++ systems, dispatch)")
        for kind, f in r["by_kind"].items():
            print(f"    {kind:30s} {f['callbacks']:6.1f} callbacks  {f['us']:7.0f} µs")
    print("lean hierarchy's SymbolicVectorSystems, each on its own (all of a kind, per "
          "evaluation, including ~1 µs of Python call each):")
    for kind, f in symbolic.items():
        print(f"    {kind}: {f['systems']} systems, derivatives {f['derivatives_us']:.0f} µs, "
              f"outputs {f['outputs_us']:.0f} µs")


if __name__ == "__main__":
    main()
