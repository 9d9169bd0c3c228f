"""benchmarks/bench_workspace.py: its pose set and the overrides it runs them with (no
simulation)."""

import numpy as np
import pytest
from benchmark_modules import load_benchmark

from drake_hds.errors import SimulationDivergedError
from drake_hds.scenario import load_scenario


@pytest.fixture(scope="module")
def bench(repo_root):
    yield from load_benchmark(repo_root, "bench_workspace")


def test_poses_are_deterministic_for_a_seed(bench):
    a = bench.workspace_poses(upright=16, flat=12, seed=0)
    assert a == bench.workspace_poses(upright=16, flat=12, seed=0)
    assert a != bench.workspace_poses(upright=16, flat=12, seed=1)
    assert [p.kind for p in a] == ["upright"] * 16 + ["flat"] * 12
    assert [p.index for p in a] == [*range(16), *range(12)]
    # Each kind has its own random stream: one count does not move the other kind's poses.
    assert bench.workspace_poses(upright=16, flat=0, seed=0) == a[:16]
    assert bench.workspace_poses(upright=0, flat=12, seed=0) == a[16:]


def test_default_counts(bench):
    poses = bench.workspace_poses()
    assert sum(p.kind == "upright" for p in poses) >= 16
    assert sum(p.kind == "flat" for p in poses) >= 12


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_poses_lie_in_their_regions(bench, seed):
    expected = {
        "upright": ("book_upright", (0.72, 0.88), (-0.50, -0.30), 0.87, (0.0, 0.0)),
        "flat": ("book_flat", (0.55, 0.80), (-0.40, -0.10), 0.765, (90.0, 0.0)),
    }
    for pose in bench.workspace_poses(upright=16, flat=12, seed=seed):
        scene, (x0, x1), (y0, y1), z, roll_pitch = expected[pose.kind]
        x, y, pz = pose.p_WB
        assert pose.scene == scene
        assert x0 <= x <= x1 and y0 <= y <= y1, pose
        assert pz == z
        assert pose.rpy_WB_deg[:2] == roll_pitch
        assert -20.0 <= pose.rpy_WB_deg[2] <= 20.0, pose


@pytest.mark.parametrize("kind, n", [("upright", 16), ("flat", 12)])
def test_poses_spread_over_every_quarter_of_each_range(bench, kind, n):
    region = bench.REGIONS[kind]
    poses = [p for p in bench.workspace_poses(upright=16, flat=12, seed=0) if p.kind == kind]
    assert len(poses) == n
    for values, (low, high) in (
        ([p.p_WB[0] for p in poses], region.x),
        ([p.p_WB[1] for p in poses], region.y),
        ([p.rpy_WB_deg[2] for p in poses], region.yaw_deg),
    ):
        quarters = np.floor((np.array(values) - low) / (high - low) * 4).clip(0, 3)
        assert set(quarters.astype(int)) == {0, 1, 2, 3}, values


def test_latin_hypercube_has_one_point_per_stratum(bench):
    unit = bench.latin_hypercube(10, 3, np.random.default_rng(3))
    assert unit.shape == (10, 3)
    for column in unit.T:
        assert sorted(np.floor(column * 10).astype(int)) == list(range(10))


def test_overrides_load_as_the_pose(bench):
    for pose in bench.workspace_poses(upright=4, flat=4, seed=0):
        overrides = bench.pose_overrides(pose, duration=8.0)
        scenario = load_scenario(bench.SCENARIO, overrides)
        assert scenario.scene == pose.scene
        assert scenario.name == f"{pose.kind}_{pose.index}"
        start = scenario.objects["book"]
        np.testing.assert_allclose(start.position, pose.p_WB, rtol=0, atol=1e-12)
        np.testing.assert_allclose(start.rpy_deg, pose.rpy_WB_deg, rtol=0, atol=1e-12)
        assert scenario.duration == 8.0


def test_extra_overrides_come_last_and_win(bench):
    pose = bench.workspace_poses(upright=1, flat=0)[0]
    overrides = bench.pose_overrides(pose, duration=8.0, extra=["duration=1.5"])
    assert overrides[-1] == "duration=1.5"
    assert load_scenario(bench.SCENARIO, overrides).duration == 1.5


def test_failure_cause(bench):
    assert bench.failure_cause({"success": True}) is None
    assert bench.failure_cause({"success": False, "error": "t = 1 s: diverged"}) == (
        "t = 1 s: diverged"
    )
    cause = bench.failure_cause({"success": False, "skill": None, "final_object_height": 0.002,
                                 "fingers_in_contact": ["1"]})
    assert "book not lifted (final height 0.2 cm" in cause
    assert "fewer than 2 fingers in contact (1)" in cause
    assert "no skill completed" in cause
    cause = bench.failure_cause({"success": False, "skill": "Top", "final_object_height": 0.15,
                                 "fingers_in_contact": []})
    assert cause == "fewer than 2 fingers in contact (none); skill Top completed"


def test_a_run_that_raises_is_a_failure_with_its_message(bench, tmp_path, monkeypatch):
    def diverge(scenario, *, out_dir, progress, wall_timeout):
        raise SimulationDivergedError("t = 0.1000 s: the plant state of 'plant' is not finite")

    monkeypatch.setattr(bench, "run_scenario", diverge)
    pose = bench.workspace_poses(upright=1, flat=0)[0]
    record = bench.run_pose(pose, bench.pose_overrides(pose, duration=1.0), tmp_path, 10.0)
    assert record["success"] is False
    assert record["cause"] == "t = 0.1000 s: the plant state of 'plant' is not finite"
    assert record["book_position"] == list(pose.p_WB)


def test_success_rates(bench):
    records = [{"kind": "upright", "success": True}, {"kind": "upright", "success": False},
               {"kind": "flat", "success": True}]
    rates = bench.success_rates(records)
    assert rates["upright"] == {"runs": 2, "successes": 1, "rate": 0.5}
    assert rates["flat"] == {"runs": 1, "successes": 1, "rate": 1.0}
    assert rates["overall"] == {"runs": 3, "successes": 2, "rate": pytest.approx(2 / 3)}
    assert bench.success_rates([])["overall"]["rate"] is None


def test_list_prints_the_poses_without_running(bench, capsys, tmp_path):
    out = tmp_path / "never_written"
    assert bench.main(["--list", "--upright", "2", "--flat", "1", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("upright  0") and lines[2].startswith("flat     0")
    assert "--set scene=book_flat" in lines[2]
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["--upright", "-1"], ["--jobs", "0"], ["--flat-duration", "0"], ["--set", "duration=-1"],
    ["--set", "no_such_key=1"],
])
def test_bad_arguments_exit_2(bench, argv, capsys):
    with pytest.raises(SystemExit) as info:
        bench.main([*argv, "--list"])
    assert info.value.code == 2
    assert "error" in capsys.readouterr().err


def test_json_is_checked_before_running(bench, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        bench.main(["--list", "--json", str(tmp_path / "missing" / "bench.json")])
    assert info.value.code == 2
    assert "does not exist" in capsys.readouterr().err
