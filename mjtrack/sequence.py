"""A sequence folder: its settings file, frames, camera (fixed or tracked), body and start pose.

::

    seq/
      sequence.toml        settings (see README: "The sequence folder")
      frames/000000.png    frames, or one video file named in the settings
      camera_track.csv     optional: the camera pose of every frame
      truth.npz            optional: ground truth (written by mjtrack synth)
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import math
from pathlib import Path

import cv2
import numpy as np

from .body import BodySize
from .camera import Camera
from .errors import MjtrackError
from .frames import FrameSource
from .model import BodyModel
from .options import TrackOptions
from .person import INSTALL_HINT
from .settings import SCHEMA, SETTINGS_FILE, check_value, read_settings

TRACK_OPTION_KEYS = tuple(f.name for f in dataclasses.fields(TrackOptions))
CAMERA_TRACK_HEADER = ("frame", "x", "y", "z", "look_x", "look_y", "look_z")


class Sequence:
    """An opened sequence folder (frames are read on demand).

    Parameters
    ----------
    folder : str or Path
        The sequence folder, holding ``sequence.toml``.
    track : dict, optional
        ``[track]`` values that override the file's (checked as the file's are).
    foreground : {"background", "person"}, optional
        Overrides ``[sequence] foreground`` (how :meth:`masks` tells the person's pixels).
    """

    def __init__(self, folder: str | Path, *, track: dict | None = None,
                 foreground: str | None = None):  # fmt: skip
        self.folder = Path(folder)
        if not self.folder.exists():
            raise MjtrackError(f"{self.folder}: no such sequence folder")
        if not self.folder.is_dir():
            raise MjtrackError(
                f"{self.folder}: not a folder (a sequence is a folder with {SETTINGS_FILE})"
            )
        self.settings_path = self.folder / SETTINGS_FILE
        s = read_settings(self.settings_path)
        if track:
            for key, value in track.items():
                check_value("track", key, value, where=f"{self.settings_path} (overrides)")
            s = {**s, "track": {**s.get("track", {}), **track}}
        self.settings = s
        where = str(self.settings_path)
        self.fps = float(s["sequence"]["fps"])
        self.source = FrameSource(self.folder / s["sequence"]["frames"])
        if foreground is not None:
            check_value("sequence", "foreground", foreground, where="--foreground")
            s = {**s, "sequence": {**s["sequence"], "foreground": foreground}}
        self.foreground = s["sequence"].get("foreground", "background")
        self.detector = s["sequence"].get("keypoints", "none")
        for key, value in (("foreground", "person"), ("keypoints", "mediapipe")):
            if s["sequence"].get(key) == value and importlib.util.find_spec("mediapipe") is None:
                raise MjtrackError(
                    f'{where}: [sequence] {key} = "{value}" needs MediaPipe: {INSTALL_HINT}'
                )
        self._person = None  # PersonMasks, made on first use (see _segmenter)
        self.frames = list(self.source.indices)
        cam = s["camera"]
        self.width, self.height = int(cam["width"]), int(cam["height"])
        self._camera_kw = dict(
            width=self.width,
            height=self.height,
            fovy=cam.get("fovy"),
            focal=cam.get("focal"),
            up=cam.get("up", [0.0, 0.0, 1.0]),
        )
        try:
            self.camera = Camera.look_at(cam["position"], cam["look_at"], **self._camera_kw)
        except MjtrackError as exc:
            raise MjtrackError(f"{where}: [camera] {exc}") from None
        self._track: dict[int, Camera] | None = None
        self._background: dict = {}  # frame size -> Background
        if "track" in cam:
            self._track = self._read_camera_track(self.folder / cam["track"])
        #: The body model, and the bundled body's dimensions (None for an MJCF file of the
        #: user's).
        self.model, self.body_size = self._body_model()
        track = s.get("track", {})
        self.track_settings = track
        self.start = int(track.get("start", self.frames[0]))
        if self.start not in self.frames:
            raise MjtrackError(
                f"{where}: [track] start = {self.start} is not a frame of the sequence "
                f"(frames {self.frames[0]} to {self.frames[-1]})"
            )
        self.q0 = self.model.qpos_from_named(
            s.get("pose", {}), degrees=True, where=f"{where}: [pose]"
        )
        # A value at a range limit, written rounded (``mjtrack init`` writes 3 decimals), may
        # lie past it by a hair: within a hundredth of a degree it is taken as the limit.
        bad = self.model.out_of_range(self.q0, tol=math.radians(0.01))
        if bad:
            m = self.model.model
            j = self.model.joint_id(bad[0])
            lo, hi = (math.degrees(x) for x in m.jnt_range[j])
            v = math.degrees(self.q0[m.jnt_qposadr[j]])
            raise MjtrackError(
                f"{where}: [pose] {bad[0]} = {v:.6g} degrees is outside its range "
                f"[{lo:.6g}, {hi:.6g}]"
            )
        self.model.clip_to_range(self.q0)

    def _body_model(self) -> tuple[BodyModel, BodySize | None]:
        body = self.settings.get("body", {})
        where = f"{self.settings_path}: [body]"
        model = body.get("model", "bundled")
        if model == "bundled":
            try:
                size = BodySize.from_height(body.get("height", 1.70), **body.get("size", {}))
            except MjtrackError as exc:
                raise MjtrackError(f"{where} {exc}") from None
            return BodyModel.from_size(size), size
        if "height" in body or "size" in body:
            raise MjtrackError(f"{where} height and size apply to the bundled model only")
        path = (self.folder / model).resolve()
        if not path.is_file():
            raise MjtrackError(f"{where} model: no such MJCF file {path}")
        return BodyModel.from_file(path), None

    def _read_camera_track(self, path: Path) -> dict[int, Camera]:
        try:
            rows = list(csv.reader(path.read_text(encoding="utf-8").splitlines()))
        except OSError as exc:
            raise MjtrackError(f"{path}: cannot read the camera track: {exc}") from None
        if not rows or tuple(c.strip() for c in rows[0]) != CAMERA_TRACK_HEADER:
            raise MjtrackError(f"{path}: the first line must be {','.join(CAMERA_TRACK_HEADER)}")
        cams = {}
        for line, row in enumerate(rows[1:], start=2):
            try:
                values = [float(c) for c in row]
                if len(values) != 7 or not all(math.isfinite(v) for v in values):
                    raise ValueError
            except ValueError:
                raise MjtrackError(f"{path}:{line}: expected 7 finite numbers") from None
            cams[int(values[0])] = Camera.look_at(values[1:4], values[4:7], **self._camera_kw)
        missing = [f for f in self.frames if f not in cams]
        if missing:
            raise MjtrackError(f"{path}: no camera for frame {missing[0]} ({len(missing)} missing)")
        return cams

    def camera_at(self, frame: int) -> Camera:
        """The camera of ``frame``."""
        return self.camera if self._track is None else self._track[frame]

    def load(self, frame: int) -> np.ndarray:
        """Frame ``frame`` in grey levels (H, W) float32, checked against the camera size."""
        img = self.source.gray(frame)
        if img.shape != (self.height, self.width):
            raise MjtrackError(
                f"{self.source.name(frame)}: frame is {img.shape[1]}x{img.shape[0]}, "
                f"the settings say {self.width}x{self.height}"
            )
        return img

    @property
    def fixed_camera(self) -> bool:
        """True where one camera pose holds for every frame (no camera track, or a still one)."""
        if self._track is None:
            return True
        first = self._track[self.frames[0]]
        return all(
            np.abs(c.position - first.position).max() <= 1e-6
            and np.abs(c.rotation - first.rotation).max() <= 1e-9
            for c in self._track.values()
        )

    def work_size(self, longest: int) -> tuple[int, int]:
        """The frame size (width, height) with the longer side at most ``longest`` (0: as is)."""
        s = 1.0 if longest <= 0 else min(1.0, longest / max(self.width, self.height))
        return max(8, round(self.width * s)), max(8, round(self.height * s))

    def resized(self, size: tuple[int, int]):
        """``(load, camera_at, read)`` for frames resized to ``size`` (width, height)."""
        if size == (self.width, self.height):
            return self.load, self.camera_at, self.source.read

        def load(frame: int) -> np.ndarray:
            return cv2.resize(self.load(frame), size, interpolation=cv2.INTER_AREA)

        def camera_at(frame: int) -> Camera:
            return self.camera_at(frame).resized(*size)

        def read(frame: int) -> np.ndarray:
            return cv2.resize(self.source.read(frame), size, interpolation=cv2.INTER_AREA)

        return load, camera_at, read

    @property
    def has_masks(self) -> bool:
        """Whether :meth:`masks` can tell the person's pixels: a learned segmenter works with
        any camera, a median background with a fixed one only."""
        return self.foreground == "person" or self.fixed_camera

    def masks(self, size: tuple[int, int] | None = None):
        """Frame index to the person's pixels (H, W) bool.

        From the ``[sequence] foreground`` setting: ``"background"`` (the default) is a median
        background, for a fixed camera only, built on first use (it reads frames spread over
        the whole sequence), with the last few masks kept; ``"person"`` is MediaPipe's person
        segmentation (:mod:`mjtrack.person`), made for every frame on the first call. The
        segmenter finds a person only once most of them shows: with a fixed camera, a frame
        where it finds nobody takes the median background's mask (the shared walk's first 35
        frames, where she comes into view).

        Parameters
        ----------
        size : (width, height), optional
            Masks of the frames resized to this size (default: the frames' own).
        """
        size = size or (self.width, self.height)
        if self.foreground == "person":
            person = self._person_masks(size)
            if not self.fixed_camera:
                return person
            background = self._background_masks(size)

            def either(frame: int) -> np.ndarray:
                found = person(frame)
                return found if found.any() else background(frame)

            return either
        if not self.fixed_camera:
            raise MjtrackError(f"{self.settings_path}: the camera moves; no background model")
        return self._background_masks(size)

    def _background_masks(self, size: tuple[int, int]):
        from .background import Background

        read = self.resized(size)[2]
        recent = {}

        def mask(frame: int) -> np.ndarray:
            if frame not in recent:
                if self._background.get(size) is None:
                    self._background[size] = Background.from_frames(read, self.frames)
                recent[frame] = self._background[size].mask(read(frame))
                while len(recent) > 4:
                    del recent[next(iter(recent))]
            return recent[frame]

        return mask

    def _segmenter(self):
        """MediaPipe's masks and keypoints of the frames (made on first use)."""
        from .person import PersonMasks

        if self._person is None:
            self._person = PersonMasks.beside(self.source, self.folder)
        return self._person

    def _person_masks(self, size: tuple[int, int]):
        person = self._segmenter()
        if size == (self.width, self.height):
            return person

        def mask(frame: int) -> np.ndarray:
            full = person(frame).astype(np.uint8)
            return cv2.resize(full, size, interpolation=cv2.INTER_NEAREST).astype(bool)

        return mask

    def keypoints(self, size: tuple[int, int] | None = None):
        """Frame index to 2-D keypoints at the model's sites (S, 3): u, v in pixels of frames
        resized to ``size``, and a confidence 0 to 1 (NaN rows where there is none); None
        where the sequence has no keypoint detector (``[sequence] keypoints``).

        MediaPipe's keypoints come from the same pass as its person masks."""
        if self.detector == "none":
            return None
        size = size or (self.width, self.height)
        person, sites = self._segmenter(), self.model.site_names
        sx, sy = size[0] / self.width, size[1] / self.height

        def points(frame: int) -> np.ndarray:
            out = person.keypoints(frame, sites)
            # Pixel centres at whole numbers in both sizes.
            out[:, 0] = (out[:, 0] + 0.5) * sx - 0.5
            out[:, 1] = (out[:, 1] + 0.5) * sy - 0.5
            return out

        return points

    def track_options(self, **overrides) -> TrackOptions:
        kw = {k: v for k, v in self.track_settings.items() if k in TRACK_OPTION_KEYS}
        kw.update({k: v for k, v in overrides.items() if v is not None})
        return TrackOptions(**kw)

    def truth_path(self) -> Path:
        return self.folder / "truth.npz"


assert set(TRACK_OPTION_KEYS) <= set(SCHEMA["track"]), "every tracker option belongs in [track]"
