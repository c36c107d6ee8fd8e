"""Portraits: the facial-area mask (skin filter, cascade vote, MDL clustering, GrabCut)."""

from .detect import FaceWindow
from .mask import FACE_PARAMS, detect_faces, face_mask, face_masks
from .skin import skin_mask

__all__ = ["FACE_PARAMS", "FaceWindow", "detect_faces", "face_mask", "face_masks", "skin_mask"]
