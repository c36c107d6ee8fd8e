"""The example .blend files in the Blender of this run (the bpy module): every supported Blender opens them, as they are.

Each matrix cell (tests/blender_matrix.py) runs this file, so "opens in 4.2 LTS, 4.5 LTS, 5.0 and 5.3" is tested in each.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mixmedia import nodes

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "blend_examples").glob("*.blend"))
#: The oldest Blender the manifest admits; a file written by it opens in every later one, not the reverse.
OLDEST = (4, 2)


def test_the_manifest_admits_the_blender_that_wrote_the_examples():
    manifest = (Path(__file__).resolve().parent.parent / "addon" / "blender_manifest.toml").read_text()
    assert f'blender_version_min = "{OLDEST[0]}.{OLDEST[1]}.0"' in manifest


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.stem)
def test_each_example_opens_here_and_was_written_by_the_oldest_supported_blender(bpy, example):
    bpy.ops.wm.open_mainfile(filepath=str(example))
    assert tuple(bpy.data.version[:2]) == OLDEST, f"{example.name} was written by Blender {bpy.data.version}"
    trees = [t for t in bpy.data.node_groups if t.bl_idname == "MixmediaNodeTree"]
    assert [t.name for t in trees] == [example.stem]
    from mixmedia.addon.convert import tree_to_graph

    graph, _ = tree_to_graph(trees[0])
    graph.validate()
    assert any(entry.type.startswith("filter.") for entry in graph.nodes.values())
    assert nodes.loads(graph.to_json()).to_json() == graph.to_json()
