"""Membrane solvers: Δd = 0 on a masked domain Ω with d given outside it, Neumann at the image border.

Every solver takes the boundary values ``outside`` (H×W or H×W×C float32), of which only the
pixels of Ω's outer ring are read, and Ω (bool H×W, every 4-connected piece of which touches a
pixel outside Ω), and returns d on the full grid (zero outside Ω). They share one discretisation,
the 5-point Laplacian whose neighbours across the image border are left out:

* :func:`membrane_direct` — SuperLU on the masked system, the reference (:mod:`.direct`);
* :func:`membrane_multigrid` — aggregation multigrid cycles from zero, to a stated tolerance
  (:mod:`.multigrid`, its compiled loops in :mod:`.kernels`);
* :func:`membrane_preview` — the fast preview: one nested iteration (full multigrid) on the same
  hierarchy, RMS error a few tenths of a level;
* :func:`fuse_in_place` — either multigrid solving a fusion in place: the fused image is relaxed in
  the output, which holds the base, with the source read beside it, and no full-resolution work
  array is made (what :func:`.fuse.fuse` uses for three-channel float32 images).

The multigrid keeps the work arrays of a solve for the next (:mod:`.scratch`);
:func:`release_scratch` lets them go. This module is the solvers' one front: the fusion imports it.
"""

from .direct import boundary_sum, laplacian_matrix, membrane_direct
from .multigrid import fuse_in_place, membrane_multigrid, membrane_preview
from .scratch import release_scratch

__all__ = ["boundary_sum", "fuse_in_place", "laplacian_matrix", "membrane_direct", "membrane_multigrid", "membrane_preview",
           "release_scratch"]
