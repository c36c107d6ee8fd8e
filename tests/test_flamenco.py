"""The Flamenco job type (addon/flamenco/mixmedia.js) and the farm's chunked command.

The job compiler script runs in Node.js against the `author` API as Flamenco documents it (author.Task(name, type),
author.Command(type, parameters), task.addCommand, task.addDependency, job.addTask); its settings are evaluated as the
Flamenco add-on does in Blender (`eval` with `abspath` and `settings`), here in the bpy module; and the command lines its
tasks hold are run as subprocesses: `{exe} {exeArgs} {argsBefore} {blendfile} {args}` (Flamenco's blender-render), with
{blender} a Python that takes Blender's command-line arguments and runs them in the bpy module.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import cv2
import pytest
from skimage import data

from mixmedia.addon import build

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "addon" / "flamenco" / "mixmedia.js"
EXAMPLE = ROOT / "blend_examples" / "still_life.blend"

#: The job compiler's side of Flamenco's documented API, in Node's vm: what the script sees, and what it made.
HARNESS = r"""
const fs = require("fs");
const vm = require("vm");
const [scriptPath, settingsPath] = process.argv.slice(2);
const tasks = [];
const author = {
    Task(name, type) {
        const task = { name, type, commands: [], dependencies: [] };
        return { task, addCommand(command) { task.commands.push(command); },
                 addDependency(other) { task.dependencies.push(other.task.name); } };
    },
    Command(type, parameters) { return { type, parameters }; },
};
const job = { settings: JSON.parse(fs.readFileSync(settingsPath, "utf8")), created: new Date(),
              addTask(authored) { tasks.push(authored.task); } };
const context = vm.createContext({ author, job, print: () => {} });
vm.runInContext(fs.readFileSync(scriptPath, "utf8"), context, { filename: scriptPath });
const jobType = vm.runInContext("JOB_TYPE", context);
let error = null;
try { vm.runInContext("compileJob(job)", context); } catch (thrown) { error = String(thrown); }
process.stdout.write(JSON.stringify({ jobType, tasks, error }));
"""

#: Blender's command line, for the arguments the job writes, run in the bpy module with the extension enabled.
BLENDER = r"""
import sys, traceback
args, exit_code, expressions, blend = sys.argv[1:], 0, [], None
while args:
    arg = args.pop(0)
    if arg in ("-b", "--background", "-y", "--enable-autoexec", "-Y", "--disable-autoexec"):
        continue
    elif arg == "--python-exit-code":
        exit_code = int(args.pop(0))
    elif arg == "--python-expr":
        expressions.append(args.pop(0))
    elif not arg.startswith("-") and blend is None:
        blend = arg
    else:
        sys.exit(f"blender: unknown argument {arg!r}")
import bpy
from mixmedia import addon
addon.register()
bpy.ops.wm.open_mainfile(filepath=blend)
status = 0
for expression in expressions:
    try:
        exec(compile(expression, "<string>", "exec"), {"__name__": "__main__"})
    except SystemExit:
        raise
    except Exception:
        traceback.print_exc()
        status = exit_code
        break
bpy.ops.wm.read_factory_settings(use_empty=True)
addon.unregister()
sys.exit(status)
"""

#: Flamenco Manager's default value of the {blenderArgs} variable.
FLAMENCO_BLENDER_ARGS = "-b -y"
#: The commands Flamenco Worker implements, and the parameters of each (its "List of Commands").
WORKER_COMMANDS = {"blender-render": {"exe", "exeArgs", "argsBefore", "blendfile", "args"}, "make-directory": {"path"},
                   "move-directory": {"src", "dest"}, "copy-file": {"src", "dest"}, "exec": {"exe", "args"},
                   "echo": {"message"}, "sleep": {"duration_in_seconds"},
                   "frames-to-video": {"exe", "exeArgs", "fps", "inputGlob", "outputFile", "argsBefore", "args"}}
SETTING_TYPES = {"string", "int32", "float", "bool"}


@pytest.fixture(scope="module")
def node():
    found = shutil.which("node") or shutil.which("nodejs")
    if not found:
        pytest.skip("no Node.js (apt-get install nodejs)")
    return found


@pytest.fixture()
def farm(tmp_path, bpy):
    """A .blend beside a folder of five photos, opened in Blender (where a user submits the job)."""
    shots = tmp_path / "shots"
    shots.mkdir()
    for name, image in [("a-coffee", data.coffee()), ("b-astronaut", data.astronaut()), ("c-chelsea", data.chelsea()),
                        ("d-rocket", data.rocket()), ("e-cat", data.chelsea()[:, ::-1])]:
        cv2.imwrite(str(shots / f"{name}.png"), image[::5, ::5, ::-1])
    (shots / "notes.txt").write_text("not a photo")
    blend = tmp_path / "farm.blend"
    shutil.copy(EXAMPLE, blend)
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    return SimpleNamespace(blend=blend, shots=shots, out=tmp_path / "renders", tmp=tmp_path)


def submit(bpy, node, tmp_path, **chosen) -> dict:
    """What submitting a job does: the artist's settings, then the `eval` ones evaluated in Blender, then the
    Manager's compile run of the script."""
    job_type = compile_job(node, tmp_path, {})["jobType"]
    values = {s["key"]: s["default"] for s in job_type["settings"] if "default" in s}
    values.update(chosen, blendfile=bpy.data.filepath)
    settings = SimpleNamespace(**values)
    for setting in job_type["settings"]:
        if "eval" in setting:
            scope = {"bpy": bpy, "C": bpy.context, "Path": Path, "settings": settings,
                     "abspath": lambda path: Path(os.path.abspath(bpy.path.abspath(str(path))))}
            setattr(settings, setting["key"], eval(setting["eval"], {}, scope))
    return compile_job(node, tmp_path, vars(settings))


def compile_job(node, tmp_path: Path, settings: dict) -> dict:
    (tmp_path / "settings.json").write_text(json.dumps(settings))
    (tmp_path / "harness.js").write_text(HARNESS)
    done = subprocess.run([node, str(tmp_path / "harness.js"), str(SCRIPT), str(tmp_path / "settings.json")],
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def command_line(command: dict, blender: list[str]) -> list[str]:
    """Flamenco's blender-render: `{exe} {exeArgs} {argsBefore} {blendfile} {args}`, with its variables filled in."""
    p = command["parameters"]
    assert p["exe"] == "{blender}" and p["exeArgs"] == "{blenderArgs}"
    return [*blender, *shlex.split(FLAMENCO_BLENDER_ARGS), *p["argsBefore"], p["blendfile"], *p["args"]]


def run_task(task: dict, blender: list[str], env: dict) -> subprocess.CompletedProcess | None:
    for command in task["commands"]:
        if command["type"] == "make-directory":
            os.makedirs(command["parameters"]["path"], exist_ok=True)
        else:
            return subprocess.run(command_line(command, blender), capture_output=True, text=True, env=env, timeout=600)
    return None


@pytest.fixture()
def blender(tmp_path):
    runner = tmp_path / "blender.py"
    runner.write_text(BLENDER)
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(tmp_path / "blender-user")}
    return [sys.executable, str(runner)], env


def test_the_job_type_declares_what_flamenco_knows(node, tmp_path):
    job_type = compile_job(node, tmp_path, {})["jobType"]
    keys = [s["key"] for s in job_type["settings"]]
    assert {"photos", "output_folder", "chunk_size", "blendfile"} <= set(keys) and len(keys) == len(set(keys))
    assert all(s["type"] in SETTING_TYPES and s.get("description") for s in job_type["settings"])
    assert next(s for s in job_type["settings"] if s["key"] == "chunk_size")["default"] >= 1


def test_a_job_compiles_into_one_blender_task_per_chunk(bpy, node, farm):
    compiled = submit(bpy, node, farm.tmp, photos="//shots", output_folder="//renders", chunk_size=2)
    assert compiled["error"] is None
    tasks = compiled["tasks"]
    assert [(t["name"], t["type"]) for t in tasks] == [("make-output-folder", "file-management"), ("mixmedia-1-of-3", "blender"),
                                                       ("mixmedia-2-of-3", "blender"), ("mixmedia-3-of-3", "blender")]
    for task in tasks:
        for command in task["commands"]:
            assert set(command["parameters"]) == WORKER_COMMANDS[command["type"]]
    assert tasks[0]["commands"][0]["parameters"]["path"] == str(farm.out)
    for task in tasks[1:]:
        assert task["dependencies"] == ["make-output-folder"]
        p = task["commands"][0]["parameters"]
        assert p["blendfile"] == str(farm.blend) and "--disable-autoexec" in p["argsBefore"]
        assert p["args"][:3] == ["--python-exit-code", "1", "--python-expr"]
        assert f'"{farm.shots}", "{farm.out}", "{task["name"][9]}/3"' in p["args"][3]
    assert submit(bpy, node, farm.tmp, photos="//shots", output_folder="//renders", chunk_size=5)["tasks"][1]["name"] == "mixmedia-1-of-1"
    assert "no photos in" in submit(bpy, node, farm.tmp, photos="//nothing/*.jpg", output_folder="//renders")["error"]


def test_the_tasks_command_lines_render_their_chunks(bpy, node, farm, blender):
    from mixmedia.addon.convert import tree_to_graph
    from mixmedia.nodes import render_batch

    reference = farm.tmp / "reference"
    reference.mkdir()
    graph, _ = tree_to_graph(bpy.data.node_groups["still_life"])
    render_batch(graph, sorted(farm.shots.glob("*.png")), reference)
    tasks = submit(bpy, node, farm.tmp, photos="//shots/*.png", output_folder="//renders", chunk_size=2)["tasks"]
    runner, env = blender
    assert run_task(tasks[0], runner, env) is None and farm.out.is_dir()

    done = run_task(tasks[2], runner, env)  # chunk 2 of 3 alone: the second run of photos, nothing else
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in farm.out.glob("*.png")) == ["b-astronaut.png", "c-chelsea.png"]
    for task in (tasks[1], tasks[3], tasks[2]):  # the rest, and chunk 2 again (a requeued task): it skips what is done
        done = run_task(task, runner, env)
        assert done.returncode == 0, done.stderr
    assert done.stdout.count("renders/") == 0  # the requeued chunk wrote nothing
    rendered = {p.name: p.read_bytes() for p in farm.out.glob("*.png")}
    assert rendered == {p.name: p.read_bytes() for p in reference.glob("*.png")}  # every photo once, the tree's pixels


def test_a_chunk_with_a_bad_photo_fails_its_task_and_renders_the_others(bpy, node, farm, blender):
    (farm.shots / "b-astronaut.png").write_bytes(b"not a png")
    tasks = submit(bpy, node, farm.tmp, photos="//shots", output_folder="//renders", chunk_size=3)["tasks"]
    runner, env = blender
    run_task(tasks[0], runner, env)
    done = run_task(tasks[1], runner, env)
    assert done.returncode == 1
    assert "b-astronaut.png" in done.stderr and "1 of 2 photos of chunk 1/2 failed" in done.stderr
    assert sorted(p.name for p in farm.out.glob("*.png")) == ["a-coffee.png"]


def test_the_chunked_command_of_any_farm(farm, tmp_path):
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(tmp_path / "blender-user")}
    farm.out.mkdir()
    command = [sys.executable, "-m", "mixmedia.addon.render", str(farm.blend), "-i", str(farm.shots / "*.png"), "-o", str(farm.out)]
    done = subprocess.run([*command, "--chunk", "3/3"], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in farm.out.glob("*.png")) == ["d-rocket.png", "e-cat.png"]
    done = subprocess.run([*command, "--chunk", "4/3"], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 2 and "--chunk expects K/N" in done.stderr


def test_the_extension_zip_ships_the_job_type(tmp_path):
    """addon/build.py's staging and Blender's own extension builder and validator (a stand-in for mixmedia's wheel)."""
    import zipfile

    pytest.importorskip("bpy", reason="Blender's extension builder is inside the bpy module")
    own_wheel = tmp_path / "mixmedia-0.1.0-py3-none-any.whl"
    with zipfile.ZipFile(own_wheel, "w") as wheel:
        wheel.writestr("mixmedia/__init__.py", "")
    python = f"{sys.version_info.major}.{sys.version_info.minor}"
    staging = tmp_path / "staged" / "mixmedia"
    build.stage(staging, build.this_platform(), python, own_wheel)
    made = tmp_path / "mixmedia.zip"
    builder = build.extension_builder()
    build.run_builder(builder, "build", "--source-dir", str(staging), "--output-filepath", str(made))
    build.run_builder(builder, "validate", str(made))
    with zipfile.ZipFile(made) as extension:
        assert extension.read("flamenco/mixmedia.js") == SCRIPT.read_bytes()
