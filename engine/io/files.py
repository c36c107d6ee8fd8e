"""Files written so that nothing is ever half-written: each to a temporary beside its place, moved into place whole
(:func:`write_bytes_atomically`), or a set of them all at once or not at all (:class:`FileSet`)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import MixmediaError
from ..runtime import machine


def write_bytes_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it; an OS failure (no permission,
    a full disk) is a MixmediaError naming the file, and leaves neither a part file nor a changed ``path``."""
    machine.check_output_name(path)
    try:
        fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    except OSError as error:
        raise MixmediaError(f"{path}: cannot write there ({error.strerror or error.__class__.__name__})") from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it private; a written image is an ordinary file
        machine.replace(temporary, path)
    except BaseException as error:
        if os.path.exists(temporary):
            os.unlink(temporary)
        if isinstance(error, OSError):
            raise MixmediaError(f"{path}: cannot write the file ({error.strerror or error.__class__.__name__})") from None
        raise


class FileSet:
    """Files written as one: each to a temporary file (a new folder to a temporary folder) beside its place,
    all renamed into place when the ``with`` block ends without an error; on any error, SIGTERM or Ctrl-C
    included, every temporary is removed and nothing has changed.

    >>> with FileSet() as files:
    ...     files.write(output, encode(picture, ".png"))
    ...     files.write(files.folder(stages) / "01-detail.png", data)
    """

    def __init__(self) -> None:
        self._files: list[tuple[Path, Path]] = []  # (temporary, final)
        self._folders: dict[Path, Path] = {}  # final (absolute) -> temporary, for folders that do not exist yet

    def folder(self, path: str | os.PathLike) -> Path:
        """Where to write the files of folder ``path``: itself if it exists, else its place in a temporary folder."""
        path = Path(path).absolute()
        machine.check_output_name(path)
        for final, temporary in self._folders.items():
            if path == final or final in path.parents:
                inside = temporary / path.relative_to(final)
                inside.mkdir(parents=True, exist_ok=True)
                return inside
        if path.is_dir():
            return path
        top = path
        while not top.parent.exists():
            top = top.parent
        try:
            temporary = Path(tempfile.mkdtemp(prefix=f".{top.name}.", suffix=".part", dir=top.parent))
        except OSError as error:
            raise MixmediaError(f"{path}: cannot make the folder ({error.strerror or error.__class__.__name__})") from None
        os.chmod(temporary, 0o777 & ~_umask())  # mkdtemp makes it private
        self._folders[top] = temporary
        return self.folder(path)

    def write(self, path: str | os.PathLike, data: bytes) -> None:
        path = Path(path)
        machine.check_output_name(path)
        try:
            fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
        except OSError as error:
            raise MixmediaError(f"{path}: cannot write there ({error.strerror or error.__class__.__name__})") from None
        self._files.append((Path(temporary), path))
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
            os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it private; a written image is an ordinary file
        except OSError as error:
            raise MixmediaError(f"{path}: cannot write the file ({error.strerror or error.__class__.__name__})") from None

    def __enter__(self) -> FileSet:
        return self

    def __exit__(self, kind, error, trace) -> None:
        try:
            if kind is None:
                self._commit()
        finally:
            self._remove_temporaries()

    def _commit(self) -> None:
        self._check_places()
        for temporary, final in self._files:
            try:
                machine.replace(temporary, final)
            except OSError as error:
                raise MixmediaError(f"{final}: cannot write the file ({error.strerror or error.__class__.__name__})") from None
        self._files = []
        for final, temporary in list(self._folders.items()):
            try:
                os.rename(temporary, final)
            except OSError as error:
                raise MixmediaError(f"{final}: cannot make the folder ({error.strerror or error.__class__.__name__})") from None
            del self._folders[final]

    def _check_places(self) -> None:
        """Refuse, before anything is moved, a place that cannot take its file (a folder of that name), so that an
        error never comes after some of the set is in place."""
        for _, final in self._files:
            if final.is_dir():
                raise MixmediaError(f"{final}: a folder of that name is in the way; nothing was written")
        for final in self._folders:
            if final.exists():
                raise MixmediaError(f"{final}: something of that name appeared while rendering; nothing was written")

    def _remove_temporaries(self) -> None:
        import shutil

        for temporary, _ in self._files:
            if os.path.lexists(temporary):
                os.unlink(temporary)
        for temporary in self._folders.values():
            shutil.rmtree(temporary, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    a, b = Path(a), Path(b)
    return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
