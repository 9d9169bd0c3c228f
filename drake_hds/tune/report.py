"""A tune's score, its held-out comparison and its outputs: ``report.json``, ``report.md`` and
``best.yaml``.

1. The score of a candidate's N trials: ``success rate - LIFT_WEIGHT x mean(lift_time /
   duration)`` over its successes (0 without one). The success rate is what the tune is for;
   the lift time, divided by the trial's duration so that it is below 1, only breaks ties:
   LIFT_WEIGHT x (a number below 1) is less than one success in N for N <= 1000, so a faster
   lift never outweighs one more success.
2. The held-out comparison: the successes of the starting parameters and of the best
   candidate on the same K held-out draws, each with its 95% Wilson interval
   (:func:`drake_hds.sweep.report.success_rate`), whether the intervals are apart, and the
   draws that only one of the two lifted (paired, as they share the draws).
3. ``best.yaml``: the best candidate's ``spec.`` parameters as a skill spec fragment, their
   keys nested (``skills: {Frontal: {w_p: 5.2}}``); report.md and report.json give every
   best parameter as a ``--set KEY=VALUE`` line as well, which is how a scenario parameter
   (or a spec key through a list index, which a fragment cannot name) is run.
"""

from __future__ import annotations

from pathlib import Path

from pydrake.common.yaml import yaml_dump

from drake_hds._io import write_atomically, write_json
from drake_hds.sweep.plan import yaml_number
from drake_hds.sweep.records import succeeded
from drake_hds.sweep.report import format_rate, success_rate
from drake_hds.tune.plan import START, TunePlan

#: The weight of the mean normalised lift time in the score (fact 1).
LIFT_WEIGHT = 1e-3
#: The prefix of a skill spec key.
SPEC = "spec."


def score(records: list[dict], duration: float) -> float:
    """Fact 1: the score of a candidate's records, trials of ``duration`` seconds.

    Raises:
        ValueError: no records, or a duration that is not positive.
    """
    if not records or not duration > 0:
        raise ValueError("a score needs records and a positive duration")
    lifts = [r["summary"]["lift_time"] / duration for r in records if succeeded(r)]
    rate = len(lifts) / len(records)
    return rate - LIFT_WEIGHT * (sum(lifts) / len(lifts) if lifts else 0.0)


def compare_held_out(start: list[dict], best: list[dict]) -> dict:
    """Fact 2, from the held-out records of the starting parameters and of the best candidate
    (the same draws: records with equal ``index`` pair up).

    Returns:
        ``start`` and ``best`` (success_rate dicts), ``apart`` (the 95% intervals do not
        overlap), ``best_above`` (best's interval lies wholly above start's), and ``paired``:
        ``best_only``, ``start_only`` (draws only that one lifted) and ``both``, ``neither``.
    """
    a, b = success_rate(start), success_rate(best)
    apart = above = False
    if a["ci95"] and b["ci95"]:
        above = b["ci95"][0] > a["ci95"][1]
        apart = above or a["ci95"][0] > b["ci95"][1]
    by_index = {r["index"]: succeeded(r) for r in start}
    pairs = [(by_index[r["index"]], succeeded(r)) for r in best if r["index"] in by_index]
    paired = {"best_only": sum(not s and t for s, t in pairs),
              "start_only": sum(s and not t for s, t in pairs),
              "both": sum(s and t for s, t in pairs),
              "neither": sum(not s and not t for s, t in pairs)}
    return {"start": a, "best": b, "apart": apart, "best_above": above, "paired": paired}


def set_lines(values: dict[str, float]) -> list[str]:
    """The ``KEY=VALUE`` texts of ``--set`` for parameter values by key."""
    return [f"{key}={yaml_number(value)}" for key, value in values.items()]


def fragment(values: dict[str, float]) -> dict:
    """Fact 3: the spec keys of ``values`` (without a list index) nested as a spec fragment."""
    result: dict = {}
    for key, value in values.items():
        parts = key.removeprefix(SPEC).split(".")
        if not key.startswith(SPEC) or any(part.isdigit() for part in parts):
            continue
        node = result
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = float(value)
    return result


def build_report(plan: TunePlan, candidates: list[dict], best: dict,
                 held_out: dict[str, list[dict]]) -> dict:
    """The content of report.json.

    Args:
        candidates: per candidate ``number``, ``generation``, ``params`` (by key),
            ``score`` and its ``records``.
        best: the best of ``candidates``.
        held_out: the held-out records of ``"start"`` and ``"best"``.
    """
    def _summary(c: dict) -> dict:
        lifts = [r["summary"]["lift_time"] for r in c["records"] if succeeded(r)]
        return {"number": c["number"], "generation": c["generation"], "params": c["params"],
                "score": c["score"], "success": success_rate(c["records"]),
                "errors": sum("error" in r for r in c["records"]),
                "mean_lift_time": sum(lifts) / len(lifts) if lifts else None}

    parameters = {k: v for k, v in plan.parameters().items() if k != "base_scenario"}
    start = plan.start_values()
    return {
        "tune": parameters,
        "params": [{"key": p.key, "low": p.low, "high": p.high, "start": p.start}
                   for p in plan.params],
        "optimiser": {"name": "CMA-ES (optuna CmaEsSampler)", "population": plan.population,
                      "generations": plan.generations, "mean0": "the middle of each range",
                      "sigma0": "1/6 of each range"},
        "score": {"formula": "success rate - LIFT_WEIGHT * mean(lift_time / duration) over "
                             "the successes", "lift_weight": LIFT_WEIGHT,
                  "duration": plan.duration},
        "tuning_trials": sum(len(c["records"]) for c in candidates),
        "candidates": [_summary(c) for c in candidates],
        "best": {**_summary(best), "set": set_lines(best["params"]),
                 "fragment": fragment(best["params"])},
        "start": {"params": start,
                  "set": set_lines({k: v for k, v in start.items() if v is not None})},
        "held_out": {"draws": plan.held_out, "seed": plan.held_out_sweep.seed,
                     **compare_held_out(held_out[START], held_out["best"])},
    }


def _value(value: float | None) -> str:
    return "not set" if value is None else f"{value:.6g}"


def format_markdown(report: dict) -> str:
    """report.md: the command's parameters, the held-out comparison, the best parameters as
    --set lines, and every candidate."""
    tune, held = report["tune"], report["held_out"]
    lines = [f"# Tune of {tune['scenario']}", ""]
    lines += [f"- --param {p}" for p in tune["param"]]
    lines += [f"- --vary {v}" for v in tune["vary"]] + [f"- --set {s}" for s in tune["set"]]
    opt = report["optimiser"]
    lines += [
        f"- seed {tune['seed']}, {tune['trials_per_candidate']} trials per candidate, budget "
        f"{tune['budget']}: {opt['generations']} generations of {opt['population']} "
        f"candidates, {report['tuning_trials']} tuning trials",
        f"- score: {report['score']['formula']} (LIFT_WEIGHT {report['score']['lift_weight']:g}, "
        f"duration {report['score']['duration']:g} s)", "",
        f"## Held-out comparison ({held['draws']} draws, seed {held['seed']})", "",
        "| parameters | success |", "|---|---|",
        f"| start | {format_rate(held['start'])} |",
        f"| best (candidate {report['best']['number']}) | {format_rate(held['best'])} |", "",
        f"The 95% intervals {'are apart' if held['apart'] else 'overlap'}"
        f"{' (best above start)' if held['best_above'] else ''}. Paired on the same draws: "
        f"{held['paired']['best_only']} lifted by the best only, {held['paired']['start_only']} "
        f"by the start only, {held['paired']['both']} by both, {held['paired']['neither']} by "
        f"neither.", "",
        "## Parameters", "",
        "| key | range | start | best |", "|---|---|---|---|",
    ]
    best = report["best"]
    for p in report["params"]:
        lines.append(f"| {p['key']} | [{p['low']:g}, {p['high']:g}] | {_value(p['start'])} | "
                     f"{_value(best['params'][p['key']])} |")
    lines += ["", f"The best (candidate {best['number']}, score {best['score']:.4f} on its "
              f"generation's draws) as --set options:", "", "```"]
    lines += [f"--set {line}" for line in best["set"]]
    keys = [p["key"] for p in report["params"]]
    lines += ["```", "", "Its spec parameters are in best.yaml.", "", "## Candidates", "",
              f"| candidate | generation | {' | '.join(keys)} | success | score |",
              "|---|---|" + "---|" * len(keys) + "---|---|"]
    for c in report["candidates"]:
        values = " | ".join(f"{c['params'][key]:.4g}" for key in keys)
        lines.append(f"| {c['number']} | {c['generation']} | {values} | "
                     f"{format_rate(c['success'])} | {c['score']:.4f} |")
    return "\n".join(lines) + "\n"


def best_yaml(report: dict) -> str:
    """best.yaml's text: a comment naming the tune and the fragment (``{}`` without spec
    parameters)."""
    best = report["best"]
    header = (f"# The best parameters of a tune of {report['tune']['scenario']} (candidate "
              f"{best['number']}); the spec keys as a skill spec fragment.\n")
    body = yaml_dump(best["fragment"]) if best["fragment"] else "{}"
    return header + body.rstrip("\n") + "\n"


def write_report(report: dict, out_dir: Path) -> None:
    """Writes report.json, report.md and best.yaml into ``out_dir``, each whole or not."""
    write_json(out_dir / "report.json", report)
    markdown = format_markdown(report)
    write_atomically(out_dir / "report.md", lambda tmp: tmp.write_text(markdown))
    text = best_yaml(report)
    write_atomically(out_dir / "best.yaml", lambda tmp: tmp.write_text(text))
