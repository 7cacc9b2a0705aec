"""Frame sources: a folder of numbered images or one video file, read one frame at a time."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import cv2
import numpy as np

from .errors import MjtrackError
from .images import to_gray

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".gif")


class FrameSource:
    """Grey frames by index, read on demand (frames are never all held in memory).

    Parameters
    ----------
    path : Path
        A folder of images named by their frame number (``000000.png`` ...), or a video file.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._video = None
        self._next = 0
        self._recent: dict[int, np.ndarray] = {}  # the last few frames read (grey and masks
        # of one frame then need one read)
        self.size: tuple[int, int] | None = None  # (width, height) once known
        if self.path.is_dir():
            files = [p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
            numbered = {}
            for p in files:
                m = re.fullmatch(r"(\d+)", p.stem)
                if m:
                    n = int(m.group(1))
                    if n in numbered:
                        raise MjtrackError(f"{p}: frame {n} is there twice ({numbered[n].name})")
                    numbered[n] = p
            if not numbered:
                raise MjtrackError(f"{self.path}: no frames (expected files like 000000.png)")
            self.indices = sorted(numbered)
            self._files = numbered
        elif self.path.is_file():
            if self.path.suffix.lower() not in VIDEO_SUFFIXES:
                raise MjtrackError(
                    f"{self.path}: not a frame folder or a video file ({', '.join(VIDEO_SUFFIXES)})"
                )
            cap = cv2.VideoCapture(str(self.path))
            if not cap.isOpened():
                raise MjtrackError(f"{self.path}: cannot open the video")
            n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            self.fps = cap.get(cv2.CAP_PROP_FPS) or None
            cap.release()
            if n <= 0:
                raise MjtrackError(f"{self.path}: the video has no frames")
            self.indices = list(range(n))
            self._files = None
        else:
            raise MjtrackError(f"{self.path}: no such frame folder or video file")

    def __len__(self) -> int:
        return len(self.indices)

    def fingerprint(self) -> str:
        """A digest of the frames' files (names, sizes and modification times): it changes
        when the frames do (see :class:`mjtrack.person.PersonMasks`' cache)."""
        files = [self.path] if self._files is None else [self._files[i] for i in self.indices]
        digest = hashlib.sha1()
        for p in files:
            st = p.stat()
            digest.update(f"{p.name}:{st.st_size}:{st.st_mtime_ns};".encode())
        return digest.hexdigest()

    def name(self, index: int) -> str:
        if self._files is not None:
            return str(self._files[index])
        return f"{self.path} frame {index}"

    def read(self, index: int) -> np.ndarray:
        """The frame as stored: (H, W) or (H, W, C) array, uint8 or uint16 (RGB order).

        The last few frames read are kept, so reading a frame again soon costs nothing; treat
        the array as read-only.
        """
        if index in self._recent:
            return self._recent[index]
        img = self._read(index)
        img.flags.writeable = False
        self._recent[index] = img
        while len(self._recent) > 4:
            del self._recent[next(iter(self._recent))]
        return img

    def _read(self, index: int) -> np.ndarray:
        if self._files is not None:
            if index not in self._files:
                raise MjtrackError(f"{self.path}: there is no frame {index}")
            f = self._files[index]
            img = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
            if img is None:
                raise MjtrackError(
                    f"{f}: cannot read the image (missing, truncated or not an image)"
                )
            if img.ndim == 3:
                img = img[..., [2, 1, 0, 3][: img.shape[2]]] if img.shape[2] in (3, 4) else img
        else:
            img = self._read_video(index)
        self._check_size(img, index)
        return img

    def gray(self, index: int) -> np.ndarray:
        """The frame in grey levels (H, W) float32 in [0, 255]."""
        return to_gray(self.read(index), where=self.name(index))

    def _check_size(self, img: np.ndarray, index: int) -> None:
        size = (img.shape[1], img.shape[0])
        if self.size is None:
            self.size = size
        elif size != self.size:
            raise MjtrackError(
                f"{self.name(index)}: frame is {size[0]}x{size[1]}, "
                f"the others are {self.size[0]}x{self.size[1]}"
            )

    def _read_video(self, index: int) -> np.ndarray:
        if self._video is None or index < self._next:
            if self._video is not None:
                self._video.release()
            self._video = cv2.VideoCapture(str(self.path))
            self._next = 0
            if index > 0:
                self._video.set(cv2.CAP_PROP_POS_FRAMES, index)
                self._next = int(self._video.get(cv2.CAP_PROP_POS_FRAMES))
        frame = None
        while self._next <= index:
            ok, frame = self._video.read()
            if not ok:
                raise MjtrackError(
                    f"{self.path}: the video ends after {self._next} frames "
                    f"(it claims {len(self.indices)})"
                )
            self._next += 1
        return frame[..., ::-1]

    def close(self) -> None:
        if self._video is not None:
            self._video.release()
            self._video = None
