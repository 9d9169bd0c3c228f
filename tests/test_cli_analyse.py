"""``drake-hds analyse neuron``: the JSON the issue specifies, and one-line errors."""

import json
import subprocess
import sys

import pytest

from drake_hds.cli import main
from drake_hds.neural.analysis import (
    NeuronParams,
    bifurcation_stimuli_by_scan,
    neuron_fixed_points,
)


@pytest.mark.parametrize("kappa", [0.0, 0.1])
def test_json_gives_bifurcations_and_fixed_points(tmp_path, kappa, capsys):
    out = tmp_path / "out.json"
    assert main(["analyse", "neuron", "--kappa", str(kappa), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["params"] == {"h": -1.8, "w0": 3.6, "beta": 5.0, "kappa": kappa, "tau": 0.1}
    neuron = NeuronParams(kappa=kappa)
    scan = bifurcation_stimuli_by_scan(neuron)
    assert data["bifurcation_stimuli"] == pytest.approx(scan, abs=1e-4)
    # Fig. 2: upper point destabilised below about -1, lower one above about +1.
    s_lower, s_upper = data["bifurcation_stimuli"]
    assert -1.1 < s_lower < -0.95 and 0.95 < s_upper < 1.1
    stimuli = [entry["stimulus"] for entry in data["fixed_points"]]
    assert stimuli == [-2.0, -1.0, 0.0, 1.0, 2.0]
    for entry in data["fixed_points"]:
        expected = neuron_fixed_points(neuron, entry["stimulus"])
        assert [p["u"] for p in entry["points"]] == pytest.approx([p.u for p in expected])
        assert [p["stable"] for p in entry["points"]] == [p.stable for p in expected]
        assert set(entry["points"][0]) == {"u", "stable", "eigenvalue"}
    assert [len(e["points"]) for e in data["fixed_points"]] == [1, 3, 3, 3, 1]
    threshold = data["responsibility_threshold"]
    assert threshold["a_AD"] == 1.0 and threshold["w_e"] == 2.0 and threshold["w_r"] == 2.0
    assert threshold["r"] == pytest.approx(1 - (2 - s_upper) / 2, abs=1e-9)
    # The readable table is printed too.
    printed = capsys.readouterr().out
    assert "s_lower" in printed and "switches on for r >" in printed


def test_plot_is_written(tmp_path):
    plot = tmp_path / "fig2.png"
    assert main(["analyse", "neuron", "--plot", str(plot)]) == 0
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".fig2*")), "no temporary file is left behind"


@pytest.mark.parametrize(
    "args, message",
    [
        (["--tau", "-1"], "--tau: expected tau > 0 s, got -1.0"),
        (["--beta", "0"], "--beta: expected beta > 0"),
        (["--h", "nan"], "--h: expected a finite number"),
        (["--h", "abc"], "argument --h: invalid float value: 'abc'"),
        (["--plot", "{tmp}/fig.jpg"], "--plot {tmp}/fig.jpg: expected a file name ending in .png"),
        (["--json", "{tmp}/missing/out.json"], "the directory {tmp}/missing does not exist"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    args = [a.format(tmp=tmp_path) for a in args]
    result = subprocess.run(
        [sys.executable, "-m", "drake_hds.cli", "analyse", "neuron", *args,
         "--json", str(tmp_path / "ok.json")] if "--json" not in args else
        [sys.executable, "-m", "drake_hds.cli", "analyse", "neuron", *args],
        capture_output=True, text=True, check=False,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert message.format(tmp=tmp_path) in lines[0]
    assert result.stdout == ""
    # Nothing is written when the input is bad.
    assert not (tmp_path / "ok.json").exists()
