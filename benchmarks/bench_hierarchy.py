"""Cost of the whole skill hierarchy against the plant alone, repeated, as the median ratio.

Each repeat is one ``drake_hds.bench.run_bench`` (the plant alone, then the full hierarchy,
back to back on the same scenario and duration), so every ratio is measured in one run and
machine load affects both figures alike. Each repeat also times one more hierarchy run by its
process CPU time, which other jobs on a shared machine disturb less than the wall time. With
``--profile N`` a last, profiled run prints the N functions with the largest cumulative
(``--sort cumulative``) or own time.

    python3 benchmarks/bench_hierarchy.py [--scenario undisturbed] [--duration 0.5]
        [--repeats 3] [--profile 0] [--sort tottime] [--json] [--simulate-only]

``--simulate-only`` builds the hierarchy and simulates ``--duration`` once, printing nothing:
for a deterministic instruction count that the machine's load does not disturb, e.g. the
difference of two durations under ``valgrind --tool=callgrind`` (per 100 steps of 1 ms).
"""

import argparse
import cProfile
import dataclasses
import io
import json
import pstats
import statistics
import time

from drake_hds.bench import run_bench
from drake_hds.scenario import build_scenario_diagram, load_scenario, simulate


def _profile(scenario, duration: float, count: int, sort: str) -> str:
    built = build_scenario_diagram(
        dataclasses.replace(scenario, duration=duration), meshcat=None, log_signals=False
    )
    profiler = cProfile.Profile()
    profiler.enable()
    _, _, error = simulate(built)
    profiler.disable()
    if error is not None:
        raise error
    stream = io.StringIO()
    pstats.Stats(profiler, stream=stream).sort_stats(sort).print_stats(count)
    return stream.getvalue()


def _hierarchy_cpu_time(scenario, duration: float) -> float:
    built = build_scenario_diagram(
        dataclasses.replace(scenario, duration=duration), meshcat=None, log_signals=False
    )
    start = time.process_time()
    _, _, error = simulate(built)
    cpu = time.process_time() - start
    if error is not None:
        raise error
    return cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="undisturbed")
    parser.add_argument("--duration", type=float, default=0.5)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--profile", type=int, default=0)
    parser.add_argument("--sort", default="tottime", choices=("tottime", "cumulative"))
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--simulate-only", action="store_true")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error("--repeats: expected an integer >= 1")
    if not args.duration > 0:
        parser.error("--duration: expected a number > 0")

    scenario = load_scenario(args.scenario)
    if args.simulate_only:
        _hierarchy_cpu_time(scenario, args.duration)
        return
    runs, cpu_times = [], []
    for _ in range(args.repeats):
        runs.append(run_bench(scenario, duration=args.duration))
        cpu_times.append(_hierarchy_cpu_time(scenario, args.duration))
    steps = args.duration / 1e-3
    figures = {
        "scenario": scenario.name,
        "sim_time": args.duration,
        "repeats": args.repeats,
        "plant_alone_rtf": statistics.median(r["plant_alone"]["real_time_factor"] for r in runs),
        "hierarchy_rtf": statistics.median(r["hierarchy"]["real_time_factor"] for r in runs),
        "cost_ratio": statistics.median(r["cost_ratio"] for r in runs),
        "cost_ratios": [round(r["cost_ratio"], 2) for r in runs],
        "hierarchy_ms_per_step": statistics.median(
            1e3 * r["hierarchy"]["wall_time"] / steps for r in runs
        ),
        "hierarchy_cpu_ms_per_step": statistics.median(1e3 * t / steps for t in cpu_times),
        "hierarchy_cpu_ms_per_step_min": min(1e3 * t / steps for t in cpu_times),
    }
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        print(
            f"{figures['scenario']}, {args.duration} s simulated, median of {args.repeats}:\n"
            f"  plant alone real-time factor {figures['plant_alone_rtf']:.2f}\n"
            f"  hierarchy real-time factor   {figures['hierarchy_rtf']:.3f} "
            f"({figures['hierarchy_ms_per_step']:.2f} ms wall per 1 ms of simulated time)\n"
            f"  cost ratio {figures['cost_ratio']:.2f} (runs: {figures['cost_ratios']})\n"
            f"  hierarchy CPU time {figures['hierarchy_cpu_ms_per_step']:.2f} ms per 1 ms "
            f"simulated (min {figures['hierarchy_cpu_ms_per_step_min']:.2f})"
        )
    if args.profile:
        print(_profile(scenario, args.duration, args.profile, args.sort))


if __name__ == "__main__":
    main()
