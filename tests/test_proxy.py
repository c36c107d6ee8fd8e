"""Quick looks at an edit (nodes/proxy.py): what an edit left unchanged is given, made small; the rest runs small."""

from __future__ import annotations

import numpy as np
import pytest
from skimage import data

from mixmedia import nodes
from mixmedia.engine.runtime import compiled
from mixmedia.nodes import proxy
from mixmedia.nodes.sockets import LevelMap


def test_values_shrink_by_their_kind():
    image = np.random.default_rng(0).random((40, 60, 3), dtype=np.float32)
    assert proxy.shrink(image, (20, 30)).shape == (20, 30, 3)
    np.testing.assert_allclose(proxy.shrink(image, (20, 30))[0, 0], image[:2, :2].mean(axis=(0, 1)), atol=1e-6)
    mask = np.zeros((40, 60), bool)
    mask[:, 30:] = True
    small = proxy.shrink(mask, (20, 30))
    assert small.dtype == bool and small[:, 15:].all() and not small[:, :15].any()
    levels = proxy.shrink(LevelMap(np.arange(60, dtype=np.uint8).reshape(1, 60).repeat(40, 0) % 3, 3, 2), (20, 30))
    assert levels.labels.shape == (20, 30) and set(np.unique(levels.labels)) <= {0, 1, 2} and levels.face_level == 2
    assert proxy.shrink(7, (2, 2)) == 7 and proxy.proxy_shape((1000, 1500), 60_000) == (200, 300)
    assert proxy.proxy_shape((10, 20)) == (10, 20)  # never larger than the photo


def test_an_edit_runs_only_what_it_changed_at_the_proxy_size(monkeypatch):
    monkeypatch.setattr(proxy, "PROXY_PIXELS", 150 * 100)
    photo = data.coffee()[::2, ::2].astype(np.float32) / 255  # 300×200
    graph = nodes.load_preset("default")
    executor, quick = nodes.Executor(), proxy.Proxy()
    quick.record(graph, photo, {}, executor.run(graph, photo, preview=True))
    assert quick.unchanged(graph, photo, {}) == set(graph.nodes)
    graph.nodes["paint1"].params["brush"] = 30.0
    assert quick.unchanged(graph, photo, {}) == set(graph.nodes) - {"paint1", "fuse1", "fuse2", "color", "output"}
    result = quick.run(graph, photo, {})
    assert sorted(result.ran) == ["color", "fuse1", "fuse2", "output", "paint1"]
    assert result.output.shape[:2] == (100, 150) and proxy.grow(result.output, photo.shape).shape == photo.shape
    assert quick.worth_it(graph, photo, {}) == (sum(quick.seconds[n] for n in result.ran) > proxy.WORTH_A_PROXY)
    # Another photo (same size): nothing is unchanged, as the Image node's fingerprint tells.
    assert quick.unchanged(graph, photo[::-1].copy(), {}) == set()


def test_a_quick_look_splits_no_work_over_threads(monkeypatch):
    if not compiled.two_threads():
        pytest.skip("one usable core: no work is split anyway")
    handed = []
    submit = compiled._WORKER.submit
    monkeypatch.setattr(compiled._WORKER, "submit", lambda *args: handed.append(args) or submit(*args))
    monkeypatch.setattr(proxy, "PROXY_PIXELS", 300 * 200)  # the photo's size: bands tall enough to split
    photo = data.coffee()[::2, ::2].astype(np.float32) / 255  # 300×200
    graph = nodes.load_preset("default")
    quick = proxy.Proxy()
    quick.record(graph, photo, {}, nodes.Executor().run(graph, photo, preview=True))
    assert handed  # a full-size run splits its bands over the two threads
    handed.clear()
    graph.nodes["paint1"].params["brush"] = 30.0
    assert quick.run(graph, photo, {}).ran and handed == []
    assert compiled.two_threads()  # this thread's work is split again afterwards
