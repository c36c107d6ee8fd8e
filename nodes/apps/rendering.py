"""Render one photo file into another with a graph: the library under ``mixmedia render``, batches, sequences and the
add-on's headless render.

Never over the input (nor a file the graph reads), atomically, and only once all of it has succeeded; the output and
the stages are written together or not at all; a multilayer OpenEXR output holds every stage as a layer.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ...engine.runtime import machine
from ...engine.errors import MixmediaError
from ..declaration import IMAGE_INPUT

if TYPE_CHECKING:  # annotations only: `mixmedia --help` imports no graph code
    import threading

    from ..graph import Graph


def check_size(option: str, value: int | None) -> None:
    """A size in pixels given on the command line: none, or at least the smallest side mixmedia works on."""
    from ...engine.io.images import MIN_SIDE

    if value is not None and value < MIN_SIDE:
        raise MixmediaError(f"{option} must be at least {MIN_SIDE} pixels, got {value}")


def batch_error(input_path, error: Exception) -> str:
    """One line for a photo of a batch that failed: our message, or the error's type and first line."""
    if isinstance(error, MixmediaError):
        return str(error)
    if isinstance(error, MemoryError):
        return f"{input_path}: out of memory (try --max-size to work on a smaller copy)"
    first = (str(error).strip().splitlines() or [""])[-1][:200]
    return f"{input_path}: {error.__class__.__name__}: {first}"


def graph_files(graph: Graph) -> list[tuple[str, str]]:
    """(node id, path) of every file the graph's nodes read (their non-empty ``path`` parameters)."""
    return [(node_id, path) for node_id in graph.nodes
            if (path := graph.resolved_params(node_id).get("path")) and isinstance(path, str)]


def fixed_photos(graph: Graph) -> list[str]:
    """``node.path = file`` for every Image node that reads its photo from a file instead of the one it is given."""
    return [f"{node_id}.path = {path}" for node_id, path in graph_files(graph) if graph.nodes[node_id].type == IMAGE_INPUT]


def render_jobs(inputs: list[str], output: Path, extension: str) -> list[tuple[str, Path]]:
    """(input, output) pairs: one photo to a file, or photos into a folder as <stem>.<extension>."""
    if len(inputs) == 1 and not output.is_dir():
        return [(inputs[0], output)]
    if not output.is_dir():
        raise MixmediaError(f"{output}: with {len(inputs)} photos, --output must be an existing folder")
    jobs = [(path, output / f"{Path(path).stem}.{extension}") for path in inputs]
    targets = [target for _, target in jobs]
    twice = sorted({str(t) for t in targets if targets.count(t) > 1})
    if twice:
        raise MixmediaError(f"two photos would be written to {twice[0]} (photos of one name from different folders)")
    for first, second in machine.case_collisions(targets):
        raise MixmediaError(f"{first} and {second} differ only in letter case: on Windows and macOS they are one file, "
                            "so one photo's rendering would overwrite the other's (rename one photo)")
    for _, target in jobs:
        machine.check_output_name(target)
    return jobs


def render_file(graph: Graph, input_path, output_path, *, stages=None, max_size=None, bits=None, images=None, title="",
                preview=False, progress=True, stop: threading.Event | None = None) -> Path:
    """Render one file into another: never over the input (nor a file the graph reads), atomically, and only once all of
    it has succeeded; the output and the stages are written together or not at all. ``title`` heads the progress bar
    (none with ``progress=False``); ``preview`` fuses in the fast mode; once ``stop`` is set, the render raises
    :class:`Stopped` before its next node."""
    from ...engine.io import images as imageio
    from ...engine.io.files import FileSet, same_file
    from ...engine.io.images import Picture

    check_output(input_path, output_path, layers=True)
    layered = is_layered(output_path)
    if layered and bits:
        raise MixmediaError(f"{output_path}: --bits {bits}: an OpenEXR output is always 32-bit float")
    for node_id, path in graph_files(graph):
        if same_file(path, output_path):
            raise MixmediaError(f"{output_path}: refusing to overwrite a file the graph reads (node {node_id!r})")
    fixed = fixed_photos(graph)
    if fixed:
        raise MixmediaError(f"the graph reads its photo from a file ({fixed[0]}), not {input_path}; leave the Image node's path empty")
    stage_files = check_stages(graph, Path(stages), [input_path, output_path]) if stages else []
    picture = imageio.read(input_path, max_size=max_size)
    try:
        result, rgb = render(graph, picture, max_size, images, retain=bool(stages) or layered, title=title, preview=preview,
                             progress=progress, stop=stop)
    except MixmediaError as error:
        raise MixmediaError(f"{input_path}: {error}") from None
    output = Picture(result.output, resize_alpha(picture.alpha, rgb.shape), picture.grey, picture.bits)
    with FileSet() as files:
        files.write(output_path, encode_layers(graph, result, output) if layered else
                    imageio.encode(output, Path(output_path).suffix.lower(), bits))
        if stages:
            write_stages(files, Path(stages), stage_files, graph, result.results)
    return Path(output_path)


def render(graph: Graph, picture, max_size: int | None = None, images: dict | None = None, retain: bool = True,
           title: str = "", preview: bool = False, progress: bool = True, stop: threading.Event | None = None):
    """Run ``graph`` on the picture with a progress bar (or none); ``retain=False`` keeps only the output (less memory);
    once ``stop`` is set, :class:`Stopped` is raised before the next node."""
    from ..executor import Executor

    rgb = downscale(picture.rgb, max_size) if max_size else picture.rgb
    from .progress import ProgressBar

    with ProgressBar(node_labels(graph), title, shown=progress) as bar:
        def update(done: int, total: int, node_id: str) -> None:
            if stop is not None and stop.is_set():
                raise Stopped("the batch was stopped")
            bar.update(done, total, node_id)

        result = Executor().run(graph, rgb, update, images, preview=preview, retain=retain)
    return result, rgb


class Stopped(MixmediaError):
    """A render its batch stopped (Ctrl-C or a termination of the batch, seen by a worker thread between nodes)."""


#: The output suffix of a multilayer OpenEXR: the result and every stage as its layers.
LAYERED = ".exr"


def is_layered(path) -> bool:
    return Path(path).suffix.lower() == LAYERED


def check_output(input_path, output_path, layers: bool = False) -> None:
    """Refuse to write over the input; the output's format and folder must be valid before any work starts.
    ``layers``: a multilayer .exr is a valid output too."""
    from ...engine.io.files import same_file
    from ...engine.io.images import EXTENSIONS

    target = Path(output_path)
    machine.check_output_name(target)
    if same_file(input_path, output_path):
        raise MixmediaError(f"{output_path}: refusing to overwrite the input image")
    if target.is_dir():
        raise MixmediaError(f"{output_path}: is a folder; the output is an image file (.png, .jpg, .tif{' or .exr' if layers else ''})")
    if target.suffix.lower() not in EXTENSIONS and not (layers and is_layered(target)):
        known = ".png, .jpg, .tif or .exr" if layers else ".png, .jpg or .tif"
        raise MixmediaError(f"{output_path}: unknown output format {target.suffix!r} (use {known})")
    if not target.parent.is_dir():
        raise MixmediaError(f"{output_path}: the folder {target.parent} does not exist")


def encode_layers(graph: Graph, result, picture) -> bytes:
    """The multilayer OpenEXR of a render: the result (``Combined``, with the photo's alpha) and every stage."""
    import numpy as np

    from ..passes import encode_stages

    alpha = picture.alpha
    if alpha is not None:
        alpha = alpha.astype(np.float32) / (np.iinfo(alpha.dtype).max if np.issubdtype(alpha.dtype, np.integer) else 1.0)
    return encode_stages(graph, result, alpha)


def downscale(rgb, max_size: int):
    """``rgb`` made at most ``max_size`` pixels on its longer side (area-averaged); as it is if it fits."""
    import cv2

    from ...engine.io.images import check_image

    from ..pictures import fitted_size

    check_size("--max-size", max_size)
    size = fitted_size(rgb.shape, max_size)
    if size == (rgb.shape[1], rgb.shape[0]):
        return rgb
    return check_image(cv2.resize(rgb, size, interpolation=cv2.INTER_AREA), "downscaled image")


def resize_alpha(alpha, shape):
    import cv2

    if alpha is None or alpha.shape == shape[:2]:
        return alpha
    return cv2.resize(alpha, (shape[1], shape[0]), interpolation=cv2.INTER_AREA)


def stage_names(graph: Graph) -> list[tuple[str, str, str]]:
    """(file name, node id, output) of every stage a render of ``graph`` shows: ``NN-node-output.png`` for each output
    of each node the result depends on, in evaluation order."""
    from ..executor import upstream_of
    from ..node_types import NODE_TYPES

    needed = upstream_of(graph, [graph.output_node().id])
    order = [node_id for node_id in graph.order() if node_id in needed]
    return [(f"{index:02d}-{node_id}-{socket.name}.png", node_id, socket.name)
            for index, node_id in enumerate(order) for socket in NODE_TYPES[graph.nodes[node_id].type].outputs]


def check_stages(graph: Graph, folder: Path, keep: list) -> list[tuple[str, str, str]]:
    """The stage files of ``graph`` in ``folder``, refused before any work when one would overwrite a file of ``keep``
    (the input, the output) or one the graph reads, or when ``folder`` cannot be a folder."""
    from ...engine.io.files import same_file

    for parent in (folder, *folder.parents):
        if parent.exists():
            if not parent.is_dir():
                raise MixmediaError(f"--stages {folder}: {parent} is a file, not a folder")
            break
    stages = stage_names(graph)
    protected = [*keep, *(path for _, path in graph_files(graph))]
    for name, _, _ in stages:
        for path in protected:
            if same_file(folder / name, path):
                raise MixmediaError(f"--stages {folder}: the stage {name} would overwrite {path}")
    return stages


def write_stages(files, folder: Path, stages: list[tuple[str, str, str]], graph: Graph, results: dict) -> list[Path]:
    """Every stage (from :func:`check_stages`) of a run's ``results`` (node id -> outputs) into ``folder``, as part of the
    set of ``files`` being written."""
    from ...engine.io.images import Picture, encode
    from ..pictures import to_picture
    from ..node_types import NODE_TYPES

    target = files.folder(folder)
    written = []
    for name, node_id, output in stages:
        if output not in results.get(node_id, {}):  # a muted node that passes nothing on to it
            continue
        socket = NODE_TYPES[graph.nodes[node_id].type].output(output)
        files.write(target / name, encode(Picture(to_picture(socket.type, results[node_id][output])), ".png"))
        written.append(folder / name)
    return written


def node_labels(graph: Graph) -> dict[str, str]:
    """Each node id of ``graph`` with its type's label, as a progress bar shows it."""
    from ..node_types import NODE_TYPES

    return {n.id: NODE_TYPES[n.type].label for n in graph.nodes.values()}


def demo_photo() -> Path:
    """The photo ``mixmedia demo`` renders, shipped with the node layer (``mixmedia/nodes/astronaut.jpg``): the astronaut
    Eileen Collins, a NASA photo in
    the public domain (the one scikit-image ships as ``skimage.data.astronaut``), 512×512, as a JPEG."""
    photo = Path(__file__).resolve().parent.parent / "astronaut.jpg"
    if not photo.is_file():
        raise MixmediaError(f"{photo}: the demo photo is missing from this installation (reinstall mixmedia)")
    return photo
