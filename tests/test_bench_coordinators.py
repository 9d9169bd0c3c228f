"""benchmarks/bench_coordinators.py: the sweep commands it runs and the table it writes."""

import argparse

import pytest
from benchmark_modules import load_benchmark
from pydrake.systems.framework import DiagramBuilder

from drake_hds.cli.sweep import add_sweep_arguments
from drake_hds.errors import InputError
from drake_hds.robot import add_robot_scene
from drake_hds.scenario import initialize_context, load_scenario
from drake_hds.sweep.plan import Vary


@pytest.fixture(scope="module")
def bench(repo_root):
    yield from load_benchmark(repo_root, "bench_coordinators")


def _column(label, successes, runs, lift):
    return {
        "label": label,
        "success": {"runs": runs, "successes": successes, "rate": successes / runs,
                    "ci95": [0.1, 0.9]},
        "lift_time": {"n": successes, "median": lift},
        "reaction_time": {"n": 0, "median": None},
        "max_torque_jump": {"n": runs, "median": 2.25},
        "hand_rms_jerk": {"n": runs, "median": 270.0},
    }


def test_each_scenario_is_one_compare_sweep_that_the_sweep_parser_reads(bench, tmp_path):
    parser = argparse.ArgumentParser()
    add_sweep_arguments(parser)
    for scenario in bench.SCENARIOS:
        command = bench.sweep_command(scenario, trials=3, workers=1, seed=4, out=tmp_path)
        assert command[:3] == ["drake-hds", "sweep", scenario]
        args = parser.parse_args(command[2:])
        assert args.trials == 3 and args.seed == 4
        assert "coordinator=activation_dynamics,behaviour_tree" in command
        assert ("predictor.enabled=false" in command) == (scenario != "obstacle")


def test_overrides_go_to_every_sweep_after_the_predictor_switch(bench, tmp_path):
    for scenario in bench.SCENARIOS:
        command = bench.sweep_command(scenario, trials=3, workers=1, seed=0, out=tmp_path,
                                      overrides=("behaviour_tree.blend_time=0.2",))
        i = command.index("behaviour_tree.blend_time=0.2")
        assert command[i - 1] == "--set"
        if scenario != "obstacle":
            assert command.index("predictor.enabled=false") < i


def test_table_puts_the_coordinators_side_by_side(bench, tmp_path):
    reports = {"falling_book": {"columns": [
        _column("coordinator=activation_dynamics", 9, 10, 7.6),
        _column("coordinator=behaviour_tree", 10, 10, 6.9),
    ]}}
    commands = {"falling_book": bench.sweep_command(
        "falling_book", trials=10, workers=2, seed=0, out=tmp_path)}
    text = bench.table(reports, commands)
    assert "| falling_book | success | 9/10 (90%, 10-90%) | 10/10 (100%, 10-90%) |" in text
    assert "| falling_book | median lift time [s] | 7.6 | 6.9 |" in text
    assert "| falling_book | median reaction time [s] | - | - |" in text
    assert "| falling_book | median largest arm-torque jump at a switch [N m] | 2.25 | 2.25 |" \
        in text
    assert "drake-hds sweep falling_book --trials 10" in text


def test_table_counts_obstacle_contacts_where_the_reports_have_them(bench, tmp_path):
    columns = [_column("coordinator=activation_dynamics", 9, 10, 5.4),
               _column("coordinator=behaviour_tree", 10, 10, 3.4)]
    columns[0]["obstacle_contacts"] = {"runs": 10, "touched": 0}
    columns[1]["obstacle_contacts"] = {"runs": 10, "touched": 3}
    reports = {"obstacle": {"columns": columns},
               "undisturbed": {"columns": [_column("a", 1, 1, 3.0), _column("b", 1, 1, 3.0)]}}
    commands = {s: bench.sweep_command(s, trials=10, workers=2, seed=0, out=tmp_path)
                for s in reports}
    text = bench.table(reports, commands)
    assert "| obstacle | runs touching the obstacle | 0/10 | 3/10 |" in text
    assert "| undisturbed | runs touching" not in text


@pytest.mark.parametrize("scenarios", ["slipp", "", "slip,,nope"])
def test_unknown_scenarios_exit_2_before_any_sweep(bench, scenarios, capsys, tmp_path):
    assert bench.main(["--scenarios", scenarios, "--out", str(tmp_path)]) == 2
    assert "--scenarios: expected names from undisturbed, falling_book" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_obstacle_draws_never_start_the_book_inside_the_box(bench):
    """Every corner of the box the obstacle trials draw the book's position from is a start
    that the scenario accepts (a book more than 1 mm inside the box is an input error); one
    step past the near side of that box is not."""
    varies = [Vary.parse(text) for text in bench.SCENARIOS["obstacle"]]
    assert sorted(v.key for v in varies) == ["objects.book.position.0", "objects.book.position.1"]
    builder = DiagramBuilder()
    scene = add_robot_scene(builder, scene=load_scenario("obstacle").scene)
    context = builder.Build().CreateDefaultContext()

    def start(x, y):
        scenario = load_scenario("obstacle", [f"objects.book.position.0={x}",
                                              f"objects.book.position.1={y}"])
        initialize_context(scenario, scene, context)

    (x_low, x_high), (y_low, y_high) = (
        v.numbers for v in sorted(varies, key=lambda v: v.key))
    for x in (x_low, x_high):
        for y in (y_low, y_high):
            start(x, y)
    with pytest.raises(InputError, match="inside"):
        start(x_low - 0.01, 0.5 * (y_low + y_high))
