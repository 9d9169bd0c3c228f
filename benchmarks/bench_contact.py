"""Where the in-contact cost of the plant comes from: the physics floor of each contact setting.

For each setting the skill hierarchy runs the scenario once in that setting (closed loop, so
the grasp is that setting's own) and its actuation is recorded at every plant step
(:func:`drake_hds.bench.record_actuation`); the plant alone then replays it (C++ systems only)
``--repeats`` times, timed before the first hand-book contact ("free") and from it to the end
("in contact"), the fastest repeat of each segment counting. Printed per setting: ms per plant
step free and in contact and their ratio, the floor's wall seconds per simulated second, the
number of contact constraints at the end (point pairs + hydroelastic polygons), and the grasp
at the end: the book's rise, its tilt, the force of each finger on it, and the wrist
force/torque sensor's force (world z).

Settings (``--settings`` picks some by name):

- ``hydroelastic``: the hand's pads compliant hydroelastic, 1e6 Pa (scene
  ``<scene>_hydroelastic``; the former default);
- ``point_pads``: point-contact pads (the default scene);
- ``point_pads_filtered``: the same with the hand's self-collisions filtered;
- ``all_point``: every contact a point contact (``plant_config.contact_model=point``; the book
  stands on the table on one point);
- ``rigid_pads``: rigid hydroelastic pads;
- ``coarse_compliant_pads``: compliant pads with 4 times coarser resolution hints;
- ``stiff_coarse_compliant_pads``: compliant pads of 1e7 Pa with 3 times coarser hints;
- ``coarse_rigid_pads``: rigid hydroelastic pads with 6 times coarser hints;
- ``point_pads_sap_rigid0``: point pads, ``sap_near_rigid_threshold=0`` (no near-rigid
  regularisation);
- ``point_pads_2ms`` and ``hydroelastic_2ms``: a 2 ms plant step;
- ``no_couplers``: the default's recording replayed on a hand without its four coupler
  constraints (free motion only: the cost of the couplers).

    python benchmarks/bench_contact.py [--scene book_upright] [--duration 6]
        [--settings point_pads,hydroelastic] [--repeats 3] [--cache DIR] [--reuse]
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import tempfile
from pathlib import Path

import numpy as np
from pydrake.math import RollPitchYaw

from drake_hds.bench import ActuationRecording, build_replay, record_actuation, time_segments
from drake_hds.robot import (
    HAND_CONTACTS,
    MODELS_DIR,
    SCENES,
    HandContact,
    hand_contact_forces,
    wrist_wrench_in_world,
)
from drake_hds.scenario import load_scenario

#: Hand contact configurations only this benchmark uses, registered as scene suffixes.
EXTRA_HAND_CONTACTS: dict[str, HandContact] = {
    "point_filtered": HandContact(filter_hand_self_collisions=True),
    "rigid": HandContact(pads="rigid"),
    "coarse": HandContact(pads="compliant", resolution_scale=4.0),
    "stiff_coarse": HandContact(pads="compliant", hydroelastic_modulus=1.0e7,
                                resolution_scale=3.0),
    "coarse_rigid": HandContact(pads="rigid", resolution_scale=6.0),
}

#: name -> (scene suffix or "", extra overrides)
SETTINGS: dict[str, tuple[str, list[str]]] = {
    "hydroelastic": ("_hydroelastic", []),
    "point_pads": ("", []),
    "point_pads_filtered": ("_point_filtered", []),
    "all_point": ("", ["plant_config.contact_model=point"]),
    "rigid_pads": ("_rigid", []),
    "coarse_compliant_pads": ("_coarse", []),
    "stiff_coarse_compliant_pads": ("_stiff_coarse", []),
    "coarse_rigid_pads": ("_coarse_rigid", []),
    "point_pads_sap_rigid0": ("", ["plant_config.sap_near_rigid_threshold=0"]),
    "point_pads_2ms": ("", ["plant_config.time_step=0.002"]),
    "hydroelastic_2ms": ("_hydroelastic", ["plant_config.time_step=0.002"]),
    "no_couplers": ("", []),
}


def _two_ms_overrides(overrides: list[str]) -> list[str]:
    """A 2 ms step keeps the grasp only with the hand's virtual joint inertia scaled with the
    step (0.005 instead of 0.01 kg m^2). Where the scenario scales it itself (a scenario
    module with ``effective_controller_config``), nothing is added."""
    import drake_hds.scenario as scenario_module

    if "plant_config.time_step=0.002" not in overrides:
        return overrides
    if hasattr(scenario_module, "effective_controller_config"):
        return overrides
    return [*overrides, "controller.hand_joint_inertia=0.005"]


def _no_coupler_scene(scene: str, directory: Path) -> str:
    """A copy of ``scene``'s directives whose hand has no ``<drake:mimic>`` couplings."""
    hand = (MODELS_DIR / "barrett_hand" / "bh280.sdf").read_text()
    (directory / "bh280_no_couplers.sdf").write_text(re.sub(r"<drake:mimic[^>]*/>", "", hand))
    text = (MODELS_DIR / "scenes" / SCENES[scene]).read_text().replace(
        "package://drake_hds/barrett_hand/bh280.sdf",
        f"file://{directory / 'bh280_no_couplers.sdf'}",
    )
    path = directory / f"{scene}_no_couplers.dmd.yaml"
    path.write_text(text)
    return str(path)


def _grasp(replay, z0: float) -> dict:
    plant = replay.scene.plant
    context = plant.GetMyContextFromRoot(replay.simulator.get_context())
    X = plant.EvalBodyPoseInWorld(context, replay.scene.objects["book"])
    results = plant.get_contact_results_output_port().Eval(context)
    polygons = sum(results.hydroelastic_contact_info(i).contact_surface().num_faces()
                   for i in range(results.num_hydroelastic_contacts()))
    forces = {name.replace("bh_", ""): float(np.linalg.norm(f))
              for name, f in sorted(hand_contact_forces(replay.scene, context,
                                                             replay.scene.objects["book"]).items())}
    return {
        "rise": float(X.translation()[2] - z0),
        "tilt_deg": np.degrees(RollPitchYaw(X.rotation()).vector()).round(1).tolist(),
        "constraints": results.num_point_pair_contacts() + polygons,
        "finger_forces": forces,
        "wrist_force_z": float(wrist_wrench_in_world(replay.scene, context).translational()[2]),
    }


def _time_replay(scenario, recording, repeats: int, free_only: bool = False) -> dict:
    h = recording.time_step
    tc = recording.contact_time
    if tc is None:
        raise RuntimeError(f"{scenario.scene}: the hand never touched the book")
    boundaries = [tc] if free_only else [tc, recording.duration]
    best = None
    for _ in range(repeats):
        replay = build_replay(scenario, recording)
        plant = replay.scene.plant
        z0 = plant.EvalBodyPoseInWorld(
            plant.GetMyContextFromRoot(replay.simulator.get_context()),
            replay.scene.objects["book"]).translation()[2]
        segments = time_segments(replay.simulator, boundaries, h)["segments"]
        best = segments if best is None else [
            min(a, b, key=lambda s: s["wall_time"]) for a, b in zip(best, segments, strict=True)]
    figures = {"free_ms": best[0]["ms_per_step"]}
    if not free_only:
        figures["contact_ms"] = best[1]["ms_per_step"]
        figures["ratio"] = figures["contact_ms"] / figures["free_ms"]
        figures["wall_per_sim_s"] = (best[0]["wall_time"] + best[1]["wall_time"]) / (
            recording.duration)
        figures["grasp"] = _grasp(replay, z0)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="book_upright", choices=sorted(SCENES))
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--settings", default=",".join(SETTINGS))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "bench_contact"))
    parser.add_argument("--reuse", action="store_true",
                        help="replay the recordings of an earlier run found in --cache")
    args = parser.parse_args()
    HAND_CONTACTS.update(EXTRA_HAND_CONTACTS)
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    base = [f"duration={args.duration:g}"] if args.duration else []
    names = [n for n in args.settings.split(",") if n]
    for name in names:
        if name not in SETTINGS:
            raise SystemExit(f"--settings: unknown {name!r}; known: {', '.join(SETTINGS)}")
    print(f"{args.scene}: ms per plant step (fastest of {args.repeats} replays)")
    for name in names:
        suffix, overrides = SETTINGS[name]
        if name == "no_couplers":
            recording_name = "point_pads"
            path = cache / f"{args.scene}.{recording_name}.npz"
            if not path.is_file():
                print("  no_couplers: needs the point_pads recording first")
                continue
            recording = ActuationRecording.load(path)
            scene = _no_coupler_scene(args.scene, cache)
            scenario = load_scenario("undisturbed", [*base, f"scene={scene}"])
            with_couplers = load_scenario("undisturbed", [*base, f"scene={args.scene}"])
            a = _time_replay(with_couplers, recording, args.repeats, free_only=True)
            b = _time_replay(scenario, recording, args.repeats, free_only=True)
            print(f"  {name:24s} free {b['free_ms']:.3f} ms/step without the couplers, "
                  f"{a['free_ms']:.3f} with them")
            continue
        scenario = load_scenario("undisturbed", _two_ms_overrides(
            [*base, f"scene={args.scene}{suffix}", *overrides]))
        path = cache / f"{args.scene}.{name}.npz"
        if args.reuse and path.is_file():
            recording = ActuationRecording.load(path)
        else:
            recording = record_actuation(scenario)
            recording.save(path)
        f = _time_replay(dataclasses.replace(scenario), recording, args.repeats)
        g = f["grasp"]
        fingers = ", ".join(f"{k} {v:.1f}" for k, v in g["finger_forces"].items())
        print(f"  {name:24s} free {f['free_ms']:.3f}  in contact {f['contact_ms']:.3f}  "
              f"ratio {f['ratio']:.2f}  floor {f['wall_per_sim_s']:.3f} s/sim s  "
              f"(hierarchy run {recording.wall_time / recording.duration:.2f} s/sim s, contact "
              f"at {recording.contact_time:.3f} s)")
        print(f"  {'':24s} end: book rise {100 * g['rise']:.1f} cm, rpy {g['tilt_deg']} deg, "
              f"{g['constraints']} contact constraints, forces on the book [N]: {fingers}; "
              f"wrist F/T f_z {g['wrist_force_z']:.2f} N")


if __name__ == "__main__":
    main()
