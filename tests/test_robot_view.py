"""``drake-hds view``: static HTML output, and one-line errors for bad input."""

import base64
import re

import pytest

import drake_hds.cli.view as view
from drake_hds.cli import main


def test_view_writes_static_html(tmp_path, capsys):
    html = tmp_path / "scene.html"
    assert main(["view", "book_flat", "--html", str(html)]) == 0
    text = html.read_text()
    # The static page embeds the meshcat viewer and base64 messages that set the scene's
    # objects; decode them and look for the book, the tool plate and a finger.
    assert "meshcat" in text.lower()
    payloads = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", text)
    decoded = b"".join(base64.b64decode(p) for p in payloads)
    for path in (b"/drake/visualizer/book/book", b"wam_link7", b"bh_finger3_distal"):
        assert path in decoded, path
    assert "wrote" in capsys.readouterr().out


def test_view_unknown_scene_is_one_line(capsys):
    assert main(["view", "no_such_scene"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scene: expected one of" in err[0]


def test_view_bad_duration_and_html_dir(tmp_path, capsys):
    assert main(["view", "--duration", "-1"]) == 2
    assert "--duration: expected a time >= 0 s" in capsys.readouterr().err
    assert main(["view", "--html", str(tmp_path / "missing" / "x.html")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_view_without_meshcat_server_fails_with_one_line(monkeypatch, capsys):
    def no_server():
        raise RuntimeError("Meshcat failed to open a websocket port.\nmore detail")

    monkeypatch.setattr(view, "StartMeshcat", no_server)
    assert main(["view", "--html", "unused.html"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "drake-hds: error: view: cannot start a Meshcat server: "
        "Meshcat failed to open a websocket port."
    ]


@pytest.mark.parametrize("scene", ["book_upright"])
def test_view_records_a_short_simulation(tmp_path, scene):
    html = tmp_path / "replay.html"
    assert main(["view", scene, "--duration", "0.2", "--html", str(html)]) == 0
    assert html.stat().st_size > 100_000
