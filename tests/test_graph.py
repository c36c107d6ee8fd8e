"""Graph documents, preset validation, and the executor's cache and progress."""

import json

import numpy as np
import pytest
from skimage import data

from mixmedia import nodes
from mixmedia.engine.errors import MixmediaError


@pytest.fixture(scope="module")
def photo():
    return (data.astronaut()[::4, ::4] / 255.0).astype(np.float32)


def preset_dict():
    return json.loads(nodes.standard_graph(["none", "none", "none"]).to_json())


def test_bundled_presets_load_and_the_default_is_the_standard_graph():
    assert "default" in nodes.preset_names()
    for name in nodes.preset_names():
        nodes.load_preset(name).validate()
    default = nodes.load_preset("default")
    standard = nodes.standard_graph(nodes.DEFAULT_FILTERS, look=nodes.presets.DEFAULT_LOOK)
    assert default.to_dict()["nodes"] == standard.to_dict()["nodes"]


def test_json_round_trip_is_lossless():
    graph = nodes.standard_graph(["oil", "none", "pencil"], alpha=0.25)
    graph.nodes["close"].params["radius"] = 7
    again = nodes.loads(graph.to_json())
    assert again.to_json() == graph.to_json()


def broken(edit):
    data = preset_dict()
    edit(data)
    return json.dumps(data)


def node(data, node_id):
    return next(n for n in data["nodes"] if n["id"] == node_id)


BAD_PRESETS = {
    "syntax": ('{"format": "mixmedia.graph", "version": 1, "nodes": [', "JSON syntax error at line 1"),
    "version": (broken(lambda d: d.update(version=99)), "unknown format version 99"),
    "unknown type": (broken(lambda d: node(d, "detail").update(type="blur_everything")), "unknown node type 'blur_everything'"),
    "missing link": (broken(lambda d: node(d, "fuse1")["inputs"].pop("mask")), "node 'fuse1': required input 'mask' is not linked"),
    "missing node": (broken(lambda d: node(d, "fuse1")["inputs"].update(mask="nowhere.mask")), "linked to a missing node 'nowhere'"),
    "wrong socket": (broken(lambda d: node(d, "fuse1")["inputs"].update(mask="detail.detail")), "takes mask, but detail.detail gives detail"),
    "cycle": (broken(lambda d: node(d, "detail")["inputs"].update(image="color.image")), "cycle"),
    "wrong type": (broken(lambda d: node(d, "cluster")["params"].update(count="three")), "parameter 'count' must be a number"),
    "out of range": (broken(lambda d: node(d, "color")["params"].update(alpha=3.0)), "alpha' = 3.0 is out of range [0.0, 1.0]"),
    "unknown param": (broken(lambda d: node(d, "close")["params"].update(radios=3)), "unknown parameter 'radios'"),
}


@pytest.mark.parametrize("case", list(BAD_PRESETS))
def test_bad_presets_fail_on_load_with_a_line_naming_the_problem(tmp_path, case):
    text, expected = BAD_PRESETS[case]
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(MixmediaError) as error:
        nodes.load(path)
    message = str(error.value)
    assert str(path) in message and expected in message and "\n" not in message


def test_validation_lists_every_problem_at_once():
    data = preset_dict()
    node(data, "cluster")["params"]["count"] = 99
    node(data, "fuse2")["inputs"].pop("base")
    with pytest.raises(MixmediaError) as error:
        nodes.from_dict(data)
    assert "count' = 99" in str(error.value) and "'fuse2': required input 'base'" in str(error.value)


def test_a_parameter_change_reruns_only_what_lies_downstream(photo):
    graph = nodes.standard_graph(["watercolor", "none", "pencil"])
    executor = nodes.Executor()
    first = executor.run(graph, photo)
    assert set(first.ran) == set(graph.nodes)
    assert executor.run(graph, photo).ran == []
    graph.nodes["color"].params["alpha"] = 0.9
    assert set(executor.run(graph, photo).ran) == {"color", "output"}
    graph.nodes["close"].params["radius"] = 3
    again = executor.run(graph, photo)
    assert set(again.ran) == {"close", "mask1", "mask2", "fuse1", "fuse2", "color", "output"}
    assert executor.evaluations["paint0"] == 1 and executor.evaluations["detail"] == 1 and executor.evaluations["color"] == 3
    executor.run(graph, photo[::-1].copy())  # a new image re-runs everything
    assert executor.evaluations["paint0"] == 2


def test_results_match_the_engine_called_directly(photo):
    from mixmedia import engine
    from mixmedia.engine.params import length_scale

    graph = nodes.standard_graph(["none", "pencil"], alpha=1.0)
    result = nodes.run(graph, photo)
    detail = engine.detail_map(photo)
    np.testing.assert_array_equal(result.results["detail"]["detail"], detail)
    radius = max(1, round(12 * length_scale(photo.shape)))  # the Close node's default: 12 px at 1 MP
    min_area = next(p.default for p in nodes.NODE_TYPES["close"].params if p.name == "min_area")
    labels = engine.close_levels(engine.cluster(detail, 2), 2, radius=radius, min_area=min_area)
    np.testing.assert_array_equal(result.results["close"]["levels"].labels, labels)
    fused = engine.fuse(photo, engine.filters.apply("pencil", photo), labels >= 1)
    np.testing.assert_allclose(result.output, engine.color_mix(fused, photo, 1.0), atol=1e-6)


def test_progress_is_reported_for_every_node(photo):
    calls = []
    graph = nodes.standard_graph(["none", "none"])
    nodes.run(graph, photo, progress=lambda done, total, node_id: calls.append((done, total, node_id)))
    assert [c[0] for c in calls] == list(range(len(graph.nodes) + 1))
    assert {c[2] for c in calls[:-1]} == set(graph.nodes) and calls[-1] == (len(graph.nodes), len(graph.nodes), "")


def test_a_stopped_run_keeps_what_it_finished_and_the_next_run_does_only_the_rest(photo):
    """Esc in Blender stops a run before its next node: the nodes it finished are not run again."""
    graph = nodes.standard_graph(["watercolor", "pencil"])
    executor = nodes.Executor()
    started = []

    class Stopped(Exception):
        pass

    def stop_before_the_fifth(done, total, node_id):
        if done == 4:
            raise Stopped
        started.append(node_id)

    with pytest.raises(Stopped):
        executor.run(graph, photo, progress=stop_before_the_fifth)
    again = executor.run(graph, photo)
    assert len(started) == 4 and not set(started) & set(again.ran)
    assert sorted(again.ran) == sorted(set(graph.nodes) - set(started))
    np.testing.assert_array_equal(again.output, nodes.Executor().run(graph, photo).output)


def test_errors_inside_a_node_name_the_node():
    flat = np.full((32, 32, 3), 0.5, np.float32)
    with pytest.raises(MixmediaError, match="node 'cluster' \\(Cluster\\): cluster: the image has uniform detail"):
        nodes.run(nodes.standard_graph(["none", "none"]), flat)


def test_preset_files_never_execute_code(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data = preset_dict()
    node(data, "photo")["params"]["path"] = "__import__('os').system('touch pwned')"
    graph = nodes.from_dict(data)  # a string parameter is only ever a string
    with pytest.raises(MixmediaError, match="no such file"):
        nodes.run(graph, None)
    assert not (tmp_path / "pwned").exists()


def test_the_colour_slider_reuses_both_lab_conversions(photo):
    graph = nodes.standard_graph(["none", "pencil"])
    executor = nodes.Executor()
    first = executor.run(graph, photo).output
    for alpha in (0.1, 0.9, 0.5):
        graph.nodes["color"].params["alpha"] = alpha
        out = executor.run(graph, photo).output
    assert executor.preparations["color"] == 2 and executor.evaluations["color"] == 4
    np.testing.assert_array_equal(out, first)  # back at 0.5: the same pixels
    graph.nodes["close"].params["radius"] = 2  # changes the fused input only: one conversion again
    executor.run(graph, photo)
    assert executor.preparations["color"] == 3
    graph.nodes["close"].params["radius"] = 3
    executor.run(graph, photo)  # the colour node served from the cache keeps its memos
    graph.nodes["color"].params["alpha"] = 0.2
    executor.run(graph, photo)
    assert executor.preparations["color"] == 4


def test_painted_levels_read_a_baked_level_map_back_from_a_bound_image(photo):
    from mixmedia.nodes.pictures import to_picture
    from mixmedia.nodes.sockets import LEVELS

    result = nodes.run(nodes.standard_graph(["none", "none", "none"]), photo)
    baked = result.results["close"]["levels"]
    painted = to_picture(LEVELS, baked).copy()
    painted[:10, :10] = (0.9, 0.8, 0.3)  # a stroke in (nearly) the colour of level 2
    graph = nodes.Graph(name="painted")
    graph.add("levels", "painted_levels", {"image": "my painting", "count": 3})
    graph.add("mask", "level_mask", {"level": 2, "mode": "equal"}, levels="levels.levels")
    graph.add("photo", "image_input")
    graph.add("fuse", "poisson_fuse", base="photo.image", source="photo.image", mask="mask.mask")
    graph.add("output", "output", image="fuse.image")
    executor = nodes.Executor()
    read = executor.run(graph, photo, images={"my painting": painted}).results["levels"]["levels"].labels
    expected = baked.labels.copy()
    expected[:10, :10] = 2
    np.testing.assert_array_equal(read, expected)
    with pytest.raises(MixmediaError, match="no painted image named 'my painting' is bound"):
        nodes.Executor().run(graph, photo)


def test_the_blend_slider_reuses_the_solve_and_reaches_both_ends(photo):
    from mixmedia import engine

    graph = nodes.standard_graph(["none", "pencil"], alpha=1.0)
    executor = nodes.Executor()
    full = executor.run(graph, photo).results
    graph.nodes["fuse1"].params["blend_width"] = 0.0
    hard = executor.run(graph, photo).results
    for width in (40.0, 80.0):
        graph.nodes["fuse1"].params["blend_width"] = width
        executor.run(graph, photo)
    # One solve (full width), one seam distance (first ramp); the later moves only re-blend.
    assert executor.preparations["fuse1"] == 2 and executor.evaluations["fuse1"] == 4
    mask = full["mask1"]["mask"]
    pencil = full["paint1"]["image"]
    expected_hard = np.where(mask[..., None], pencil, photo)
    np.testing.assert_array_equal(hard["fuse1"]["image"], expected_hard)
    np.testing.assert_allclose(full["fuse1"]["image"], engine.fuse(photo, pencil, mask), atol=1e-6)


def test_a_preview_run_fuses_in_the_fast_mode_and_is_cached_apart(photo):
    from mixmedia import engine

    graph = nodes.standard_graph(["none", "pencil"])
    executor = nodes.Executor()
    preview = executor.run(graph, photo, preview=True).results
    final = executor.run(graph, photo).results
    assert executor.preparations["fuse1"] == 2
    stage = (photo, final["paint1"]["image"], final["mask1"]["mask"])
    np.testing.assert_allclose(preview["fuse1"]["image"], engine.fuse(*stage, method="fast"), atol=1e-6)
    np.testing.assert_allclose(final["fuse1"]["image"], engine.fuse(*stage, method="exact"), atol=1e-6)


def test_the_single_solve_node_fuses_every_level_at_once(photo):
    from mixmedia import engine

    graph = nodes.standard_graph(["none", "pencil", "watercolor"])
    for node_id in ("mask1", "mask2", "fuse1", "fuse2"):
        del graph.nodes[node_id]
    graph.add("single", "single_solve_fuse", levels="close.levels", layer0="photo.image", layer1="paint1.image", layer2="paint2.image")
    graph.nodes["color"].inputs["filtered"] = ("single", "image")
    result = nodes.run(graph, photo).results
    layers = [photo, result["paint1"]["image"], result["paint2"]["image"]]
    np.testing.assert_allclose(result["single"]["image"], engine.fuse_all(layers, result["close"]["levels"].labels), atol=1e-6)
    del graph.nodes["single"].inputs["layer2"]
    with pytest.raises(MixmediaError, match="has 3 levels but input layer2 is not linked"):
        nodes.run(graph, photo)


def test_a_one_shot_run_lets_results_go_and_gives_the_same_output(photo):
    graph = nodes.standard_graph(["oil", "none", "pencil"])
    kept = nodes.Executor().run(graph, photo)
    executor = nodes.Executor()
    lean = executor.run(graph, photo, retain=False)
    np.testing.assert_array_equal(lean.output, kept.output)
    assert set(lean.results) == {"color", "output"} and set(kept.results) == set(graph.nodes)
    assert set(executor.run(graph, photo, retain=False).ran) == set(graph.nodes)  # nothing was cached


def test_a_muted_node_passes_its_input_on_as_in_blender(photo):
    graph = nodes.standard_graph(["oil", "pencil"])
    graph.nodes["paint0"].muted = True
    graph.nodes["color"].muted = True  # passes "filtered" (its first image input) on
    again = nodes.loads(graph.to_json())
    assert again.nodes["paint0"].muted and not again.nodes["paint1"].muted
    assert "muted" not in json.dumps(graph.to_dict()["nodes"][0])  # only written when set
    executor = nodes.Executor()
    again.nodes["paint0"].muted = again.nodes["color"].muted = False
    unmuted = executor.run(again, photo).output
    again.nodes["paint0"].muted = again.nodes["color"].muted = True
    result = executor.run(again, photo)  # muting is part of the cache key: what lies below re-runs
    assert result.results["paint0"]["image"] is photo and "paint0" not in result.ran and "fuse1" in result.ran
    assert result.output is result.results["fuse1"]["image"] and np.abs(result.output - unmuted).max() > 0.05
    expected = nodes.Executor().run(nodes.standard_graph(["none", "pencil"]), photo).results["fuse1"]["image"]
    np.testing.assert_array_equal(result.output, expected)


def test_a_muted_node_passes_on_its_first_linked_input_of_the_type(photo):
    graph = nodes.standard_graph(["oil", "pencil"])
    fuse = graph.nodes["fuse1"]
    fuse.inputs.pop("base")  # only the source is linked: Blender passes the source on
    fuse.muted = True
    result = nodes.Executor().run(graph, photo)
    assert result.results["fuse1"]["image"] is result.results["paint1"]["image"]
    with pytest.raises(MixmediaError, match="node 'mask1' gave no output 'levels' in this run .it gave: mask"):
        result.value("mask1", "levels")


def test_a_muted_node_that_passes_nothing_on_is_reported_by_its_readers():
    graph = nodes.standard_graph(["oil", "pencil"])
    graph.nodes["mask1"].muted = True  # a Level Mask has no input of its output's type
    graph.nodes["detail"].inputs.pop("image")  # a muted node's inputs may be left unlinked
    graph.nodes["detail"].muted = True
    with pytest.raises(MixmediaError) as error:
        graph.validate()
    message = str(error.value)
    assert "node 'fuse1': input 'mask' is linked to mask1.mask, but that node is muted and passes nothing on" in message
    assert "node 'cluster': input 'detail'" in message and "node 'detail': required input" not in message
    graph = nodes.standard_graph(["oil"])
    graph.nodes["output"].muted = True
    with pytest.raises(MixmediaError, match="the Output node 'output' is muted"):
        graph.validate()
    document = graph.to_dict()
    document["nodes"][0]["muted"] = "yes"
    with pytest.raises(MixmediaError, match='"muted" must be true or false'):
        nodes.graph.from_dict(document)


def test_each_run_function_takes_its_declared_parameters_as_keywords():
    """The node layer hands ``run`` its checked, scaled parameters by name: a run function's keyword-only parameters are
    its declaration's (less the PIXEL_LENGTHS switch the layer consumes), so a renamed or missing one fails here."""
    import inspect

    from mixmedia.engine.params import PIXEL_LENGTHS

    for node_type in nodes.NODE_TYPES.values():
        signature = inspect.signature(node_type.run).parameters.values()
        keywords = {p.name for p in signature if p.kind is inspect.Parameter.KEYWORD_ONLY}
        declared = {p.name for p in node_type.params} - ({PIXEL_LENGTHS.name} if node_type.has_lengths else set())
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in signature):  # a filter's node, the face node: passed on
            assert keywords < declared or not keywords, node_type.id
        else:
            assert keywords == declared, node_type.id


def test_the_node_layer_scales_lengths_to_the_first_input_once_and_pins_them_on_request():
    import math

    fuse = nodes.NODE_TYPES["poisson_fuse"]
    values = {"method": "exact", "blend_width": 500.0, "texture_fade": 12.0, "pixel_lengths": False}
    base = {"base": np.zeros((2000, 2000, 3), np.float32)}  # 4 MP: lengths × 2
    assert fuse.arguments(values, base) == {"method": "exact", "blend_width": 1000.0, "texture_fade": 24.0}
    assert fuse.arguments({**values, "pixel_lengths": True}, base) == {"method": "exact", "blend_width": 500.0, "texture_fade": 12.0}
    assert math.isinf(fuse.arguments({**values, "blend_width": 1000.0}, base)["blend_width"])  # the slider's top: no limit
    close = nodes.NODE_TYPES["close"]
    levels = nodes.LevelMap(np.zeros((500, 500), np.uint8), 1)  # 0.25 MP: × 0.5, a level map's labels measured
    assert close.arguments({"radius": 12, "pixel_lengths": False}, {"levels": levels}) == {"radius": 6}
