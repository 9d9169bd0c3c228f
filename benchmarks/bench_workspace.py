"""Success rate of the Grasp Box hierarchy over the workspace: a fixed, seeded set of book poses.

Each pose is one run of ``drake-hds simulate`` (the same ``load_scenario`` with ``--set``
overrides, then ``run_scenario``) of the base scenario (default ``undisturbed``) with

    --set scene=<scene> --set "objects.book.position=[x, y, z]"
    --set "objects.book.rpy_deg=[r, p, yaw]" --set duration=<s> [--set ... the extra overrides]

The poses are a Latin hypercube sample of each region below (every 1/N of each range of x, y
and yaw holds exactly one of N poses), drawn from ``--seed`` with one random stream per kind,
so the upright poses do not change with ``--flat`` nor the flat ones with ``--upright``:

- upright (scene ``book_upright``): centre x 0.72..0.88 m, y -0.50..-0.30 m, z 0.87 m,
  roll-pitch-yaw [0, 0, yaw] with yaw -20..+20 deg, 10 s simulated (time for Top, where
  the predictor switches to it);
- flat (scene ``book_flat``): centre x 0.55..0.80 m, y -0.40..-0.10 m, z 0.765 m,
  roll-pitch-yaw [90, 0, yaw] with yaw -20..+20 deg, 12 s simulated.

Runs go in parallel in ``--jobs`` processes (each builds its own diagram), each into
``--out DIR/<kind>_<k>/`` with a wall-clock limit per run. Printed: one line per finished run,
then a table, the success rate per kind and overall, and every failure with its pose and its
cause. A run that diverges or raises is a failure with its message; the exit code is 0
unless the arguments are bad (2).

    python3 benchmarks/bench_workspace.py [--upright 16] [--flat 12] [--seed 0] [--jobs 2]
        [--set KEY=VALUE ...] [--upright-duration 10] [--flat-duration 12]
        [--wall-timeout 1200] [--out out/bench_workspace] [--json FILE] [--list]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import io
import json
import multiprocessing
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drake_hds._io import check_writable, write_json
from drake_hds.errors import InputError, SimulationDivergedError
from drake_hds.outputs.metrics import SUCCESS_FINGERS, SUCCESS_HEIGHT
from drake_hds.scenario import load_scenario, resolve_skill_spec, run_scenario
from drake_hds.skills import load_skill_spec


@dataclass(frozen=True)
class Region:
    """Where the book's centre and yaw are drawn from for one kind of pose.

    Attributes:
        scene: the scene of the runs.
        x, y: (low, high) world position of the book centre [m].
        z: world height of the book centre, the book resting on the table [m].
        roll_pitch_deg: the book's fixed world roll and pitch [deg].
        yaw_deg: (low, high) world yaw [deg].
        duration: default simulated time of a run [s]. The upright runs get 10 s: where
            Frontal's reach would drive a wrist joint into its limit, the predictor switches
            to Top, which lifts the book 6-8 s into the run.
    """

    scene: str
    x: tuple[float, float]
    y: tuple[float, float]
    z: float
    roll_pitch_deg: tuple[float, float]
    yaw_deg: tuple[float, float]
    duration: float


#: The workspace of the two book scenes (see the module docstring).
UPRIGHT_REGION = Region(
    scene="book_upright", x=(0.72, 0.88), y=(-0.50, -0.30), z=0.87,
    roll_pitch_deg=(0.0, 0.0), yaw_deg=(-20.0, 20.0), duration=10.0,
)
FLAT_REGION = Region(
    scene="book_flat", x=(0.55, 0.80), y=(-0.40, -0.10), z=0.765,
    roll_pitch_deg=(90.0, 0.0), yaw_deg=(-20.0, 20.0), duration=12.0,
)
REGIONS: dict[str, Region] = {"upright": UPRIGHT_REGION, "flat": FLAT_REGION}

#: The base scenario every run overrides.
SCENARIO = "undisturbed"


@dataclass(frozen=True)
class Pose:
    """One start pose of the book: ``p_WB`` [m] and roll-pitch-yaw ``rpy_WB_deg`` [deg]."""

    kind: str
    index: int
    scene: str
    p_WB: tuple[float, float, float]
    rpy_WB_deg: tuple[float, float, float]

    @property
    def label(self) -> str:
        """``<kind>_<index>``: the run's name and its output directory."""
        return f"{self.kind}_{self.index}"

    def describe(self) -> str:
        x, y, z = self.p_WB
        return f"x {x:.3f} y {y:+.3f} z {z:.3f} m, yaw {self.rpy_WB_deg[2]:+5.1f} deg"


def latin_hypercube(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """(n, d) points in [0, 1): in each column every interval [k/n, (k+1)/n) holds one point."""
    return np.stack([(rng.permutation(n) + rng.random(n)) / n for _ in range(d)], axis=1)


def workspace_poses(*, upright: int = 16, flat: int = 12, seed: int = 0) -> list[Pose]:
    """The benchmark's poses: ``upright`` then ``flat`` ones, a Latin hypercube sample of x, y
    and yaw in each region, rounded to 0.1 mm and 0.01 deg."""
    counts = {"upright": upright, "flat": flat}
    streams = np.random.SeedSequence(seed).spawn(len(REGIONS))
    poses = []
    for (kind, region), stream in zip(REGIONS.items(), streams, strict=True):
        n = counts[kind]
        if n < 0:
            raise ValueError(f"workspace_poses: {kind}: expected a count >= 0, got {n}")
        unit = latin_hypercube(n, 3, np.random.default_rng(stream))
        low = np.array([region.x[0], region.y[0], region.yaw_deg[0]])
        high = np.array([region.x[1], region.y[1], region.yaw_deg[1]])
        for k, (x, y, yaw) in enumerate(low + unit * (high - low)):
            poses.append(Pose(
                kind=kind, index=k, scene=region.scene,
                p_WB=(round(float(x), 4), round(float(y), 4), region.z),
                rpy_WB_deg=(*region.roll_pitch_deg, round(float(yaw), 2)),
            ))
    return poses


def pose_overrides(pose: Pose, *, duration: float, extra: list[str] = ()) -> list[str]:
    """The ``--set`` strings of one run: the pose, its duration, then ``extra`` (which win)."""
    x, y, z = pose.p_WB
    r, p, yaw = pose.rpy_WB_deg
    return [
        f"name={pose.label}",
        f"scene={pose.scene}",
        f"objects.book.position=[{x:g}, {y:g}, {z:g}]",
        f"objects.book.rpy_deg=[{r:g}, {p:g}, {yaw:g}]",
        f"duration={duration:g}",
        *extra,
    ]


def failure_cause(summary: dict) -> str | None:
    """Why a run did not succeed, from its summary: its error, else what fell short of the
    success criteria (book height, fingers in contact) and which skill completed."""
    if summary.get("success"):
        return None
    if summary.get("error"):
        return summary["error"]
    reasons = []
    height = summary.get("final_object_height")
    if height is not None and height < SUCCESS_HEIGHT:
        reasons.append(f"book not lifted (final height {_cm(height):.1f} cm, "
                       f"needs {100 * SUCCESS_HEIGHT:g} cm)")
    fingers = summary.get("fingers_in_contact") or []
    if len(fingers) < SUCCESS_FINGERS:
        reasons.append(f"fewer than {SUCCESS_FINGERS} fingers in contact "
                       f"({', '.join(fingers) or 'none'})")
    skill = summary.get("skill")
    reasons.append("no skill completed" if skill is None else f"skill {skill} completed")
    return "; ".join(reasons)


def _record(pose: Pose, overrides: list[str], out_dir: Path, summary: dict) -> dict:
    keys = ("success", "skill", "outcome", "lift_time", "final_object_height",
            "fingers_in_contact", "predicted_cost_rise_time", "sim_time", "wall_time",
            "real_time_factor", "error")
    record = {
        "kind": pose.kind, "index": pose.index, "scene": pose.scene,
        "book_position": list(pose.p_WB), "book_rpy_deg": list(pose.rpy_WB_deg),
        "overrides": overrides, "out_dir": str(out_dir),
    }
    record.update({key: summary.get(key) for key in keys})
    record["success"] = bool(record["success"])
    record["cause"] = failure_cause(summary)
    return record


def run_pose(
    pose: Pose, overrides: list[str], out_dir: str | Path, wall_timeout: float | None
) -> dict:
    """Runs one pose as ``drake-hds simulate`` does and returns its record; never raises.

    A run that diverges still writes its summary (with the error), which is read back.
    """
    from drake_hds.outputs.diagram_graph import GRAPHVIZ_HINT

    out_dir = Path(out_dir)
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            try:
                scenario = load_scenario(SCENARIO, overrides)
                summary = run_scenario(scenario, out_dir=out_dir, progress=False,
                                       wall_timeout=wall_timeout)
            except SimulationDivergedError as e:
                path = out_dir / "summary.json"
                summary = json.loads(path.read_text()) if path.is_file() else {}
                summary.update(success=False, error=str(e))
    except Exception as e:  # any failure of one run is that run's result
        summary = {"success": False, "error": f"{type(e).__name__}: {e}"}
    finally:
        # The Graphviz hint would repeat for every run; anything else is passed on.
        for line in stderr.getvalue().splitlines():
            if line.strip() and line.strip() != GRAPHVIZ_HINT:
                print(f"{pose.label}: {line}", file=sys.stderr)
    return _record(pose, overrides, out_dir, summary)


def _fmt(value, spec: str, unit: str = "") -> str:
    return "-" if value is None else f"{value:{spec}}{unit}"


def _cm(height: float | None) -> float | None:
    """A height in cm to 0.1 cm, without a sign on zero."""
    return None if height is None else round(100 * height, 1) + 0.0


def _run_line(record: dict, done: int, total: int) -> str:
    pose = _pose_of(record)
    return (
        f"[{done}/{total}] {pose.kind:7s} {pose.index:2d}  {pose.describe()}  "
        f"{'success' if record['success'] else 'FAILED '}  skill {record['skill'] or '-'}  "
        f"lift {_fmt(record['lift_time'], '.2f', ' s')}  "
        f"wall {_fmt(record['wall_time'], '.1f', ' s')}"
    )


def _pose_of(record: dict) -> Pose:
    return Pose(kind=record["kind"], index=record["index"], scene=record["scene"],
                p_WB=tuple(record["book_position"]), rpy_WB_deg=tuple(record["book_rpy_deg"]))


def success_rates(records: list[dict]) -> dict[str, dict]:
    """Per kind and ``overall``: runs, successes and their fraction (None without runs)."""
    rates = {}
    for kind in (*REGIONS, "overall"):
        chosen = [r for r in records if kind == "overall" or r["kind"] == kind]
        ok = sum(r["success"] for r in chosen)
        rates[kind] = {"runs": len(chosen), "successes": ok,
                       "rate": ok / len(chosen) if chosen else None}
    return rates


#: The upright poses are the frontal grasp's: each should be lifted by Frontal within this
#: time [s] of the run (the undisturbed run lifts at about 3.3 s); a later lift, or another
#: skill, means that something (a predicted cost, a lost responsibility) held Frontal back.
FRONTAL_LIFT_TIME = 4.5


def frontal_in_time(record: dict) -> bool:
    """An upright pose lifted by Frontal within FRONTAL_LIFT_TIME."""
    return (record["success"] and record["skill"] == "Frontal"
            and record["lift_time"] is not None and record["lift_time"] <= FRONTAL_LIFT_TIME)


def _print_report(records: list[dict], rates: dict[str, dict]) -> None:
    header = (f"{'kind':7s} {'k':>2s} {'x':>6s} {'y':>7s} {'yaw':>6s}  {'ok':3s} "
              f"{'skill':16s} {'lift s':>6s} {'height cm':>9s} {'fingers':7s} {'cost s':>6s} "
              f"{'wall s':>6s}")
    print()
    print(header)
    print("-" * len(header))
    for r in records:
        x, y, _ = r["book_position"]
        print(
            f"{r['kind']:7s} {r['index']:2d} {x:6.3f} {y:+7.3f} {r['book_rpy_deg'][2]:+6.1f}  "
            f"{'yes' if r['success'] else 'no':3s} {r['skill'] or '-':16s} "
            f"{_fmt(r['lift_time'], '6.2f'):>6s} "
            f"{_fmt(_cm(r['final_object_height']), '9.1f'):>9s} "
            f"{','.join(r['fingers_in_contact'] or []) or '-':7s} "
            f"{_fmt(r.get('predicted_cost_rise_time'), '6.2f'):>6s} "
            f"{_fmt(r['wall_time'], '6.1f'):>6s}"
        )
    print()
    for kind, rate in rates.items():
        share = "-" if rate["rate"] is None else f"{100 * rate['rate']:.0f} %"
        print(f"success {kind:8s} {rate['successes']:3d} / {rate['runs']:<3d} {share}")
    upright = [r for r in records if r["kind"] == "upright"]
    if upright:
        late = [r for r in upright if not frontal_in_time(r)]
        print(f"upright lifted by Frontal within {FRONTAL_LIFT_TIME:g} s: "
              f"{len(upright) - len(late)} / {len(upright)}"
              + (f" (not: {', '.join(str(r['index']) for r in late)})" if late else ""))
    failures = [r for r in records if not r["success"]]
    if failures:
        print(f"\nfailures ({len(failures)}):")
        for r in failures:
            print(f"  {r['kind']} {r['index']} ({_pose_of(r).describe()}): {r['cause']}")


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return value


def _count(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text}")
    return value


def main(argv: list[str] | None = None) -> int:
    """Runs the benchmark (or, with ``--list``, prints its poses); returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--upright", type=_count, default=16, metavar="N",
                        help="upright poses (default 16)")
    parser.add_argument("--flat", type=_count, default=12, metavar="M",
                        help="flat poses (default 12)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2, metavar="K",
                        help="runs in parallel (default 2)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        dest="overrides",
                        help="an override of every run, after the pose's (repeatable)")
    parser.add_argument("--upright-duration", type=_positive, default=UPRIGHT_REGION.duration,
                        metavar="S")
    parser.add_argument("--flat-duration", type=_positive, default=FLAT_REGION.duration,
                        metavar="S")
    parser.add_argument("--wall-timeout", type=_positive, default=1200.0, metavar="S",
                        help="wall-clock limit of one run's simulation (default 1200 s)")
    parser.add_argument("--out", default="out/bench_workspace", metavar="DIR")
    parser.add_argument("--json", metavar="FILE", help="write every record and the rates")
    parser.add_argument("--list", action="store_true", help="print the poses, run nothing")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs: expected an integer >= 1, got {args.jobs}")

    poses = workspace_poses(upright=args.upright, flat=args.flat, seed=args.seed)
    durations = {"upright": args.upright_duration, "flat": args.flat_duration}
    overrides = {
        pose.label: pose_overrides(pose, duration=durations[pose.kind], extra=args.overrides)
        for pose in poses
    }
    out = Path(args.out)
    try:
        # Every run's scenario is checked before anything starts, as 'simulate' does.
        for pose in poses:
            scenario = load_scenario(SCENARIO, overrides[pose.label])
        if poses:
            load_skill_spec(resolve_skill_spec(scenario))
        if args.json:
            check_writable(args.json, key="--json")
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out}: expected a directory, found a file")
    except InputError as e:
        parser.error(str(e))

    if args.list:
        for pose in poses:
            print(f"{pose.kind:7s} {pose.index:2d}  {pose.describe()}  "
                  + " ".join(f"--set {shlex.quote(o)}" for o in overrides[pose.label]))
        return 0

    print(f"{len(poses)} runs of {SCENARIO} ({args.upright} upright, {args.flat} flat, "
          f"seed {args.seed}) in {min(args.jobs, len(poses))} processes into {out}/", flush=True)
    records = []
    # 'spawn': every run starts from a fresh interpreter, not a fork of this one's Drake state.
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(args.jobs, mp_context=context) as pool:
        futures = {
            pool.submit(run_pose, pose, overrides[pose.label], out / pose.label,
                        args.wall_timeout): pose
            for pose in poses
        }
        for future in concurrent.futures.as_completed(futures):
            pose = futures[future]
            try:
                record = future.result()
            except Exception as e:  # the worker process itself died
                record = _record(pose, overrides[pose.label], out / pose.label,
                                 {"success": False, "error": f"{type(e).__name__}: {e}"})
            records.append(record)
            print(_run_line(record, len(records), len(poses)), flush=True)

    records.sort(key=lambda r: (list(REGIONS).index(r["kind"]), r["index"]))
    rates = success_rates(records)
    _print_report(records, rates)
    if args.json:
        write_json(args.json, {
            "scenario": SCENARIO, "seed": args.seed, "durations": durations,
            "overrides": args.overrides,
            "regions": {kind: vars(region) for kind, region in REGIONS.items()},
            "records": records, "rates": rates,
        })
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
