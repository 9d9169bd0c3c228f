"""Run outputs: events, diagram graphs, figures."""

import shutil

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Gain

from drake_hds.outputs.diagram_graph import write_diagram_graph
from drake_hds.outputs.events import crossing_events, first_time_above, time_above_to_the_end
from drake_hds.outputs.figures import (
    figure_predicted_cost,
    figure_sequence_reentry,
    figure_skill_signals,
)


def test_crossing_events_are_the_first_samples_past_the_threshold():
    t = np.linspace(0.0, 4.0, 401)
    values = 0.5 + 0.6 * np.sin(np.pi * (t - 0.305))
    events = crossing_events(t, values)
    # Crossings at 0.305, 1.305, 2.305, 3.305 s; samples every 0.01 s: the first one past counts.
    np.testing.assert_allclose(events["on"], [0.31, 2.31], atol=1e-9)
    np.testing.assert_allclose(events["off"], [1.31, 3.31], atol=1e-9)
    step = crossing_events(np.array([0.0, 0.5, 1.0]), np.array([0.0, 1.0, 1.0]))
    assert step == {"on": [0.5], "off": []}
    # 0.5 + 0.6 sin(x) > 1 first for x > asin(5 / 6); samples every 0.01 s.
    expected = 0.305 + np.arcsin(5 / 6) / np.pi
    assert first_time_above(t, values, 1.0) == pytest.approx(expected, abs=0.011)
    assert first_time_above(t, values, 2.0) is None
    with pytest.raises(ValueError, match="two equal 1-D arrays"):
        crossing_events(t, values[:-1])


def test_time_above_to_the_end_skips_earlier_excursions():
    """A book that bounces when it tips over (0.2 to 0.3 s above) and is lifted at 0.7 s."""
    t = np.linspace(0.0, 1.0, 11)
    height = np.array([0, 0, 0.02, 0.02, 0, 0, 0, 0.03, 0.1, 0.15, 0.2])
    assert time_above_to_the_end(t, height, 0.01) == pytest.approx(0.7)
    assert first_time_above(t, height, 0.01) == pytest.approx(0.2)
    # Not above at the end: not lifted.
    assert time_above_to_the_end(t, height[::-1], 0.01) is None
    assert time_above_to_the_end(t, np.full(11, 0.5), 0.01) == 0.0


def _small_diagram():
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("source", ConstantVectorSource([1.0]))
    gain = builder.AddNamedSystem("gain", Gain(2.0, 1))
    builder.Connect(source.get_output_port(), gain.get_input_port())
    return builder.Build()


def test_diagram_graph_is_written_with_svg_where_graphviz_exists(tmp_path):
    svg = write_diagram_graph(_small_diagram(), tmp_path / "diagram.dot")
    text = (tmp_path / "diagram.dot").read_text()
    assert text.startswith("digraph") and "gain" in text and "source" in text
    if shutil.which("dot"):
        assert svg == tmp_path / "diagram.svg"
        assert "<svg" in svg.read_text()
    else:
        assert svg is None


def test_diagram_graph_without_graphviz_writes_only_dot(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert write_diagram_graph(_small_diagram(), tmp_path / "diagram.dot") is None
    assert (tmp_path / "diagram.dot").exists()
    assert not (tmp_path / "diagram.svg").exists()


def test_skill_figure_has_one_panel_per_signal():
    t = np.linspace(0, 1, 11)
    data = np.vstack([t, 1 - t])
    fig = figure_skill_signals(
        t, names=["a", "b"], goal_distance=data, stimulus=data, potential=data,
        activation=data, object_height=t * 0.1,
    )
    assert len(fig.axes) == 5
    assert len(fig.axes[1].lines) == 2
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), t * 10.0)


def test_predicted_cost_figure_without_stimulus_has_the_cost_and_activation_panels():
    """The tree has no stimulus: its Fig. 7 shows C and the skills' activations only."""
    t = np.linspace(0, 1, 11)
    activation = np.vstack([1 - t, t])
    fig = figure_predicted_cost(t, predicted_cost=t, names=["Frontal", "Top"],
                                activation=activation)
    assert len(fig.axes) == 2
    np.testing.assert_allclose(fig.axes[1].lines[1].get_ydata(), t)
    with_terms = figure_predicted_cost(
        t, predicted_cost=t, names=["Frontal", "Top"], activation=activation,
        stimulus_terms=np.zeros((2, 2, 11)), term_names=["a", "b"])
    assert len(with_terms.axes) == 4


def test_reentry_figure_marks_each_second_rise_and_shades_the_disturbance():
    t = np.linspace(0.0, 4.0, 401)
    # "close" comes on, goes off at 2 s (its p rises) and comes on again at 3 s.
    close = ((t > 0.5) & (t < 2.0)) | (t > 3.0)
    lift = (t > 1.0) & (t < 2.2)
    p_close = np.where((t > 1.9) & (t < 2.1), 1.0, 0.0)
    fig = figure_sequence_reentry(
        t,
        prediction_errors={"close": p_close, "lift": np.zeros_like(t)},
        activations={"close": close.astype(float), "lift": lift.astype(float)},
        object_height=np.where(lift, 0.05, 0.0),
        disturbance_windows=[(1.8, 2.3)],
    )
    p_ax, a_ax, h_ax = fig.axes
    np.testing.assert_array_equal(p_ax.lines[0].get_ydata(), p_close)
    marks = [line for line in a_ax.lines if line.get_label().endswith(" again")]
    assert [line.get_label() for line in marks] == ["close again"]  # not the first rise
    np.testing.assert_allclose(marks[0].get_xdata(), [3.01])
    assert all(len(ax.patches) == 1 for ax in fig.axes)  # the shaded window
    np.testing.assert_allclose(max(h_ax.lines[0].get_ydata()), 5.0)
