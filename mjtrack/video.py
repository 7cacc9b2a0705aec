"""Writing image sequences: MP4 (imageio's ffmpeg plugin) or GIF, and contact sheets."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np

from .errors import MjtrackError
from .io import atomic_path

VIDEO_FORMATS = (".mp4", ".gif")


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float) -> int:
    """Write RGB frames (H, W, 3) uint8 as MP4 (H.264) or GIF, by the suffix; returns the count.

    The file appears only when complete (it is written beside and renamed).
    """
    import imageio.v2 as imageio

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise MjtrackError(f"{path}: write .mp4 or .gif, not {suffix or 'no suffix'}")
    n = 0
    with atomic_path(path, suffix) as tmp:
        if suffix == ".mp4":
            # yuv420p needs even sizes; macro_block_size=1 keeps ours and pads nothing.
            writer = imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                        quality=7, pixelformat="yuv420p", macro_block_size=1)  # fmt: skip
        else:
            writer = imageio.get_writer(tmp, format="GIF", mode="I", duration=1000.0 / fps, loop=0)
        try:
            for frame in frames:
                writer.append_data(np.ascontiguousarray(frame))
                n += 1
        finally:
            writer.close()
        if n == 0:
            raise MjtrackError(f"{path}: no frames to write")
    return n


def read_video_info(path: str | Path) -> tuple[int, float, tuple[int, int]]:
    """(frame count, frames per second, (width, height)) of a written MP4 or GIF."""
    path = Path(path)
    if path.suffix.lower() == ".gif":
        import imageio.v3 as iio

        frames = iio.imread(path, index=None)
        duration = float(iio.immeta(path, index=0).get("duration", 100))  # ms per frame
        return len(frames), 1000.0 / duration, (frames.shape[2], frames.shape[1])
    cap = cv2.VideoCapture(str(path))
    try:
        n = 0
        while cap.read()[0]:
            n += 1
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    finally:
        cap.release()
    return n, fps, size


def contact_sheet(tiles: list[np.ndarray], *, columns: int = 4, labels=None,
                  max_width: int = 1600) -> np.ndarray:  # fmt: skip
    """Tiles (H, W, 3) in a grid of ``columns``, labelled, scaled to at most ``max_width``."""
    if not tiles:
        raise MjtrackError("contact sheet: no frames")
    h, w = tiles[0].shape[:2]
    columns = max(1, min(columns, len(tiles)))
    scale = min(1.0, max_width / (columns * w))
    th, tw = max(1, int(h * scale)), max(1, int(w * scale))
    rows = -(-len(tiles) // columns)
    sheet = np.zeros((rows * th, columns * tw, 3), np.uint8)
    for i, tile in enumerate(tiles):
        t = cv2.resize(tile, (tw, th), interpolation=cv2.INTER_AREA) if scale < 1 else tile
        t = np.ascontiguousarray(t)
        if labels is not None:
            cv2.putText(t, str(labels[i]), (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 0), 1,
                        cv2.LINE_AA)  # fmt: skip
        r, c = divmod(i, columns)
        sheet[r * th : (r + 1) * th, c * tw : (c + 1) * tw] = t
    return sheet
