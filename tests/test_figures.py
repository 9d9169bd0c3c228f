"""The run's figures read at a glance, checked on the drawn figures of a short real run and
on recorded-like signals: no legend on a plotted line, no text outside the figure, one
colour and style per line with every line in a legend, activations and f(u) on [0, 1], a
height axis never magnifying noise, no axis for a series that is not there, titles naming
the overrides; and the run's replay.html, opened in a headless Chromium, shows the robot
and the object."""

import itertools
import json
import shutil
import subprocess

import matplotlib.image
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.text import Text

import drake_hds.scenario.run as run_module
from drake_hds.outputs.figures import (
    MIN_HEIGHT_SPAN_CM,
    UNIT_RANGE,
    figure_activations,
    figure_disturbance_response,
    figure_predicted_cost,
    figure_sequence_reentry,
    figure_skill_signals,
    line_styles,
    wrap_title,
)
from drake_hds.scenario import load_scenario, run_scenario
from drake_hds.scenario.figures import draw_figures, run_title

#: The short run: falling_book's push (1.2 to 1.35 s) and the first switch of skills.
OVERRIDES = ["duration=1.4"]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """falling_book for 1.4 s with a Meshcat recording: (out dir, file name -> figure drawn
    from the run's own diagram, signals and summary)."""
    from pydrake.geometry import Meshcat

    out = tmp_path_factory.mktemp("figures") / "run"
    drawn = {}
    write = run_module.write_figures

    def write_and_keep(built, signals, summary, out_dir, *, overrides=()):
        drawn.update(draw_figures(built, signals, summary, overrides=overrides))
        write(built, signals, summary, out_dir, overrides=overrides)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(run_module, "write_figures", write_and_keep)
        run_scenario(load_scenario("falling_book", OVERRIDES), out_dir=out, meshcat=Meshcat(),
                     progress=False, overrides=OVERRIDES)
    return out, drawn


def _draw(fig: Figure):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _legends(fig: Figure) -> list[Legend]:
    return [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]


def _line_vertices(line) -> np.ndarray:
    """(M, 2) display coordinates of the drawn vertices of ``line``: finite, and inside its
    axes (what the axes clip away is not drawn)."""
    xy = np.asarray(line.get_xydata(), dtype=float)
    xy = xy[np.isfinite(xy).all(axis=1)]
    if not len(xy):
        return np.zeros((0, 2))
    points = line.get_transform().transform(xy)
    box = line.axes.bbox
    inside = ((points[:, 0] >= box.x0 - 0.5) & (points[:, 0] <= box.x1 + 0.5)
              & (points[:, 1] >= box.y0 - 0.5) & (points[:, 1] <= box.y1 + 0.5))
    return points[inside]


def _drawn_tick_labels(axis) -> list[Text]:
    """The tick labels ``axis`` draws: those of its ticks within its view (the rest are not
    drawn, their positions stale)."""
    low, high = sorted(axis.get_view_interval())
    margin = 1e-9 * (high - low)
    return [label for tick in axis.get_major_ticks()
            if tick.get_loc() is not None and low - margin <= tick.get_loc() <= high + margin
            for label in (tick.label1, tick.label2) if label.get_visible()]


def assert_reads_well(fig: Figure, name: str) -> None:
    """The checks every figure passes (``name`` says which one failed)."""
    renderer = _draw(fig)
    canvas = fig.bbox
    legends = _legends(fig)
    for legend in legends:
        box = legend.get_window_extent(renderer)
        # No vertex of any line of the figure inside the legend box ...
        for ax in fig.axes:
            for line in ax.get_lines():
                points = _line_vertices(line)
                inside = ((points[:, 0] > box.x0) & (points[:, 0] < box.x1)
                          & (points[:, 1] > box.y0) & (points[:, 1] < box.y1))
                assert not inside.any(), (name, line.get_label(), "under the legend")
        # ... and the box outside every panel's data area.
        for ax in fig.axes:
            overlap = (min(box.x1, ax.bbox.x1) - max(box.x0, ax.bbox.x0),
                       min(box.y1, ax.bbox.y1) - max(box.y0, ax.bbox.y0))
            assert min(overlap) <= 1.0, (name, "legend over the panel", ax.get_ylabel())
    # Nothing clipped: every drawn text and every panel with its labels inside the canvas.
    texts = list(fig.texts)  # the title
    for ax in fig.axes:
        texts += [ax.title, ax.xaxis.label, ax.yaxis.label]
        texts += _drawn_tick_labels(ax.xaxis) + _drawn_tick_labels(ax.yaxis)
    for legend in legends:
        texts += list(legend.get_texts())
    for text in texts:
        assert isinstance(text, Text)
        if not text.get_visible() or not text.get_text():
            continue
        box = text.get_window_extent(renderer)
        assert (box.x0 >= canvas.x0 - 1 and box.x1 <= canvas.x1 + 1
                and box.y0 >= canvas.y0 - 1 and box.y1 <= canvas.y1 + 1), (
            name, text.get_text(), "clipped")
    for ax in fig.axes:
        box = ax.get_tightbbox(renderer)
        assert (box.x0 >= canvas.x0 - 1 and box.x1 <= canvas.x1 + 1
                and box.y0 >= canvas.y0 - 1 and box.y1 <= canvas.y1 + 1), (name, "clipped")
    # Every line named: in a legend, or the only line of its panel, named by its y label;
    # the lines of one panel told apart by colour or style.
    named = {text.get_text() for legend in legends for text in legend.get_texts()}
    for ax in fig.axes:
        lines = [line for line in ax.get_lines() if not line.get_label().startswith("_")]
        assert {line.get_label() for line in lines} <= named, (name, ax.get_ylabel())
        data = [line for line in ax.get_lines() if len(line.get_xdata()) > 2]
        assert len(data) == 1 and ax.get_ylabel() or all(
            line in lines for line in data), (name, ax.get_ylabel(), "a line without a name")
        for a, b in itertools.combinations(lines, 2):
            if a.get_label() == b.get_label():
                continue
            distance = np.linalg.norm(np.subtract(to_rgb(a.get_color()), to_rgb(b.get_color())))
            assert distance > 0.2 or a.get_linestyle() != b.get_linestyle(), (
                name, a.get_label(), b.get_label(), "alike")
    # Activations and f(u) on the unit range; heights over at least MIN_HEIGHT_SPAN_CM.
    for ax in fig.axes:
        label = ax.get_ylabel()
        if "activation" in label or "f(u)" in label or "cost C" in label:
            np.testing.assert_allclose(ax.get_ylim(), UNIT_RANGE, atol=1e-12, err_msg=name)
        if "height" in label:
            low, high = ax.get_ylim()
            assert high - low >= MIN_HEIGHT_SPAN_CM - 1e-9, (name, ax.get_ylim())


def test_every_figure_of_a_short_run_reads_well_and_is_titled_with_its_overrides(short_run):
    out, drawn = short_run
    assert set(drawn) == {"Grasp-Box.png", "Frontal.png", "Top.png", "Slide-and-Grasp.png",
                          "activations.png", "Grasp-Box.predicted_cost.png"}
    for name, fig in drawn.items():
        assert (out / name).stat().st_size > 0, name
        assert_reads_well(fig, name)
        title = fig.get_suptitle().replace("\n", " ")
        assert title.startswith("falling_book (--set duration=1.4): "), title
    # Every legend entry names a line of the run: each child in its skill's figure.
    legend = drawn["Frontal.png"].axes[1].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == [
        "Pre-Grasp", "Grasp", "Fingers-Open", "Fingers-Close", "Lift"]
    # No contact is predicted in this run: the cost panel has no first-contact axis.
    cost = drawn["Grasp-Box.predicted_cost.png"]
    signals = np.load(out / "signals.npz")
    assert not np.isfinite(signals["predicted_first_collision_time"]).any()
    assert len(cost.axes) == 2 + 3  # C, f(u), the three skills' stimulus terms
    assert all("first contact" not in ax.get_ylabel() for ax in cost.axes)
    # The push is marked in every panel of activations.png and named in its legend.
    summary = json.loads((out / "summary.json").read_text())
    activations = drawn["activations.png"]
    start, end = summary["disturbance_windows"][0]
    assert (start, end) == pytest.approx((1.2, 1.35))
    for ax in activations.axes:
        (span,) = ax.patches
        assert span.get_x() == pytest.approx(start)
        assert span.get_width() == pytest.approx(end - start)
    names = [t.get_text() for t in activations.axes[0].get_legend().get_texts()]
    assert names[-2:] == ["disturbance", "disturbance starts"]
    assert len(names) == 12 + 2  # the twelve primitives, each with its entry


def _signals(k: int = 201):
    t = np.linspace(0.0, 2.0, k)
    rise = 1.0 / (1.0 + np.exp(-(t - 1.0) * 20.0))
    return t, rise


def test_a_skill_that_never_runs_is_flat_on_the_unit_range():
    """A skill never on (outputs ~1e-4) is not drawn as a full-height sigmoid of noise, and a
    height that changes by 1e-5 m is drawn flat on a 5 cm axis, as the table is."""
    t, rise = _signals()
    tiny = 1.25e-4 * rise
    fig = figure_skill_signals(
        t, names=["a", "b"], goal_distance=np.vstack([1 - rise, rise]),
        stimulus=np.vstack([rise, -rise]), potential=np.vstack([rise - 3, -rise - 3]),
        activation=np.vstack([tiny, tiny / 2]), object_height=1e-5 * rise, title="flat")
    assert_reads_well(fig, "flat")
    height, activation = fig.axes[0], fig.axes[-1]
    assert activation.get_ylim() == pytest.approx(UNIT_RANGE)
    low, high = height.get_ylim()
    assert high - low == pytest.approx(MIN_HEIGHT_SPAN_CM)
    assert low < 0.0 < 1e-3 < high  # the height, 0.001 cm, near the axis' bottom
    # A real lift keeps its own range.
    lifted = figure_skill_signals(
        t, names=["a"], goal_distance=rise[None], stimulus=None, potential=None,
        activation=rise[None], object_height=0.18 * rise)
    assert lifted.axes[0].get_ylim()[1] == pytest.approx(18.0, rel=0.1)
    assert lifted.axes[-1].get_ylabel() == "activation"


def test_predicted_cost_draws_the_first_contact_axis_only_where_a_contact_was_predicted():
    t, rise = _signals()
    activation = np.vstack([1 - rise, rise])
    terms = np.stack([np.vstack([rise, -rise]) * (j + 1) for j in range(6)])
    term_names = [f"term {j}" for j in range(6)]
    never = figure_predicted_cost(t, predicted_cost=rise, names=["Frontal", "Top"],
                                  activation=activation, stimulus_terms=terms,
                                  term_names=term_names,
                                  first_collision_time=np.full_like(t, np.inf))
    assert len(never.axes) == 4
    assert_reads_well(never, "no contact")
    first = np.where((t > 0.5) & (t < 1.2), 0.8 - 0.2 * t, np.inf)
    contact = figure_predicted_cost(t, predicted_cost=rise, names=["Frontal", "Top"],
                                    activation=activation, stimulus_terms=terms,
                                    term_names=term_names, first_collision_time=first,
                                    title="contact")
    assert len(contact.axes) == 5  # the twin axis of the C panel
    assert_reads_well(contact, "contact")
    twin = contact.axes[-1]
    assert "first contact" in twin.get_ylabel()
    np.testing.assert_array_equal(np.isnan(twin.lines[0].get_ydata()), ~np.isfinite(first))
    entries = [t.get_text() for t in contact.axes[0].get_legend().get_texts()]
    assert entries == ["C", "first predicted contact"]


def test_reentry_and_activation_figures_read_well_with_their_marks_in_legends():
    t = np.linspace(0.0, 4.0, 401)
    close = (((t > 0.5) & (t < 2.0)) | (t > 3.0)).astype(float)
    lift = ((t > 1.0) & (t < 2.2)).astype(float)
    fig = figure_sequence_reentry(
        t, prediction_errors={"close": np.where((t > 1.9) & (t < 2.1), 1.0, 0.0),
                              "lift": np.zeros_like(t)},
        activations={"close": close, "lift": lift}, object_height=np.where(lift, 0.05, 0.0),
        disturbance_windows=[(1.8, 2.3)], title="reentry")
    assert_reads_well(fig, "reentry")
    p_ax, a_ax, _ = fig.axes
    again = [line for line in a_ax.lines if line.get_label() == "close again"]
    assert len(again) == 1 and again[0].get_xdata() == pytest.approx([3.01])
    assert not a_ax.texts and not p_ax.texts  # no text written over the data
    assert "disturbance" in [t.get_text() for t in p_ax.get_legend().get_texts()]
    many = {f"MP {i}": np.clip(t - i * 0.2, 0, 1) for i in range(14)}
    response = figure_disturbance_response(
        t, primitive_activations=many, skill_activations={"A": close, "B": lift},
        disturbance_time=1.8, disturbance_windows=[(1.8, 2.3)], object_height=lift * 0.1,
        title="response")
    assert_reads_well(response, "response")
    styles = [(line.get_color(), line.get_linestyle()) for line in response.axes[0].lines[:14]]
    assert len(set(map(str, styles))) == 14
    assert_reads_well(figure_activations(t, many, title="activations"), "activations")


def test_line_styles_are_distinct_and_long_titles_wrap():
    styles = line_styles(25)
    assert len({(tuple(c), s) for c, s in styles}) == 25
    assert [s for _, s in styles[:10]] == ["-"] * 10 and styles[10][1] == "--"
    assert styles[0][0] == styles[10][0]  # the same colour again, dashed
    push = "disturbances=[{body: book, start: 1.4, duration: 0.15, force: [0, -7, 0]}]"
    title = run_title("undisturbed", [push, "duration=4", "spec.skills.Top.w_p=0"])
    assert title == (f"undisturbed (--set {push}, duration=4, spec.skills.Top.w_p=0)")
    assert run_title("undisturbed") == "undisturbed"
    wrapped = wrap_title(title + ": activations")
    assert max(len(line) for line in wrapped.splitlines()) <= 80
    assert wrapped.replace("\n", " ") == title + ": activations"
    t, rise = _signals()
    fig = figure_activations(t, {"a": rise}, title=title + ": activations")
    assert_reads_well(fig, "long title")
    assert fig.get_suptitle() == wrapped


def test_simulate_titles_the_figures_with_its_set_overrides(tmp_path):
    """Through the command line: the --set texts reach the titles (a 0.2 s run without the
    skills: the scene at rest)."""
    from drake_hds.cli import main

    overrides = ["duration=0.2", "activation_time=.inf", "spec.skills.Top.w_p=0"]
    args = ["simulate", "undisturbed", "--out", str(tmp_path / "run"), "--no-progress"]
    drawn = {}
    write = run_module.write_figures

    def write_and_keep(built, signals, summary, out_dir, *, overrides=()):
        drawn.update(draw_figures(built, signals, summary, overrides=overrides))
        write(built, signals, summary, out_dir, overrides=overrides)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(run_module, "write_figures", write_and_keep)
        assert main(args + [a for o in overrides for a in ("--set", o)]) == 1
    title = drawn["Top.png"].get_suptitle().replace("\n", " ")
    assert title == ("undisturbed (--set duration=0.2, activation_time=.inf, "
                     "spec.skills.Top.w_p=0): Top")
    assert_reads_well(drawn["Top.png"], "Top.png")


def _chromium() -> str | None:
    return next((path for name in ("chromium", "chromium-browser", "google-chrome")
                 if (path := shutil.which(name))), None)


#: Headless Chromium without a GPU renders WebGL in software (SwiftShader), which it does
#: only when asked to. The page is read 8 s (real time) after it opened, once Meshcat's
#: scripts have loaded the recorded scene: with a virtual-time budget instead, one run in
#: three or four never ended here.
CHROMIUM_FLAGS = ["--headless", "--disable-gpu", "--no-sandbox", "--enable-unsafe-swiftshader",
                  "--timeout=8000", "--window-size=800,600"]


def _open_in_chromium(page: str, profile, *args: str) -> str:
    """What headless Chromium prints for ``page`` with ``args`` (a profile of its own, so
    that no other Chromium running takes the page over)."""
    return subprocess.run([_chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args,
                           page], capture_output=True, text=True, timeout=180,
                          check=True).stdout


@pytest.mark.skipif(_chromium() is None, reason="no chromium, chromium-browser or "
                    "google-chrome on PATH (.ci/run installs Debian's chromium)")
def test_replay_html_shows_the_robot_and_the_object_in_a_browser(short_run, tmp_path):
    out, _ = short_run
    page = (out / "replay.html").resolve().as_uri()
    dom = _open_in_chromium(page, tmp_path / "profile", "--dump-dom")
    # Meshcat's scene tree, built by the page's scripts from the recording: every body of
    # the arm and the hand, and the book, under drake/visualizer.
    titles = set(part.split("<")[0] for part in dom.split('<li class="title">')[1:])
    assert {"drake", "visualizer", "book", "table"} <= titles, sorted(titles)
    assert {f"wam_link{i}" for i in range(1, 8)} <= titles
    assert {"bh_base", "bh_finger3_distal"} <= titles
    shot = tmp_path / "replay.png"
    _open_in_chromium(page, tmp_path / "profile", f"--screenshot={shot}")
    image = matplotlib.image.imread(shot)[..., :3]
    assert image.shape[:2] == (600, 800)
    # The rendered scene, not an empty Meshcat page: where the robot stands (the middle of
    # the view) the picture has the robot's black links and the shades of the bodies. (An
    # empty Meshcat page, its floor and grid only, has no pixel darker than 0.25 there and 249
    # colours; this scene 5 % and about 2800.)
    middle = image[60:360, 240:560]
    assert (middle.mean(axis=2) < 0.25).mean() > 0.01
    assert len(np.unique((middle * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 1000
    # The book on the table: its cover's dark red (0.55, 0.08, 0.08), which nothing else in
    # the scene has (about 900 pixels; none in a run that threw the book off the table).
    red, green, blue = image[..., 0], image[..., 1], image[..., 2]
    assert ((red > 0.25) & (red > 2.5 * green) & (red > 2.5 * blue)).sum() > 200
