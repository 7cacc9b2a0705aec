"""Files written whole or not at all: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import MjtrackError


def check_folder(path: str | Path) -> Path:
    """``path`` as a Path, once its folder is known to exist (an output's check before the
    work that makes it)."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise MjtrackError(f"{path}: the folder {path.parent} does not exist")
    return path


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str = ""):
    """Yield a temporary path beside ``path``; on success it replaces ``path``, else vanishes."""
    path = check_folder(path)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=suffix or path.suffix, dir=path.parent
    )
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file private (0600); the result gets the usual mode instead.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_npz(path: str | Path, arrays: dict, *, allow_nonfinite: tuple[str, ...] = ()) -> None:
    """Save arrays to ``path`` (.npz, compressed) atomically.

    Float arrays must be finite, except those named in ``allow_nonfinite`` (a per-frame residual
    of a lost frame is NaN, say, and says so).
    """
    for name, a in arrays.items():
        a = np.asarray(a)
        if a.dtype.kind == "f" and name not in allow_nonfinite and not np.all(np.isfinite(a)):
            raise MjtrackError(f"{path}: refusing to write non-finite values in {name!r}")
    with atomic_path(path, ".npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)


def write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_image(path: str | Path, image: np.ndarray) -> None:
    """Write an RGB (H, W, 3) or grey (H, W) uint8 image (PNG or JPEG by the suffix)."""
    import cv2

    path = Path(path)
    img = image[..., ::-1] if image.ndim == 3 else image
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), np.ascontiguousarray(img)):
            raise MjtrackError(f"{path}: could not write the image")
