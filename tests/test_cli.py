"""The command line as a user types it: outputs, stages, and one-line errors that leave nothing behind."""

import subprocess
import sys

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia.nodes.apps import cli
from mixmedia.nodes import standard_graph


@pytest.fixture()
def photo(tmp_path):
    path = tmp_path / "photo.png"
    cv2.imwrite(str(path), data.coffee()[::5, ::5, ::-1])
    return path


def run(*args):
    return cli.main([str(a) for a in args])


def test_render_with_the_default_preset_and_stages(tmp_path, photo, capsys):
    out = tmp_path / "out.png"
    assert run("render", photo, "-o", out, "--stages", tmp_path / "stages") == 0
    rendered, original = cv2.imread(str(out)), cv2.imread(str(photo))
    assert rendered.shape == original.shape and np.abs(rendered.astype(int) - original).mean() > 3
    stages = sorted(p.name for p in (tmp_path / "stages").iterdir())
    for expected in ("detail-detail", "cluster-levels", "close-levels", "paint0-image", "paint1-image", "paint2-image", "fuse1-image", "fuse2-image"):
        assert any(expected in name for name in stages), expected
    levels = cv2.imread(str(next((tmp_path / "stages").glob("*-close-levels.png"))))
    assert len(np.unique(levels.reshape(-1, 3), axis=0)) == 3


def test_levels_filters_and_max_size(tmp_path, photo):
    out = tmp_path / "small.png"
    assert run("render", photo, "-o", out, "--filters", "none,pencil", "--max-size", 60) == 0
    assert max(cv2.imread(str(out)).shape[:2]) == 60
    assert run("render", photo, "-o", tmp_path / "five.png", "--levels", "4") == 0


def test_a_preset_file_and_16_bit_output(tmp_path, photo):
    preset = tmp_path / "mine.json"
    preset.write_text(standard_graph(["none", "watercolor"]).to_json())
    out = tmp_path / "out.tif"
    assert run("render", photo, "-o", out, "--preset", preset, "--bits", "16") == 0
    assert cv2.imread(str(out), cv2.IMREAD_UNCHANGED).dtype == np.uint16


def test_set_and_mute_edit_the_graph_before_the_render(tmp_path, photo):
    def rendered(*options):
        out = tmp_path / f"out{len(list(tmp_path.iterdir()))}.png"
        assert run("render", photo, "-o", out, "--filters", "oil,pencil", *options) == 0
        return cv2.imread(str(out)).astype(int)

    plain = rendered()
    assert np.abs(rendered("--set", "color.alpha=1.0") - plain).mean() > 0.5
    muted = rendered("--mute", "paint0")
    assert np.abs(muted - plain).mean() > 0.5
    assert run("render", photo, "-o", tmp_path / "none.png", "--filters", "none,pencil") == 0
    assert np.array_equal(muted, cv2.imread(str(tmp_path / "none.png")).astype(int))


def test_a_preview_render_is_a_close_proof(tmp_path, photo):
    exact, proof = tmp_path / "exact.png", tmp_path / "proof.png"
    assert run("render", photo, "-o", exact, "--bits", "16") == 0 and run("render", photo, "-o", proof, "--bits", "16", "--preview") == 0
    a, b = (cv2.imread(str(p), cv2.IMREAD_UNCHANGED).astype(float) / 65535 for p in (exact, proof))
    assert 0 < np.abs(a - b).max() and np.sqrt(np.mean((a - b) ** 2)) < 1 / 255


def test_several_photos_render_into_a_folder_and_one_failure_stops_no_other(tmp_path, photo, capsys):
    folder, other = tmp_path / "out", tmp_path / "other.png"
    folder.mkdir()
    cv2.imwrite(str(other), data.astronaut()[::6, ::6, ::-1])
    assert run("render", photo, tmp_path / "missing.png", other, "-o", folder, "--format", "jpg", "--stages", tmp_path / "stages") == 1
    assert sorted(p.name for p in folder.iterdir()) == ["other.jpg", "photo.jpg"]
    assert sorted(p.name for p in (tmp_path / "stages").iterdir()) == ["other", "photo"]  # a folder of stages per photo
    assert cv2.imread(str(folder / "other.jpg")).shape == cv2.imread(str(other)).shape
    err = capsys.readouterr().err
    assert "missing.png: no such file" in err and "1 of 3 photos failed" in err
    assert run("render", photo, "-o", folder) == 0 and (folder / "photo.png").exists()  # one photo, a folder


def test_listings_come_from_the_declarations(capsys):
    assert run("presets") == 0 and "default" in capsys.readouterr().out
    assert run("nodes") == 0
    listing = capsys.readouterr().out
    assert "detail_map" in listing and "alpha=0.5  float in [0.0, 1.0]" in listing and "filter.oil" in listing
    assert run("filters") == 0 and "watercolor" in capsys.readouterr().out


ERRORS = [
    (["render", "{missing}", "-o", "{out}"], "no such file"),
    (["render", "{photo}", "-o", "{photo}"], "refusing to overwrite the input"),
    (["render", "{photo}", "-o", "{out}", "--preset", "nosuch"], "unknown preset 'nosuch'"),
    (["render", "{photo}", "-o", "{out}", "--filters", "oil,chalk"], "unknown filter 'chalk'"),
    (["render", "{photo}", "-o", "{out}", "--levels", "3", "--filters", "oil"], "--filters names 1 filters but --levels is 3"),
    (["render", "{flat}", "-o", "{out}"], "uniform detail"),
    (["render", "{photo}", "-o", "{tmp}/nofolder/out.png"], "does not exist"),
    (["render", "{photo}", "-o", "{out}", "--preset", "{badjson}"], "JSON syntax error"),
    (["render", "{photo}", "-o", "{out}", "--set", "colr.alpha=1"], "--set: the graph has no node 'colr' (nodes: photo, "),
    (["render", "{photo}", "-o", "{out}", "--set", "color.alfa=1"], "--set: node 'color': unknown parameter 'alfa' (valid: alpha)"),
    (["render", "{photo}", "-o", "{out}", "--set", "color.alpha=3"], "alpha' = 3.0 is out of range"),
    (["render", "{photo}", "-o", "{out}", "--set", "alpha"], "--set expects NODE.PARAM=VALUE"),
    (["render", "{photo}", "-o", "{out}", "--mute", "output"], "the Output node 'output' is muted"),
    (["render", "{photo}", "{photo}", "-o", "{out}"], "with 2 photos, --output must be an existing folder"),
    (["render", "{photo}", "{tmp}/sub/photo.png", "-o", "{tmp}"], "two photos would be written to"),
    (["render", "{photo}", "-o", "{flat}", "--set", "photo.path={flat}"], "refusing to overwrite a file the graph reads (node 'photo')"),
    (["render", "{photo}", "{flat}", "-o", "{tmp}", "--set", "photo.path={photo}"], "every photo of a batch would be that one"),
    (["filter", "chalk", "{photo}", "-o", "{out}"], "unknown filter 'chalk' (valid: "),
    (["filter", "oil", "{photo}", "-o", "{out}", "--set", "seed=huge"], "must be a number"),
    (["filter", "oil", "{photo}", "-o", "{out}", "--set", "nosuch=3"], "unknown parameter 'nosuch' (valid: "),
]


@pytest.mark.parametrize("argv,expected", ERRORS, ids=[e[1] for e in ERRORS])
def test_errors_are_one_line_exit_2_and_write_nothing(tmp_path, photo, capsys, argv, expected):
    cv2.imwrite(str(tmp_path / "flat.png"), np.full((40, 40, 3), 128, np.uint8))
    (tmp_path / "bad.json").write_text("{ nodes: ")
    before = sorted(p.name for p in tmp_path.iterdir())
    values = {"missing": tmp_path / "nope.jpg", "out": tmp_path / "out.png", "photo": photo, "flat": tmp_path / "flat.png",
              "tmp": tmp_path, "badjson": tmp_path / "bad.json"}
    photo_bytes = photo.read_bytes()
    assert cli.main([a.format(**values) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mixmedia: error: ") and expected in err and "\n" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert photo.read_bytes() == photo_bytes


def test_the_console_script_prints_no_traceback(tmp_path):
    empty = tmp_path / "empty.jpg"
    empty.write_bytes(b"")
    done = subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.cli", "render", str(empty), "-o", str(tmp_path / "o.png")],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "Traceback" not in done.stderr and "empty (0 bytes)" in done.stderr
    assert not (tmp_path / "o.png").exists()


def test_demo_renders_a_bundled_photo(tmp_path, capsys):
    assert run("demo", "-o", tmp_path) == 0
    printed = capsys.readouterr().out
    assert "render.png" in printed
    render, photo = cv2.imread(str(tmp_path / "render.png")), cv2.imread(str(tmp_path / "photo.png"))
    assert render.shape == photo.shape == (512, 512, 3) and np.abs(render.astype(int) - photo).mean() > 3


def _render_under(tmp_path, photo, terminal: bool) -> tuple[bytes, list[str]]:
    """`mixmedia render` with its stderr on a pseudo-terminal or on a pipe: what stderr received, and the tqdm
    modules the process had imported by the end."""
    import ast
    import fcntl
    import os
    import pty
    import struct
    import termios

    script = ("import sys, runpy; sys.argv = ['mixmedia', 'render', sys.argv[1], '-o', sys.argv[2]]\n"
              "try:\n    runpy.run_module('mixmedia.nodes.apps.cli', run_name='__main__')\n"
              "finally:\n    print(sorted(m for m in sys.modules if m.startswith('tqdm')), file=sys.stdout, flush=True)\n")
    argv = [sys.executable, "-c", script, str(photo), str(tmp_path / f"o-{terminal}.png")]
    if not terminal:
        done = subprocess.run(argv, capture_output=True)
        return done.stderr, ast.literal_eval(done.stdout.decode().splitlines()[-1])
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a new pty is 0 wide: tqdm draws nothing
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=follower) as process:
        os.close(follower)
        received = b""
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:  # the terminal closed with the process
                break
            if not chunk:
                break
            received += chunk
        lines = process.stdout.read().decode().splitlines()
    os.close(leader)
    return received, ast.literal_eval(lines[-1])


def test_the_progress_bar_shows_on_a_terminal_and_costs_nothing_elsewhere(tmp_path, photo):
    on_terminal, imported = _render_under(tmp_path, photo, terminal=True)
    assert b"Poisson" in on_terminal and b"%|" in on_terminal, on_terminal[-400:]  # tqdm's bar, node labels in it
    assert "tqdm" in imported
    on_pipe, imported = _render_under(tmp_path, photo, terminal=False)
    assert b"%|" not in on_pipe and imported == []
