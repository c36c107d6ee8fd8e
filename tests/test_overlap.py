"""A one-shot run's nodes two at once (nodes/overlap.py): the same pixels as one at a time, filters really side by side,
never two other nodes together, errors named, large photos one node at a time."""

import threading
import time

import numpy as np
import pytest
from skimage import data

from mixmedia import nodes
from mixmedia.engine.errors import MixmediaError
from mixmedia.engine.runtime import tiles
from mixmedia.nodes import overlap
from mixmedia.nodes.node_types import NODE_TYPES


@pytest.fixture(scope="module")
def photo():
    return (data.astronaut()[::2, ::2] / 255.0).astype(np.float32)


def test_an_overlapped_render_is_the_one_node_at_a_time_render_bit_for_bit(photo, monkeypatch):
    graph = nodes.load_preset("default")
    assert overlap.allowed(photo, graph)
    together = nodes.Executor().run(graph, photo, retain=False)
    monkeypatch.setattr(overlap, "allowed", lambda image, graph: False)
    alone = nodes.Executor().run(graph, photo, retain=False)
    assert np.array_equal(together.output, alone.output)
    assert sorted(together.ran) == sorted(alone.ran) and set(together.seconds) == set(alone.seconds)


def test_two_filters_paint_at_once_and_no_two_other_nodes_ever_do():
    graph = nodes.load_preset("default")
    filters = [node_id for node_id, node in graph.nodes.items() if "filter" in NODE_TYPES[node.type].tags]
    started = {node_id: threading.Event() for node_id in graph.nodes}
    running, most, others_at_once, lock = set(), [0], [0], threading.Lock()

    def begin(node_id):
        def job():
            with lock:
                running.add(node_id)
                most[0] = max(most[0], len(running))
                others_at_once[0] = max(others_at_once[0], sum(1 for n in running if n not in filters))
            started[node_id].set()
            if node_id == filters[1]:  # waits for the next filter to start beside it: it can only if they overlap
                assert started[filters[2]].wait(10)
            time.sleep(0.01)
            with lock:
                running.discard(node_id)
            return {}, 0.0
        return job

    made = []
    overlap.run_overlapped(nodes.executor.depth_first_order(graph, ["output"]), graph, begin,
                           lambda node_id, outputs, seconds: made.append(node_id))
    assert sorted(made) == sorted(graph.nodes) and most[0] == 2 and others_at_once[0] == 1
    assert made.index("fuse1") > max(made.index(n) for n in ("paint0", "paint1", "mask1"))  # inputs before their reader


def test_a_job_s_error_is_raised_once_the_other_running_job_has_finished():
    graph = nodes.load_preset("default")
    running, beside, ended, lock = set(), [], [], threading.Lock()

    def begin(node_id):
        def job():
            with lock:
                running.add(node_id)
            if node_id == "paint2":
                time.sleep(0.02)
                with lock:
                    beside.extend(running - {"paint2"})
                raise MixmediaError("node 'paint2': no paper")
            time.sleep(0.05)
            with lock:
                running.discard(node_id)
            ended.append(node_id)
            return {}, 0.0
        return job

    with pytest.raises(MixmediaError, match="paint2"):
        overlap.run_overlapped(nodes.executor.depth_first_order(graph, ["output"]), graph, begin, lambda *made: None)
    assert len(beside) == 1 and beside[0] in ended and "fuse2" not in ended


def test_a_large_photo_or_a_small_budget_runs_one_node_at_a_time():
    graph = nodes.load_preset("default")
    large = np.broadcast_to(np.zeros((1, 1, 3), np.float32), (6000, 8000, 3))  # 48 MP, no memory of its own
    assert not overlap.allowed(large, graph) and not overlap.allowed(None, graph)
    small = np.zeros((800, 1200, 3), np.float32)
    assert overlap.allowed(small, graph)
    with tiles.memory_budget(2 * overlap.PAINTING_BYTES_PER_PIXEL * small.shape[0] * small.shape[1]):
        assert not overlap.allowed(small, graph)


def test_a_graph_with_a_node_of_the_hosts_thread_runs_one_node_at_a_time():
    graph = nodes.load_preset("default")
    graph.nodes["paint1"].type = "compositor_filter"  # Blender's compositor runs on Blender's own thread only
    assert not overlap.allowed(np.zeros((800, 1200, 3), np.float32), graph)
