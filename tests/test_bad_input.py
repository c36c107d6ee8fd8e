"""Bad input on purpose: each gets one line naming the culprit, exit status 2, nothing
written, nothing left behind, the input never touched; and what a batch, a signal or an odd file must not break."""

import errno
import json
import os
import re
import signal
import struct
import subprocess
import sys
import zlib

import cv2
import numpy as np
import pytest
from skimage import data

from mixmedia import engine, nodes
from mixmedia.engine.io import files, images as imageio
from mixmedia.engine.runtime import machine
from mixmedia.engine.errors import MixmediaError
from mixmedia.nodes.apps import cli, rendering


@pytest.fixture()
def photo(tmp_path):
    path = tmp_path / "photo.png"
    cv2.imwrite(str(path), data.coffee()[::5, ::5, ::-1])
    return path


def listing(folder):
    """Every name under ``folder``, hidden ones (a left-behind .part) included."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def fails_cleanly(capsys, folder, argv, expected, untouched=()):
    """cli.main(argv) exits 2 with one line holding ``expected``, changing no file in ``folder``."""
    before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    names = listing(folder)
    assert cli.main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mixmedia: error: ") and "\n" not in err and expected in err, err
    assert listing(folder) == names
    assert all(path.read_bytes() == content for path, content in before.items())
    return err


# --stages


def stage_of(node_id):
    return next(name for name, node, _ in rendering.stage_names(nodes.load_preset("default")) if node == node_id)


def test_stages_never_overwrite_the_input(tmp_path, photo, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    named_like_a_stage = tmp_path / stage_of("paint1")
    photo.rename(named_like_a_stage)
    err = fails_cleanly(capsys, tmp_path, ["render", named_like_a_stage.name, "-o", "o.png", "--stages", "."], "would overwrite")
    assert named_like_a_stage.name in err


def test_stages_never_overwrite_the_output(tmp_path, photo, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fails_cleanly(capsys, tmp_path, ["render", photo, "-o", stage_of("photo"), "--stages", "."], "would overwrite")


def test_stages_on_a_file_is_refused_before_any_work(tmp_path, photo, capsys):
    (tmp_path / "taken").write_text("a file")
    fails_cleanly(capsys, tmp_path, ["render", photo, "-o", tmp_path / "o.png", "--stages", tmp_path / "taken"], "is a file, not a folder")
    fails_cleanly(capsys, tmp_path, ["render", photo, "-o", tmp_path / "o.png", "--stages", tmp_path / "taken" / "sub"],
                  "is a file, not a folder")


def test_a_full_disk_while_writing_stages_writes_no_output_and_no_stages(tmp_path, photo, capsys, monkeypatch):
    write = files.FileSet.write

    def disk_fills_at_the_third_file(self, path, data):
        if len(self._files) == 2:
            raise MixmediaError(f"{path}: cannot write the file ({os.strerror(errno.ENOSPC)})")
        write(self, path, data)

    monkeypatch.setattr(files.FileSet, "write", disk_fills_at_the_third_file)
    fails_cleanly(capsys, tmp_path, ["render", photo, "-o", tmp_path / "o.png", "--stages", tmp_path / "stages"], "No space left")


def test_stages_into_an_existing_folder_land_with_the_output(tmp_path, photo):
    (tmp_path / "stages").mkdir()
    assert cli.main(["render", str(photo), "-o", str(tmp_path / "o.png"), "--stages", str(tmp_path / "stages")]) == 0
    assert (tmp_path / "o.png").exists() and (tmp_path / "stages" / stage_of("color")).exists()
    assert not [p for p in tmp_path.rglob("*.part")]


# batches


def png_header_only(width, height):
    """A PNG whose header claims width×height pixels, with almost no pixel data behind it (a decompression bomb's header)."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00" * 1000)) + chunk(b"IEND", b""))


def test_a_batch_goes_on_past_a_bomb_and_past_an_error_not_our_own(tmp_path, photo, capsys, monkeypatch):
    (tmp_path / "bomb.png").write_bytes(png_header_only(60000, 60000))
    cv2.imwrite(str(tmp_path / "crash.png"), data.astronaut()[::8, ::8, ::-1])
    cv2.imwrite(str(tmp_path / "good.png"), data.chelsea()[::6, ::6, ::-1])
    decode = imageio.decode

    def crashing_decoder(data, header, reduction, path):
        if path.name == "crash.png":
            raise RuntimeError("a decoder bug\nsecond line")
        return decode(data, header, reduction, path)

    monkeypatch.setattr(imageio, "decode", crashing_decoder)
    out = tmp_path / "out"
    out.mkdir()
    assert cli.main(["render", str(tmp_path / "bomb.png"), str(tmp_path / "crash.png"), str(photo), str(tmp_path / "good.png"),
                     "-o", str(out)]) == 1
    assert sorted(p.name for p in out.iterdir()) == ["good.png", "photo.png"]
    err = capsys.readouterr().err
    assert "bomb.png: 60000×60000 pixels would need about" in err and "RuntimeError: second line" in err
    assert "2 of 4 photos failed" in err and "Traceback" not in err


# decompression bombs and --max-size


def test_a_bomb_is_refused_from_its_header_before_decoding(tmp_path, capsys, monkeypatch):
    (tmp_path / "bomb.png").write_bytes(png_header_only(20000, 20000))
    monkeypatch.setattr(imageio, "decode", lambda *args: pytest.fail("decoded a photo its header refuses"))
    err = fails_cleanly(capsys, tmp_path, ["render", tmp_path / "bomb.png", "-o", tmp_path / "o.png"], "20000×20000 pixels would need about")
    assert "GB of memory" in err and "available" in err


def test_max_size_decodes_a_large_jpeg_at_reduced_size_and_lets_it_through(tmp_path, capsys, monkeypatch):
    big = cv2.resize(data.astronaut(), (4000, 3000))
    cv2.imwrite(str(tmp_path / "big.jpg"), big[..., ::-1])
    monkeypatch.setattr(machine, "available_memory", lambda: 300 * 2**20)
    err = fails_cleanly(capsys, tmp_path, ["render", tmp_path / "big.jpg", "-o", tmp_path / "o.png"], "4000×3000 pixels would need")
    allowed = int(err.split("--max-size ")[1].split()[0])
    assert 100 <= allowed < 4000
    assert imageio.read(tmp_path / "big.jpg", max_size=480).rgb.shape == (375, 500, 3)  # libjpeg's 1/8, not a whole decode
    assert cli.main(["render", str(tmp_path / "big.jpg"), "-o", str(tmp_path / "o.png"), "--max-size", str(allowed)]) == 0
    assert max(cv2.imread(str(tmp_path / "o.png")).shape[:2]) == allowed


@pytest.mark.parametrize("argv,expected", [
    (["render", "{photo}", "-o", "{out}", "--max-size", "0"], "--max-size must be at least 8 pixels, got 0"),
    (["render", "{photo}", "-o", "{out}", "--max-size", "-5"], "--max-size must be at least 8 pixels, got -5"),
    (["gallery", "{photo}", "-o", "{out}", "--size", "0"], "--size must be at least 8 pixels, got 0"),
    (["gallery", "{photo}", "-o", "{out}", "--size", "-10"], "--size must be at least 8 pixels, got -10"),
    (["render", "{tmp}", "-o", "{out}"], "render into a folder, and there is no folder"),
    (["render", "{photo}", "-o", "{out}", "--filters", ""], "leaves a level without a filter"),
    (["render", "{photo}", "-o", "{out}", "--filters", "oil,,pencil"], "leaves a level without a filter"),
    (["render", "{photo}", "-o", "{out}", "--set", "cluster.count=nan"], "must be a finite number, got nan"),
    (["render", "{photo}", "-o", "{out}", "--set", "cluster.count=inf"], "must be a finite number, got inf"),
    (["render", "{photo}", "-o", "{out}", "--set", "cluster.count=-Infinity"], "must be a finite number, got -inf"),
    (["render", "{photo}", "-o", "{out}", "--set", "cluster.count=1e400"], "must be a finite number"),
    (["render", "{photo}", "-o", "{out}", "--set", "cluster.count=1e308"], "'count' = 1e+308 is out of range [1, 8]"),
    (["render", "{photo}", "-o", "{out}", "--set", "color.alpha=nan"], "must be a finite number, got nan"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_command_line_values_out_of_bounds(tmp_path, photo, capsys, argv, expected):
    values = {"photo": photo, "out": tmp_path / "out.png", "tmp": tmp_path}
    fails_cleanly(capsys, tmp_path, [a.format(**values) for a in argv], expected)


# presets


def preset_text(edit):
    document = nodes.load_preset("default").to_dict()
    edit(document)
    return json.dumps(document)


def cluster_count(value):
    return lambda d: next(n for n in d["nodes"] if n["id"] == "cluster")["params"].update(count=value)


PRESETS = {
    "nan": (preset_text(cluster_count(float("nan"))), "must be a finite number, got nan"),
    "infinity": (preset_text(cluster_count(float("inf"))), "must be a finite number, got inf"),
    "1e400": (preset_text(cluster_count(1)).replace('"count": 1', '"count": 1e400'), "must be a finite number, got inf"),
    "1e308": (preset_text(cluster_count(1e308)), "'count' = 1e+308 is out of range"),
    "a huge integer": (preset_text(cluster_count(10**400)), "'count' = an integer of 401 digits is out of range"),
    "5000 digits": (preset_text(cluster_count(1)).replace('"count": 1', '"count": ' + "7" * 5000), "not a preset (Exceeds the limit"),
    "nested 100k deep": ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    "version true": (preset_text(lambda d: d.update(version=True)), "unknown format version true"),
}


@pytest.mark.parametrize("name", list(PRESETS))
def test_bad_preset_values_are_one_line(tmp_path, photo, capsys, name):
    text, expected = PRESETS[name]
    (tmp_path / "bad.json").write_text(text)
    with pytest.raises(MixmediaError, match=None) as error:
        nodes.load(tmp_path / "bad.json")
    assert expected in str(error.value) and "\n" not in str(error.value)
    fails_cleanly(capsys, tmp_path, ["render", photo, "-o", tmp_path / "o.png", "--preset", tmp_path / "bad.json"], expected)


def test_a_preset_photo_path_never_replaces_the_photo_on_the_command_line(tmp_path, photo, capsys):
    other = tmp_path / "other.png"
    cv2.imwrite(str(other), data.astronaut()[::8, ::8, ::-1])
    graph = nodes.load_preset("default")
    graph.nodes["photo"].params["path"] = str(other)
    (tmp_path / "fixed.json").write_text(graph.to_json())
    err = fails_cleanly(capsys, tmp_path, ["render", photo, "-o", tmp_path / "o.png", "--preset", tmp_path / "fixed.json"],
                        "the graph reads its photo from a file")
    assert str(other) in err and str(photo) in err


def test_a_file_named_like_a_bundled_preset_does_not_hide_it(tmp_path, photo, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "default").write_text("not a preset")
    assert nodes.load_preset("default").to_dict() == nodes.load(nodes.presets.PRESET_DIR / "default.json").to_dict()
    assert cli.main(["render", str(photo), "-o", "o.png"]) == 0
    assert cli.main(["render", str(photo), "-o", "p.png", "--preset", "./default"]) == 2  # the file, when asked for by path


# image files


def jpeg(rgb, quality=90):
    return cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])[1].tobytes()


def with_orientation(jpeg_bytes, orientation):
    """The JPEG with an EXIF block (APP1) holding only the Orientation tag."""
    tiff = b"II*\x00" + struct.pack("<I", 8) + struct.pack("<H", 1) + struct.pack("<HHIHH", 274, 3, 1, orientation, 0) + struct.pack("<I", 0)
    app1 = b"Exif\x00\x00" + tiff
    return jpeg_bytes[:2] + b"\xff\xe1" + struct.pack(">H", len(app1) + 2) + app1 + jpeg_bytes[2:]


@pytest.mark.parametrize("orientation", range(1, 9))
def test_exif_orientation_is_applied_as_opencv_shows_it(tmp_path, orientation):
    path = tmp_path / "phone.jpg"
    path.write_bytes(with_orientation(jpeg(data.astronaut()[::2, ::4]), orientation))
    upright = cv2.imread(str(path), cv2.IMREAD_COLOR)[..., ::-1]  # OpenCV's colour reader applies EXIF orientation
    ours = np.rint(engine.read(path).rgb * 255).astype(np.uint8)
    assert ours.shape == upright.shape and np.abs(ours.astype(int) - upright).max() <= 1
    assert ours.shape[:2] == ((128, 256) if orientation in (5, 6, 7, 8) else (256, 128))
    reduced = engine.read(path, max_size=64).rgb  # libjpeg's 1/4 decode, turned the same way
    assert reduced.shape[:2] == (upright.shape[0] // 4, upright.shape[1] // 4)


def test_jpeg_truncation_is_the_decoders_word(tmp_path, capfd):
    good = jpeg(data.astronaut())
    (tmp_path / "trailing.jpg").write_bytes(good + b"\x00" * 100 + b"some trailing bytes")
    (tmp_path / "half.jpg").write_bytes(good[: len(good) // 2] + b"\xff\xd9")
    assert engine.read(tmp_path / "trailing.jpg").rgb.shape == (512, 512, 3)
    with pytest.raises(MixmediaError, match="half.jpg: the JPEG file is truncated"):
        engine.read(tmp_path / "half.jpg")
    assert capfd.readouterr().err == ""  # libjpeg's own "Corrupt JPEG data" stays off the terminal


def test_decoder_chatter_stays_off_stderr(tmp_path):
    ok, png = cv2.imencode(".png", data.chelsea())
    (tmp_path / "cut.png").write_bytes(png.tobytes()[: len(png) * 2 // 3])
    done = subprocess.run([sys.executable, "-m", "mixmedia.nodes.apps.cli", "render", str(tmp_path / "cut.png"), "-o", str(tmp_path / "o.png")],
                          capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and done.stderr.startswith("mixmedia: error: "), done.stderr


@pytest.mark.parametrize("magic,kind", [(b"GIF89a", "a GIF file"), (b"BM", "a BMP file"), (b"8BPS", "a Photoshop file")])
def test_formats_we_do_not_read_are_named(tmp_path, capsys, magic, kind):
    (tmp_path / "in.img").write_bytes(magic + bytes(200))
    fails_cleanly(capsys, tmp_path, ["render", tmp_path / "in.img", "-o", tmp_path / "o.png"],
                  f"in.img: {kind}; mixmedia reads PNG, JPEG, TIFF and OpenEXR")


def test_grey_with_alpha_stays_grey_with_alpha(tmp_path):
    grey = data.camera()[::4, ::4]
    alpha = np.tile(np.linspace(0, 255, grey.shape[1]).astype(np.uint8), (grey.shape[0], 1))
    (tmp_path / "la.png").write_bytes(imageio.grey_alpha_png(grey, alpha))
    picture = engine.read(tmp_path / "la.png")
    assert picture.grey and np.array_equal(picture.alpha, alpha) and np.allclose(picture.rgb[..., 0] * 255, grey, atol=0.5)
    assert cli.main(["render", str(tmp_path / "la.png"), "-o", str(tmp_path / "out.png")]) == 0
    written = (tmp_path / "out.png").read_bytes()
    assert written[25] == 4  # PNG colour type 4: grey and alpha
    back = cv2.imread(str(tmp_path / "out.png"), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(back[..., 3], alpha) and np.array_equal(back[..., 0], back[..., 1])


def test_a_float_tiff_keeps_its_values(tmp_path):
    rgb = np.random.default_rng(1).random((40, 60, 3), dtype=np.float32)
    engine.write(tmp_path / "f.tif", engine.Picture(rgb, bits=32))
    back = engine.read(tmp_path / "f.tif")
    assert back.bits == 32 and np.abs(back.rgb - rgb).max() < 1e-6


# the graph


def test_painted_levels_of_the_wrong_size_say_both_sizes(tmp_path):
    cv2.imwrite(str(tmp_path / "painted.png"), np.zeros((64, 96, 3), np.uint8))
    graph = nodes.load_preset("default")
    graph.add("painted", "painted_levels", {"path": str(tmp_path / "painted.png")})
    graph.nodes["mask1"].inputs["levels"] = ("painted", "levels")
    graph.nodes["mask2"].inputs["levels"] = ("painted", "levels")
    photo = (data.coffee()[::4, ::4] / 255).astype(np.float32)
    with pytest.raises(MixmediaError) as error:
        nodes.Executor().run(graph, photo)
    assert "96×64" in str(error.value) and "150×100" in str(error.value) and "node 'painted'" in str(error.value)


def test_nodes_not_connected_to_the_output_are_not_run(tmp_path, photo):
    graph = nodes.load_preset("default")
    for k in range(3):
        graph.add(f"unused{k}", "filter.pencil", {"seed": 100 + k}, image="photo.image")
    executor = nodes.Executor()
    rgb = engine.read(photo).rgb
    result = executor.run(graph, rgb)
    assert not any(node_id.startswith("unused") for node_id in executor.evaluations) and "paint0" in executor.evaluations
    assert executor.run(graph, rgb, targets=["unused1"]).results["unused1"]["image"].shape == rgb.shape  # a viewed node runs
    assert executor.evaluations["unused1"] == 1 and "unused0" not in executor.evaluations
    assert np.array_equal(result.output, nodes.Executor().run(nodes.load_preset("default"), rgb).output)


# signals


def test_sigterm_while_writing_leaves_no_part_file(tmp_path, photo, capsys, monkeypatch):
    commit = files.FileSet._commit

    def terminated_while_renaming(self):
        os.kill(os.getpid(), signal.SIGTERM)
        commit(self)

    monkeypatch.setattr(files.FileSet, "_commit", terminated_while_renaming)
    names = listing(tmp_path)
    assert cli.main(["render", str(photo), "-o", str(tmp_path / "o.png"), "--stages", str(tmp_path / "stages")]) == 128 + signal.SIGTERM
    assert listing(tmp_path) == names
    assert "terminated" in capsys.readouterr().err


# the command line itself


def test_every_subcommand_and_argument_has_a_help_line():
    parser = cli.build_parser()
    commands = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    helped = {choice.dest for choice in commands._choices_actions if choice.help}
    assert helped == set(commands.choices)
    for name, sub in commands.choices.items():
        assert sub.description, name
        for action in sub._actions:
            assert action.help, f"mixmedia {name} {action.dest}"


BLENDER_LOG = re.compile(r"^(\d\d:\d\d\.\d{3}  \S+ +\| |Error: Loading \")")


def test_a_garbage_or_empty_blend_is_one_line(tmp_path):
    pytest.importorskip("bpy")
    (tmp_path / "garbage.blend").write_bytes(os.urandom(2000))
    (tmp_path / "empty.blend").write_bytes(b"")
    (tmp_path / "cut.blend").write_bytes(b"BLENDER-v300" + os.urandom(200))
    cv2.imwrite(str(tmp_path / "photo.png"), data.coffee()[::5, ::5, ::-1])
    for name, expected in [("garbage", "not a .blend file"), ("empty", "the file is empty"), ("cut", "not a readable .blend file")]:
        done = subprocess.run([sys.executable, "-m", "mixmedia.addon.render", str(tmp_path / f"{name}.blend"), "-i", str(tmp_path / "photo.png"),
                               "-o", str(tmp_path / "o.png")], capture_output=True, text=True, timeout=300)
        # Blender's own log, which it writes to a descriptor of its own that no redirection reaches: bpy 5.3 prints its
        # colour management config ("00:00.027  color_management | …") and, for a file cut short, its load report.
        lines = [line for line in (done.stdout + done.stderr).strip().splitlines() if not BLENDER_LOG.match(line)]
        assert done.returncode == 2 and len(lines) == 1 and f"{name}.blend: {expected}" in lines[0], (done.stdout, done.stderr)
    assert not (tmp_path / "o.png").exists()


BLENDER_OPERATORS = """
import json, sys
import bpy
from mixmedia import addon, nodes
addon.register()
folder = sys.argv[1]
document = nodes.load_preset("default").to_dict()
next(n for n in document["nodes"] if n["id"] == "cluster")["params"]["count"] = float("nan")
open(f"{folder}/nan.json", "w").write(json.dumps(document))
open(f"{folder}/deep.json", "w").write("[" * 100000 + "]" * 100000)
open(f"{folder}/in.exr", "wb").write(bytes([0x76, 0x2f, 0x31, 0x01]) + bytes(100))  # an OpenEXR header cut short
bpy.ops.mixmedia.import_preset(filepath=str(nodes.presets.PRESET_DIR / "default.json"))
tree = bpy.data.node_groups[0].name
calls = [lambda: bpy.ops.mixmedia.import_preset(filepath=f"{folder}/nan.json"),
         lambda: bpy.ops.mixmedia.import_preset(filepath=f"{folder}/deep.json"),
         lambda: bpy.ops.mixmedia.render(tree=tree, input=f"{folder}/in.exr", output=f"{folder}/o.png")]
for call in calls:
    try:
        call()
        print("REPORT no error")
    except RuntimeError as error:
        print("REPORT " + json.dumps(str(error)))
"""


def test_blender_operators_report_bad_input_in_one_line(tmp_path):
    pytest.importorskip("bpy")
    (tmp_path / "operators.py").write_text(BLENDER_OPERATORS)
    done = subprocess.run([sys.executable, str(tmp_path / "operators.py"), str(tmp_path)], capture_output=True, text=True, timeout=300)
    reports = [json.loads(line[len("REPORT "):]) for line in done.stdout.splitlines() if line.startswith('REPORT "')]
    assert len(reports) == 3, done.stdout + done.stderr
    for report, expected in zip(reports, ["must be a finite number, got nan", "nested too deeply", "its header is cut short or broken"]):
        assert report.startswith("Error: ") and expected in report and "Traceback" not in report and report.count("\n") <= 1, report
    assert not (tmp_path / "o.png").exists()
