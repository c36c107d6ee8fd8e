"""A sequence's frames rendered coherent in time: what each frame carries to the next.

Coherence (:class:`Coherence`, on by default) keeps what a per-frame render recomputes from jumping:
the thresholds of each Cluster node's mixture are fitted on the first frame and carried forward
(smoothed over time); a pixel keeps the level it had (followed along the DIS flow) unless its detail
clearly crossed a threshold; every filter node's painting — its strokes, hatching, grain, canvas —
is attached to the scene (:class:`engine.temporal.AnchoredLayers`): a pixel samples the painting of
the frame it was last painted on, where the flow followed it back to, and is painted anew only where
the flow is not trusted (on crops around those pixels alone, where the filter allows it:
``FilterSpec.crops``), so marks move with what they depict and stay put where the camera is still;
a portrait's face (each Face Mask node) is detected on the first frame and followed along the flow,
detected again every few frames and where the flow under it is not trusted
(:class:`engine.face.track.FaceTrack`); each Region Kinds node's kinds are carried along the flow and held
(:mod:`engine.temporal.kinds`); last, the render is carried along the flow where the flow is trusted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...engine import filters
from ...engine.errors import MixmediaError
from ..catalog import face_outputs, faces_on_top
from ..declaration import DETAIL_MAP, FILTER_PREFIX, IMAGE_INPUT
from ..graph import Graph
from ..node_types import NODE_TYPES
from ..sockets import LevelMap

#: Longest side of the copies of the frames the flow is computed on (the flow is then scaled up to the frame).
FLOW_SIDE = 800


@dataclass(frozen=True)
class Coherence:
    """What a sequence carries from frame to frame; :data:`NO_COHERENCE` is the independent per-frame render."""

    levels: bool = True  # Cluster thresholds fitted on the first frame, carried forward and smoothed
    threshold_memory: float = 0.9  # share of the last frame's thresholds in this frame's
    hysteresis: float = 0.25  # a pixel changes level only past a threshold by this fraction of it (where the flow holds)
    carry: bool = True  # the last render carried along the flow where it is trusted
    carry_memory: float = 0.6  # share of the carried render in a trusted pixel
    anchor: bool = True  # each filter's painting attached to the scene by the flow, painted anew where it is not trusted
    tone_scale: float = 16.0  # px: an anchored painting moved by the base of how its source changed (light and colour)
    faces: bool = True  # a Face Mask node's face levels carried along the flow (engine.face.track), re-detected now and then
    face_every: int = 12  # frames between detections of a carried face (sooner where the flow under it is not trusted)
    kinds: bool = True  # a Region Kinds node's shares carried along the flow and each pixel's kind held
    kind_memory: float = 0.8  # share of the carried shares of the kinds' vote in a trusted pixel
    kind_hold: float = 0.2  # a pixel changes kind only when another's share passes its own by this (where the flow holds)


COHERENT = Coherence()
NO_COHERENCE = Coherence(levels=False, hysteresis=0.0, carry=False, anchor=False, faces=False, kinds=False)


class SequenceRenderer:
    """Renders the frames of one sequence in order, carrying state from each frame to the next."""

    def __init__(self, graph: Graph, coherence: Coherence = COHERENT, preview: bool = False, images: dict | None = None,
                 stages: bool = False):
        self.graph, self.images = graph, images
        self.coherence = coherence
        self.preview = preview
        self.clusters = carried_clusters(graph) if coherence.levels else []
        self._face_nodes = carried_faces(graph) if coherence.faces else []
        self.kind_nodes = carried_of_photo(graph, "kinds") if coherence.kinds else []
        self._keeps_stages = stages
        self._start_afresh()

    def _start_afresh(self) -> None:
        """No frame carried yet: the state a sequence starts from."""
        from ...engine.face.track import FaceTrack

        self.faces = {node_id: FaceTrack(self.coherence.face_every) for node_id in self._face_nodes}
        self._input = self._output = None
        self._flow_copy = None  # the last frame's grey copy the flow is computed on (temporal.flow_copy)
        self._followed = False  # the last frame is one rendered earlier (follow): its marks are not this one's
        self._breaks: dict[str, np.ndarray] = {}
        self._layers = None  # the level maps and the filters' paintings attached to the scene (temporal.AnchoredLayers)
        self.stages: dict | None = {} if self._keeps_stages else None  # node id -> outputs on the last frame (--stages)

    def render(self, rgb: np.ndarray) -> np.ndarray:
        """The rendering of the next frame (float32 H×W×3). A coherent sequence renders a frame that repeats the last
        one exactly (a held frame) as the last one, without running the graph."""
        from ...engine import temporal
        from ..executor import Executor

        if self._input is not None and self._input.shape != rgb.shape:
            raise MixmediaError(f"frame of {rgb.shape[1]}×{rgb.shape[0]} pixels after frames of "
                                f"{self._input.shape[1]}×{self._input.shape[0]}: a sequence keeps one size")
        layered = self.clusters or self.kind_nodes or self.coherence.anchor
        coherent = layered or self.faces or self.coherence.carry
        if coherent and self._input is not None and np.array_equal(rgb, self._input) and self.stages != {}:
            return self._output.copy()  # (with stages asked for, a frame held from one rendered earlier is rendered)
        back_flow, keep = self._motion(rgb) if coherent else (None, None)
        if layered:
            self._layers = self._layers or temporal.AnchoredLayers(tone_scale=self.coherence.tone_scale)
            self._layers.advance(rgb.shape[:2], back_flow, keep)
        given = {}
        for face_id, track in self.faces.items():
            track.advance(rgb.shape[:2], back_flow, keep)
            if not track.due:
                given[face_id] = face_outputs(track.levels, track.count)
        around = self._around if layered or self.faces else None
        if self.stages is not None:
            self.stages = dict(given)
            around = self._recording(around)
        output = Executor().run(self.graph, rgb, preview=self.preview, retain=False, given=given, around=around,
                                images=self.images).output
        if self.stages is not None:
            self._add_muted_stages()
        if back_flow is not None and self.coherence.carry:
            output = temporal.carry_forward(self._output, output, back_flow, keep, self.coherence.carry_memory,
                                            shared_marks=self.coherence.anchor and not self._followed)
        self._input, self._output, self._followed = rgb, output, False
        return output

    def follow(self, rgb: np.ndarray, rendered: np.ndarray) -> None:
        """Go on from a frame rendered earlier (a resumed sequence): ``rgb`` and its rendering ``rendered`` are carried
        into the next frame as if just rendered; the levels, the paintings and the face start afresh from there (so
        the next frame's marks are not the carried ones: it blends them keeping their contrast)."""
        from ...engine import temporal

        self._start_afresh()
        self._input, self._output, self._followed = rgb, rendered, True
        self._flow_copy = temporal.flow_copy(rgb, FLOW_SIDE)

    def _add_muted_stages(self) -> None:
        """The outputs of the muted nodes, passed on from their inputs (the executor runs no hook for them)."""
        from ..executor import passed_on
        from ..node_types import NODE_TYPES

        for node_id in self.graph.order():
            node = self.graph.nodes[node_id]
            if node.muted and all(source in self.stages for source, _ in node.inputs.values()):
                self.stages[node_id] = passed_on(node, NODE_TYPES[node.type], self.stages)

    def _recording(self, around):
        """``around`` (or a node's own run) that also keeps each node's outputs in :attr:`stages`."""
        def recorded(node_id: str, inputs: dict, run) -> dict:
            self.stages[node_id] = outputs = around(node_id, inputs, run) if around else run(inputs)
            return outputs

        return recorded

    def _motion(self, rgb: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The flow from this frame back to the last and where it is trusted (none on the first frame), from small grey
        copies of the two (this frame's is kept for the next pair)."""
        from ...engine import temporal

        flow_copy = temporal.flow_copy(rgb, FLOW_SIDE)
        previous, self._flow_copy = self._flow_copy, flow_copy
        if previous is None:
            return None, None
        return temporal.motion(previous, flow_copy, rgb.shape[:2])

    def _around(self, node_id: str, inputs: dict, run) -> dict:
        """A carried Cluster node's levels (:meth:`_levels`); a filter node's painting attached to the scene, painted
        only where the frame is new (:class:`engine.temporal.AnchoredLayers`); a carried face's detection reconciled
        with its track (:class:`engine.face.track.FaceTrack`); other nodes run as they are."""
        if node_id in self.clusters:
            return {"levels": self._levels(node_id, inputs["detail"], inputs.get("faces"))}
        if node_id in self.kind_nodes:
            return self._kinds(node_id, inputs)
        if node_id in self.faces:
            faces = run(inputs)["faces"]
            return face_outputs(self.faces[node_id].detected(faces.labels, faces.count), self.faces[node_id].count)
        if not self.coherence.anchor or NODE_TYPES[self.graph.nodes[node_id].type].across_frames != "painting":
            return run(inputs)
        paint = lambda image: run({**inputs, "image": image})["image"]
        node = self.graph.nodes[node_id]
        crops = filters.get(node.type[len(FILTER_PREFIX):]).crops
        source = "{}.{}".format(*node.inputs["image"])  # the socket the filter reads: layers of one source share it
        return {"image": self._layers.carry(node_id, inputs["image"], paint, crops, source)}

    def _levels(self, cluster_id: str, detail: np.ndarray, faces: LevelMap | None) -> LevelMap:
        """The levels of one Cluster node for this frame, as the node makes them (its ``faces``, if any, on top) but with
        the thresholds carried forward, and each pixel's detail level held where the flow is trusted."""
        from ...engine import temporal

        params = self.graph.resolved_params(cluster_id)
        count = params["count"]
        on_face = faces.labels > 0 if faces is not None and faces.labels.any() else None
        if on_face is not None and on_face.all():  # nothing but face: no detail levels to fit (as the node has none)
            return faces_on_top(np.zeros(detail.shape, np.uint8), count, faces)
        breaks = self._carried_breaks(cluster_id, detail if on_face is None else detail[~on_face], count, params["seed"])
        previous = self._layers.carried(cluster_id, np.zeros(detail.shape, np.uint8), "nearest")
        labels = temporal.assign_levels(detail, breaks, previous, ~self._layers.repainted, self.coherence.hysteresis)
        self._layers.paint(cluster_id, labels)
        return LevelMap(labels, count) if on_face is None else faces_on_top(labels, count, faces)

    def _kinds(self, kinds_id: str, inputs: dict) -> dict:
        """A Region Kinds node's outputs for this frame: its vote's shares carried along the flow, its kinds held."""
        from ...engine.segment.regions import kind_shares
        from ...engine.temporal.kinds import carried_kinds
        from ..catalog_regions import facial_areas, kind_outputs

        params = dict(self.graph.resolved_params(kinds_id))
        min_area = params.pop("min_area")
        faces = facial_areas(inputs)
        shares = kind_shares(inputs["image"], faces, **params)
        return kind_outputs(carried_kinds(self._layers, kinds_id, shares, faces, min_area, self.coherence.kind_memory,
                                          self.coherence.kind_hold))

    def _carried_breaks(self, cluster_id: str, detail: np.ndarray, count: int, seed: int) -> np.ndarray:
        """A Cluster node's thresholds on this frame: fitted and smoothed with those carried. A frame too flat to fit
        (one black frame of a fade) keeps the thresholds carried, or — the sequence opens on it — puts every pixel on
        the lowest level, carrying nothing to the next frame."""
        from ...engine import temporal

        carried = self._breaks.get(cluster_id)
        try:
            fitted = temporal.level_breaks(detail, count, seed)
        except MixmediaError:  # too few distinct detail values to split into ``count`` levels
            return carried if carried is not None else np.full(count - 1, 2 * abs(float(detail.max())) + 1)  # above all
        self._breaks[cluster_id] = temporal.smoothed_breaks(carried, fitted, self.coherence.threshold_memory)
        return self._breaks[cluster_id]


def carried_clusters(graph: Graph) -> list[str]:
    """The Cluster nodes whose levels a sequence can carry forward: those fed by a Detail Map node of the photo (a
    portrait's among them: its face, carried on its own by :func:`carried_faces`, is laid over the carried levels)."""
    carried = []
    for node in graph.nodes.values():
        if NODE_TYPES[node.type].across_frames != "levels" or node.muted or "detail" not in node.inputs:
            continue
        detail = graph.nodes[node.inputs["detail"][0]]
        if detail.type == DETAIL_MAP and not detail.muted and graph.nodes[detail.inputs["image"][0]].type == IMAGE_INPUT:
            carried.append(node.id)
    return carried


def carried_faces(graph: Graph) -> list[str]:
    """The Face Mask nodes of the photo (not muted): those whose face a sequence follows along the flow."""
    return carried_of_photo(graph, "faces")


def carried_of_photo(graph: Graph, across_frames: str) -> list[str]:
    """The nodes (not muted) reading the photo whose type carries them across frames as ``across_frames`` says."""
    return [node.id for node in graph.nodes.values() if NODE_TYPES[node.type].across_frames == across_frames
            and not node.muted and "image" in node.inputs and graph.nodes[node.inputs["image"][0]].type == IMAGE_INPUT]
