"""Image files in and out: PNG, JPEG, TIFF; 8 and 16 bit; grey, RGB, RGBA.

The working space is float32 sRGB in [0, 1], H×W×3. A :class:`Picture` keeps what the working
space drops — the alpha channel (passed through untouched), whether the file was grey, and its
bit depth — so the output can be written back the way the input came.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .errors import MixmediaError


def _silence_opencv() -> None:
    """OpenCV's own decoder chatter would duplicate our error messages (the call moved in OpenCV 5)."""
    logging = getattr(cv2.utils, "logging", None)
    if logging is not None:
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)
    else:
        cv2.setLogLevel(0)


_silence_opencv()

#: Smallest side mixmedia works on: below this the pyramids and filters have nothing to work with.
MIN_SIDE = 8
EXTENSIONS = {".png": ".png", ".jpg": ".jpg", ".jpeg": ".jpg", ".tif": ".tif", ".tiff": ".tif"}


@dataclass
class Picture:
    rgb: np.ndarray  # float32 H×W×3 in [0, 1]
    alpha: np.ndarray | None = None  # H×W in the file's own dtype
    grey: bool = False
    bits: int = 8


def check_image(rgb: np.ndarray, where: str = "image") -> np.ndarray:
    """Validate a working-space image and return it; raises a MixmediaError naming ``where``."""
    if not isinstance(rgb, np.ndarray) or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise MixmediaError(f"{where}: expected an H×W×3 image, got {getattr(rgb, 'shape', type(rgb))}")
    h, w = rgb.shape[:2]
    if min(h, w) < MIN_SIDE:
        raise MixmediaError(f"{where}: the image is {w}×{h} pixels; mixmedia needs at least {MIN_SIDE}×{MIN_SIDE}")
    return rgb


def from_array(array: np.ndarray) -> Picture:
    """A decoded image array (grey, RGB or RGBA; uint8, uint16 or float) as a Picture."""
    if array.dtype == np.uint8:
        bits, scale = 8, 255.0
    elif array.dtype == np.uint16:
        bits, scale = 16, 65535.0
    elif np.issubdtype(array.dtype, np.floating):
        bits, scale = 32, 1.0
    else:
        raise MixmediaError(f"unsupported pixel type {array.dtype}")
    if array.ndim == 2:
        array = array[:, :, None]
    channels = array.shape[2]
    if channels not in (1, 2, 3, 4):
        raise MixmediaError(f"unsupported number of channels: {channels}")
    colour = array[..., : 1 if channels <= 2 else 3]
    alpha = array[..., -1].copy() if channels in (2, 4) else None
    rgb = np.clip(colour.astype(np.float32) / scale, 0.0, 1.0)
    if rgb.shape[2] == 1:
        rgb = np.repeat(rgb, 3, axis=2)
    return Picture(np.ascontiguousarray(rgb), alpha, channels <= 2, bits)


def read(path: str | os.PathLike) -> Picture:
    """Read an image file; every failure is a MixmediaError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise MixmediaError(f"{path}: no such file")
    try:
        data = path.read_bytes()
    except OSError as error:
        raise MixmediaError(f"{path}: cannot read the file ({error.strerror or error.__class__.__name__})") from None
    if not data:
        raise MixmediaError(f"{path}: the file is empty (0 bytes)")
    if data[:2] == b"\xff\xd8" and b"\xff\xd9" not in data[-64:]:
        raise MixmediaError(f"{path}: the JPEG file is truncated")
    array = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if array is None:
        raise MixmediaError(f"{path}: not a readable image (or truncated); mixmedia reads PNG, JPEG and TIFF")
    if array.ndim == 3 and array.shape[2] >= 3:
        array = cv2.cvtColor(array, cv2.COLOR_BGRA2RGBA if array.shape[2] == 4 else cv2.COLOR_BGR2RGB)
    picture = from_array(array)
    check_image(picture.rgb, str(path))
    return picture


def encode(picture: Picture, suffix: str, bits: int | None = None) -> bytes:
    """Encode ``picture`` for a file with ``suffix`` at ``bits`` (default: the picture's own; JPEG is always 8)."""
    bits = bits or picture.bits
    ext = EXTENSIONS[suffix]
    if ext == ".jpg" or bits not in (16, 32):
        bits = 8
    if bits == 32 and ext != ".tif":
        bits = 16
    scale = {8: 255.0, 16: 65535.0, 32: 1.0}[bits]
    dtype = {8: np.uint8, 16: np.uint16, 32: np.float32}[bits]
    rgb = np.clip(picture.rgb, 0.0, 1.0)
    colour = rgb @ np.array([0.299, 0.587, 0.114], np.float32) if picture.grey else rgb[..., ::-1]
    pixels = colour * scale
    pixels = (np.rint(pixels) if bits != 32 else pixels).astype(dtype)
    if picture.alpha is not None and ext != ".jpg":
        alpha = _convert_alpha(picture.alpha, dtype, scale)
        pixels = np.dstack([pixels, alpha]) if pixels.ndim == 3 else np.dstack([pixels, pixels, pixels, alpha])
    ok, buffer = cv2.imencode(ext, pixels)
    if not ok:
        raise MixmediaError(f"could not encode a {bits}-bit {ext} image")
    return buffer.tobytes()


def _convert_alpha(alpha: np.ndarray, dtype, scale: float) -> np.ndarray:
    if alpha.dtype == dtype:
        return alpha
    source = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(alpha.dtype, 1.0)
    converted = alpha.astype(np.float64) / source * scale
    return (np.rint(converted) if dtype != np.float32 else converted).astype(dtype)


def write(path: str | os.PathLike, picture: Picture, bits: int | None = None) -> Path:
    """Write atomically: encode fully, write a temporary file beside ``path``, then rename it."""
    path = Path(path)
    if path.suffix.lower() not in EXTENSIONS:
        raise MixmediaError(f"{path}: unknown output format {path.suffix!r} (use .png, .jpg or .tif)")
    if not path.parent.is_dir():
        raise MixmediaError(f"{path}: the folder {path.parent} does not exist")
    data = encode(picture, path.suffix.lower(), bits)
    write_bytes_atomically(path, data)
    return path


def write_bytes_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it; an OS failure (no permission,
    a full disk) is a MixmediaError naming the file, and leaves neither a part file nor a changed ``path``."""
    try:
        fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    except OSError as error:
        raise MixmediaError(f"{path}: cannot write there ({error.strerror or error.__class__.__name__})") from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it private; a written image is an ordinary file
        os.replace(temporary, path)
    except BaseException as error:
        if os.path.exists(temporary):
            os.unlink(temporary)
        if isinstance(error, OSError):
            raise MixmediaError(f"{path}: cannot write the file ({error.strerror or error.__class__.__name__})") from None
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    a, b = Path(a), Path(b)
    return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
