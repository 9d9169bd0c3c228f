"""The report of a finished sweep, from its records: ``report.json``, ``report.md`` and figures.

1. Columns: one per --compare value (the same trials, so side by side), or one, ``all``.
2. Success rate: successes of all runs of a column (a run with an error is no success) with
   the 95% Wilson score interval (:func:`wilson_interval`).
3. The success rate binned along each varied key: a uniform(a,b) in BINS equal bins over
   [a, b]; a normal in BINS equal bins over the range of the drawn values; a choice per
   value. A bin holds [low, high), the last one [low, high].
4. ``lift_time``, ``reaction_time``, ``max_torque_jump`` and ``hand_rms_jerk`` over the runs
   where they are not null: n, median, quartiles, min, max; histograms ``lift_time.png`` and
   ``reaction_time.png`` (written when a column has a value).
5. Failure causes (:func:`failure_cause`), the first that fits a run without success:
   ``error: <type>: <first ERROR_WORDS words>`` (of the message after a leading
   ``t = ... s:``, so that the same failure at different times is one cause), ``left table``,
   ``dropped``, ``not lifted`` (lift_time null), ``lifted too low`` (final height below
   SUCCESS_HEIGHT), ``not grasped`` (fewer than SUCCESS_FINGERS fingers on the book at the
   end), else ``other``.
6. The outcomes (summary.json's ``outcome``: lifted, out_of_reach, stalled, ...; a run that
   raised without a summary: diverged or error), how many runs ended each way. The
   completed skills: how many runs ended with each skill (``none``: no skill completed).
7. In a scene with obstacles: how many runs touched one (``robot_obstacle_contact`` not null)
   of the runs that report it.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from drake_hds._io import write_atomically, write_json
from drake_hds.outputs.metrics import SUCCESS_FINGERS, SUCCESS_HEIGHT
from drake_hds.sweep.plan import SweepPlan
from drake_hds.sweep.records import succeeded, value_key

#: The bins of a continuous varied key (fact 3).
BINS = 5
#: The normal quantile of a two-sided 95% interval.
Z95 = 1.959963984540054
#: The words of an error message that name its failure cause (fact 5): enough for "the
#: simulation stopped in Drake: <what>".
ERROR_WORDS = 8


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float] | None:
    """The Wilson score interval of a success probability from ``successes`` of ``n``
    (None for n = 0): unlike the normal approximation, inside [0, 1] and not empty at 0 or
    n successes."""
    if n == 0:
        return None
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    # At 0 (n) successes the bound is 0 (1) exactly; the formula leaves rounding noise.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def failure_cause(record: dict) -> str | None:
    """The failure cause of a run (fact 5), or None for a success."""
    if succeeded(record):
        return None
    summary = record.get("summary") or {}
    if "error" in record:
        # "SimulationDivergedError: t = 1.2345 s: the plant state ...": the time differs
        # from run to run; the words after it name the cause.
        kind, _, message = record["error"].partition(": ")
        message = re.sub(r"^t = [^:]*s: ", "", message)
        words = " ".join(message.split()[:ERROR_WORDS]).rstrip(".,;:")
        return f"error: {kind}: {words}" if words else f"error: {kind}"
    if summary.get("left_table") is not None:
        return "left table"
    if summary.get("dropped"):
        return "dropped"
    if summary.get("lift_time") is None:
        return "not lifted"
    if summary.get("final_object_height", 0.0) < SUCCESS_HEIGHT:
        return "lifted too low"
    if len(summary.get("fingers_in_contact", [])) < SUCCESS_FINGERS:
        return "not grasped"
    return "other"


def record_outcome(record: dict) -> str:
    """The run's ``outcome`` (its summary's; ``"diverged"`` for a run that raised, ``"error"``
    for one that has no summary)."""
    summary = record.get("summary") or {}
    if "outcome" in summary:
        return summary["outcome"]
    return "diverged" if "SimulationDivergedError" in str(record.get("error", "")) else "error"


def success_rate(records: list[dict]) -> dict:
    """``runs``, ``successes``, ``rate`` (None without runs) and ``ci95``, the 95% Wilson
    interval as ``[low, high]`` (None without runs), of ``records`` (fact 2)."""
    n = len(records)
    k = sum(succeeded(r) for r in records)
    interval = wilson_interval(k, n)
    return {"runs": n, "successes": k, "rate": k / n if n else None,
            "ci95": list(interval) if interval else None}


def format_rate(rate: dict) -> str:
    """A :func:`success_rate` as ``k/n (p%, 95% interval lo-hi%)``, as the commands print it."""
    lo, hi = rate["ci95"]
    return (f"{rate['successes']}/{rate['runs']} ({100 * rate['rate']:.0f}%, 95% interval "
            f"{100 * lo:.0f}-{100 * hi:.0f}%)")


def _distribution(records: list[dict], key: str) -> dict:
    values = np.array([r["summary"][key] for r in records
                       if r.get("summary") and r["summary"].get(key) is not None])
    if not values.size:
        return {"n": 0, "median": None, "q25": None, "q75": None, "min": None, "max": None}
    q25, median, q75 = np.percentile(values, [25, 50, 75])
    return {"n": int(values.size), "median": float(median), "q25": float(q25),
            "q75": float(q75), "min": float(values.min()), "max": float(values.max())}


def _obstacle_contacts(records: list[dict]) -> dict:
    """Fact 7: ``runs`` (those whose summary has ``robot_obstacle_contact``), ``touched``."""
    summaries = [r["summary"] for r in records
                 if r.get("summary") and "robot_obstacle_contact" in r["summary"]]
    return {"runs": len(summaries),
            "touched": sum(s["robot_obstacle_contact"] is not None for s in summaries)}


def _bins(plan: SweepPlan, records: list[dict]) -> dict[str, list[dict]]:
    """key -> the bins of fact 3: ``{"bin", "low", "high"}`` or ``{"bin", "value"}``, with the
    indices of the trials in it (``"trials"``, dropped from the report)."""
    result = {}
    for vary in plan.vary:
        drawn = {r["index"]: r["parameters"][vary.key] for r in records}
        if vary.kind == "choice":
            bins = [{"bin": item, "value": value,
                     "trials": {i for i, v in drawn.items()
                                if value_key(v) == value_key(value)}}
                    for item, value in zip(vary.items, vary.values, strict=True)]
        else:
            low, high = (vary.numbers if vary.kind == "uniform"
                         else (min(drawn.values()), max(drawn.values())))
            edges = np.linspace(low, high, BINS + 1)
            place = {i: min(int(np.searchsorted(edges, v, side="right")) - 1, BINS - 1)
                     for i, v in drawn.items()}
            bins = [{"bin": f"[{edges[b]:.3g}, {edges[b + 1]:.3g}{']' if b == BINS - 1 else ')'}",
                     "low": float(edges[b]), "high": float(edges[b + 1]),
                     "trials": {i for i, p in place.items() if p == b}}
                    for b in range(BINS)]
        result[vary.key] = bins
    return result


def _column(label: str, records: list[dict], bins: dict[str, list[dict]]) -> dict:
    causes: dict[str, int] = {}
    skills: dict[str, int] = {}
    outcomes: dict[str, int] = {}
    for r in records:
        cause = failure_cause(r)
        if cause is not None:
            causes[cause] = causes.get(cause, 0) + 1
        ended = record_outcome(r)
        outcomes[ended] = outcomes.get(ended, 0) + 1
        skill = (r.get("summary") or {}).get("skill") or "none"
        skills[skill] = skills.get(skill, 0) + 1
    by_key = {
        key: [{**{k: v for k, v in b.items() if k != "trials"},
               **success_rate([r for r in records if r["index"] in b["trials"]])}
              for b in key_bins]
        for key, key_bins in bins.items()
    }
    return {
        "label": label, "success": success_rate(records),
        "errors": sum("error" in r for r in records),
        "lift_time": _distribution(records, "lift_time"),
        "reaction_time": _distribution(records, "reaction_time"),
        "max_torque_jump": _distribution(records, "max_torque_jump"),
        "hand_rms_jerk": _distribution(records, "hand_rms_jerk"),
        "obstacle_contacts": _obstacle_contacts(records),
        "outcomes": dict(sorted(outcomes.items(), key=lambda kv: (-kv[1], kv[0]))),
        "failures": dict(sorted(causes.items(), key=lambda kv: (-kv[1], kv[0]))),
        "skills": dict(sorted(skills.items(), key=lambda kv: (-kv[1], kv[0]))),
        "by_key": by_key,
    }


def _groups(plan: SweepPlan, records: list[dict]) -> list[list[dict]]:
    """The records of each column (fact 1)."""
    if plan.compare is None:
        return [records]
    return [[r for r in records if value_key(r.get("compare")) == value_key(value)]
            for value in plan.compare.values]


def build_report(plan: SweepPlan, records: list[dict]) -> dict:
    """The content of report.json: ``sweep`` (the parameters, without the base scenario),
    ``runs``, ``columns`` (fact 1; each with ``label``, ``success``, ``errors``,
    ``lift_time``, ``reaction_time``, ``max_torque_jump``, ``hand_rms_jerk``,
    ``obstacle_contacts``, ``outcomes``, ``failures``, ``skills``, ``by_key``) and
    ``figures`` (filled in
    by :func:`write_report`)."""
    parameters = {k: v for k, v in plan.parameters().items() if k != "base_scenario"}
    bins = _bins(plan, records)
    return {
        "sweep": parameters, "runs": len(records),
        "columns": [_column(label, group, bins) for label, group in
                    zip(plan.compare_labels(), _groups(plan, records), strict=True)],
        "figures": [],
    }


def _percent(rate: dict) -> str:
    if not rate["runs"]:
        return "-"
    lo, hi = rate["ci95"]
    return (f"{rate['successes']}/{rate['runs']} ({100 * rate['rate']:.0f}%) "
            f"[{100 * lo:.0f}%, {100 * hi:.0f}%]")


def _median(distribution: dict) -> str:
    if not distribution["n"]:
        return "- (n=0)"
    return f"{distribution['median']:.2f} (n={distribution['n']})"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(row) + " |" for row in rows)]


def format_markdown(report: dict) -> str:
    """report.md: the parameters, the success table (one column per compared value), the
    success rate per bin of each varied key, the failure causes, the completed skills and
    the figures."""
    sweep, columns = report["sweep"], report["columns"]
    labels = [c["label"] for c in columns]
    lines = [f"# Sweep of {sweep['scenario']}: {sweep['trials']} trials, "
             f"{report['runs']} runs", ""]
    lines += [f"- seed: {sweep['seed']}"]
    lines += [f"- --set {o}" for o in sweep["set"]]
    lines += [f"- --vary {v}" for v in sweep["vary"]]
    if sweep["compare"]:
        lines += [f"- --compare {sweep['compare']}"]
    lines += ["", "## Results", "", "Success: successes/runs (rate) [95% Wilson interval]; "
              "times: median over the runs where they are defined.", ""]
    lines += _table(["", *labels], [
        ["success", *(_percent(c["success"]) for c in columns)],
        ["median lift time [s]", *(_median(c["lift_time"]) for c in columns)],
        ["median reaction time [s]", *(_median(c["reaction_time"]) for c in columns)],
        ["median largest torque jump at a switch [N m]",
         *(_median(c["max_torque_jump"]) for c in columns)],
        ["median hand RMS jerk [m/s^3]", *(_median(c["hand_rms_jerk"]) for c in columns)],
        *([["runs touching an obstacle",
            *(f"{c['obstacle_contacts']['touched']}/{c['obstacle_contacts']['runs']}"
              for c in columns)]]
          if any(c["obstacle_contacts"]["runs"] for c in columns) else []),
        ["errors", *(str(c["errors"]) for c in columns)],
    ])
    for key in columns[0]["by_key"]:
        lines += ["", f"## Success by {key}", ""]
        rows = [[b["bin"], *(_percent(c["by_key"][key][k]) for c in columns)]
                for k, b in enumerate(columns[0]["by_key"][key])]
        lines += _table([key, *labels], rows)
    for title, field in (("Outcomes", "outcomes"), ("Failures", "failures"),
                         ("Completed skill", "skills")):
        names = sorted({n for c in columns for n in c[field]},
                       key=lambda n: (-sum(c[field].get(n, 0) for c in columns), n))
        lines += ["", f"## {title}", ""]
        if names:
            lines += _table(["", *labels],
                            [[n, *(str(c[field].get(n, 0)) for c in columns)] for n in names])
        else:
            lines += ["none"]
    if report["figures"]:
        lines += ["", "## Figures", "", *(f"![{f}]({f})" for f in report["figures"])]
    return "\n".join(lines) + "\n"


def _figure_success_by(key: str, columns: list[dict]) -> Figure:
    fig = Figure(figsize=(7, 3.2), layout="constrained")
    ax = fig.add_subplot()
    bins = columns[0]["by_key"][key]
    x = np.arange(len(bins))
    width = 0.8 / len(columns)
    for k, column in enumerate(columns):
        rows = column["by_key"][key]
        shown = [i for i, b in enumerate(rows) if b["runs"]]
        rate = np.array([rows[i]["rate"] for i in shown])
        lo = np.array([rows[i]["ci95"][0] for i in shown])
        hi = np.array([rows[i]["ci95"][1] for i in shown])
        at = x[shown] + (k - (len(columns) - 1) / 2) * width
        ax.errorbar(at, rate, yerr=np.clip([rate - lo, hi - rate], 0.0, None), fmt="o",
                    capsize=3, label=column["label"])
        for xi, yi, i in zip(at, rate, shown, strict=True):
            ax.annotate(f"n={rows[i]['runs']}", (xi, yi), textcoords="offset points",
                        xytext=(4, 4), fontsize=7)
    ax.set_xticks(x, [b["bin"] for b in bins], rotation=20, fontsize=8)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel(key)
    ax.set_ylabel("success rate (95% interval)")
    if len(columns) > 1:
        ax.legend(fontsize=8)
    return fig


def _figure_histogram(records_by_column: list[tuple[str, list[float]]], key: str) -> Figure:
    fig = Figure(figsize=(6, 3), layout="constrained")
    ax = fig.add_subplot()
    values = [v for _, vs in records_by_column for v in vs]
    edges = np.histogram_bin_edges(values, bins=min(20, max(1, len(values))))
    for label, vs in records_by_column:
        ax.hist(vs, bins=edges, histtype="step", linewidth=1.5, label=f"{label} (n={len(vs)})")
    ax.set_xlabel(f"{key} [s]")
    ax.set_ylabel("runs")
    ax.legend(fontsize=8)
    return fig


def write_report(plan: SweepPlan, records: list[dict], out_dir: Path) -> dict:
    """Writes report.json, report.md and the figures into ``out_dir``; returns the report."""
    report = build_report(plan, records)
    columns = report["columns"]
    figures: dict[str, Figure] = {}
    for key in columns[0]["by_key"]:
        figures[f"success_by_{key}.png"] = _figure_success_by(key, columns)
    for key in ("lift_time", "reaction_time"):
        values = [(label, [r["summary"][key] for r in group
                           if r.get("summary") and r["summary"].get(key) is not None])
                  for label, group in
                  zip(plan.compare_labels(), _groups(plan, records), strict=True)]
        if any(vs for _, vs in values):
            figures[f"{key}.png"] = _figure_histogram(values, key)
    for name, fig in figures.items():
        write_atomically(out_dir / name, lambda tmp, fig=fig: fig.savefig(tmp, dpi=110))
    report["figures"] = list(figures)
    write_json(out_dir / "report.json", report)
    markdown = format_markdown(report)
    write_atomically(out_dir / "report.md", lambda tmp: tmp.write_text(markdown))
    return report
