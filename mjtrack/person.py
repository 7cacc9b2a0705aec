"""The person's pixels from a learned segmenter: MediaPipe Pose, where it is installed.

A median background (:mod:`mjtrack.background`) takes in whatever differs from the scene: the
blur halo round the person, their shadow, and it misses clothes the colour of what is behind
them. MediaPipe's pose model (Bazarevsky et al. 2020, "BlazePose") segments the person
itself, offline, from weights that ship inside its package (``pip install 'mjtrack[person]'``).

The model runs in its video mode, which follows the person from frame to frame, so a
sequence's masks are made once, in order, and kept (packed to bits) for the command's life,
and in a file beside the sequence (CACHE_FILE), so that ``init``, ``run`` and ``iou`` each
find them there: MediaPipe takes 44 ms a frame here (18 s for the shared 401-frame walk).
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import os
import warnings
import zipfile
from pathlib import Path

import cv2
import numpy as np

from .background import float_rgb
from .errors import MjtrackError
from .io import write_npz

#: Frames are scaled down to at most this many pixels on their long side for the segmenter
#: (it works at 256x256 inside); the masks come back at the frames' own size.
SEGMENT_SIDE = 640
#: A pixel is the person's where the segmenter's probability passes this.
THRESHOLD = 0.5
#: Keypoints the detector is less sure of than this (its visibility, 0 to 1) are not used.
SEEN = 0.5
#: The model's keypoint sites and MediaPipe Pose's landmarks at them (its 33 landmarks, by
#: index; MediaPipe's left is the person's left, as the model's is).
LANDMARKS = {"left_shoulder": 11, "right_shoulder": 12, "left_elbow": 13, "right_elbow": 14,
             "left_wrist": 15, "right_wrist": 16, "left_hip": 23, "right_hip": 24,
             "left_knee": 25, "right_knee": 26, "left_ankle": 27, "right_ankle": 28,
             "left_heel": 29, "right_heel": 30, "left_toe": 31, "right_toe": 32}  # fmt: skip
#: How many landmarks MediaPipe Pose gives.
NLANDMARKS = 33
#: The file (beside the frames) that keeps a sequence's masks and keypoints between commands.
CACHE_FILE = "person_masks.npz"
#: What to install for the segmenter (the newest MediaPipe whose package carries its pose
#: model and accepts NumPy 2).
INSTALL_HINT = "pip install 'mjtrack[person]' (MediaPipe 0.10.14)"


def available() -> bool:
    """Whether MediaPipe's pose segmenter can be imported."""
    try:
        _pose_module()
    except MjtrackError:
        return False
    return True


def _pose_module():
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from mediapipe.python.solutions import pose
    except ImportError:
        raise MjtrackError(f"the person segmenter needs MediaPipe: {INSTALL_HINT}") from None
    return pose


class PersonMasks:
    """Frame index to the person's pixels (H, W) bool, from MediaPipe Pose's segmentation;
    :meth:`keypoints` gives its 2-D landmarks of the same frames.

    Parameters
    ----------
    read : callable
        Frame index to an image (H, W, 3) RGB, or grey, RGBA, 8 or 16 bit.
    frames : sequence of int
        The sequence's frames, in order; all are segmented on the first call.
    complexity : {0, 1}
        MediaPipe's pose model: 0 lite, 1 full (its heavy model, 2, is not in its package: it
        would download it).
    cache : Path, optional
        A file that keeps the masks and keypoints (made atomically): where it holds those of
        the same frames (``key``), MediaPipe version and options, they are read from it, and
        else they are made and written to it (where the folder can be written).
    key : str
        What identifies the frames' content, e.g. :meth:`mjtrack.frames.FrameSource.fingerprint`.
    """

    def __init__(self, read, frames, *, complexity: int = 1, cache: str | Path | None = None,
                 key: str = ""):  # fmt: skip
        if complexity not in (0, 1):
            raise MjtrackError(f"complexity: expected 0 or 1, got {complexity!r}")
        self._read = read
        self._frames = list(frames)
        self._complexity = complexity
        self._cache = None if cache is None else Path(cache)
        self._key = key
        self._bits: dict[int, np.ndarray] | None = None
        self._points: dict[int, np.ndarray] = {}  # frame -> (33, 3): u, v (px), visibility
        self._shape: tuple[int, int] | None = None

    @classmethod
    def beside(cls, source, folder: str | Path) -> PersonMasks:
        """The masks of a :class:`mjtrack.frames.FrameSource`'s frames, kept in ``folder``'s
        CACHE_FILE under the frames' fingerprint."""
        return cls(source.read, source.indices, cache=Path(folder) / CACHE_FILE,
                   key=source.fingerprint())  # fmt: skip

    def __call__(self, frame: int) -> np.ndarray:
        bits = self._frame_bits(frame)
        h, w = self._shape
        return np.unpackbits(bits, count=h * w).reshape(h, w).astype(bool)

    def _frame_bits(self, frame: int) -> np.ndarray:
        """The packed mask of ``frame``, every frame segmented on the first call."""
        if self._bits is None:
            self._segment_all()
        if frame not in self._bits:
            raise MjtrackError(f"frame {frame}: not a frame of the sequence")
        return self._bits[frame]

    def keypoints(self, frame: int, sites) -> np.ndarray:
        """The landmarks at the named sites in ``frame``: (S, 3) of u, v (pixels of the
        frame) and MediaPipe's visibility (0 to 1); rows of NaN where the site has no landmark
        (see LANDMARKS) or nobody was found."""
        self._frame_bits(frame)  # (segments the frames, checks the frame)
        out = np.full((len(sites), 3), np.nan)
        points = self._points.get(frame)
        if points is not None:
            for i, name in enumerate(sites):
                if name in LANDMARKS:
                    out[i] = points[LANDMARKS[name]]
        return out

    def _cache_key(self) -> str:
        """The frames' key, MediaPipe's version and the options the masks depend on."""
        return (f"{self._key}|mediapipe {_version()}|complexity {self._complexity}|"
                f"side {SEGMENT_SIDE}|threshold {THRESHOLD}")  # fmt: skip

    def _load_cache(self) -> bool:
        """Take the masks and keypoints from the cache file where it holds these frames'."""
        if self._cache is None or not self._cache.is_file():
            return False
        try:
            with np.load(self._cache) as z:
                if str(z["key"]) != self._cache_key() or z["frames"].tolist() != self._frames:
                    return False
                bits, points, shape = z["bits"], z["points"], tuple(int(v) for v in z["shape"])
        except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile):
            return False  # unreadable: made again (and written over)
        if bits.shape[0] != len(self._frames) or points.shape != (len(self._frames), NLANDMARKS, 3):
            return False
        self._shape = shape
        self._bits = dict(zip(self._frames, bits, strict=True))
        self._points = {f: p for f, p in zip(self._frames, points, strict=True)
                        if not np.isnan(p).all()}  # fmt: skip
        return True

    def _save_cache(self) -> None:
        if self._cache is None:
            return
        points = np.full((len(self._frames), NLANDMARKS, 3), np.nan)
        for i, f in enumerate(self._frames):
            if f in self._points:
                points[i] = self._points[f]
        arrays = {"key": np.array(self._cache_key()), "frames": np.array(self._frames),
                  "shape": np.array(self._shape), "points": points,
                  "bits": np.stack([self._bits[f] for f in self._frames])}  # fmt: skip
        with contextlib.suppress(OSError, MjtrackError):  # a folder that cannot be written
            write_npz(self._cache, arrays, allow_nonfinite=("points",))

    def _segment_all(self) -> None:
        if self._load_cache():
            return
        pose = _pose_module()
        bits = {}
        with (
            _quiet(),
            pose.Pose(
                static_image_mode=False, model_complexity=self._complexity, enable_segmentation=True
            ) as model,
        ):
            for f in self._frames:
                # RGB uint8 from grey, RGBA or 16-bit frames too.
                image = np.ascontiguousarray(
                    np.clip(float_rgb(self._read(f)), 0, 255).astype(np.uint8)
                )
                h, w = image.shape[:2]
                scale = min(1.0, SEGMENT_SIDE / max(h, w))
                small = image
                if scale < 1.0:
                    small = cv2.resize(image, (round(w * scale), round(h * scale)),
                                       interpolation=cv2.INTER_AREA)  # fmt: skip
                found = model.process(small)
                if found.segmentation_mask is None:  # nobody found
                    mask = np.zeros((h, w), bool)
                else:
                    prob = cv2.resize(found.segmentation_mask, (w, h),
                                      interpolation=cv2.INTER_LINEAR)  # fmt: skip
                    mask = prob > THRESHOLD
                if found.pose_landmarks is not None:
                    marks = found.pose_landmarks.landmark
                    # (Normalised over the image; pixel centres at whole numbers.)
                    self._points[f] = np.array(
                        [(p.x * w - 0.5, p.y * h - 0.5, p.visibility) for p in marks]
                    )
                self._shape = (h, w)
                bits[f] = np.packbits(mask.reshape(-1))
        self._bits = bits
        self._save_cache()


def _version() -> str:
    try:
        return importlib.metadata.version("mediapipe")
    except importlib.metadata.PackageNotFoundError:
        return "none"


@contextlib.contextmanager
def _quiet():
    """MediaPipe's C++ side logs to standard error as it starts (TensorFlow Lite's delegate,
    its feedback manager): hold file descriptor 2 while it runs."""
    try:
        saved = os.dup(2)
    except OSError:  # pragma: no cover - no standard error to hold
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    yield
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)
