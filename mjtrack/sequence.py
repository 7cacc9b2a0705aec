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
import math
from pathlib import Path

import numpy as np

from .body import BodySize
from .camera import Camera
from .errors import MjtrackError
from .frames import FrameSource
from .model import BodyModel
from .options import TrackOptions
from .settings import SCHEMA, SETTINGS_FILE, read_settings

TRACK_OPTION_KEYS = tuple(f.name for f in dataclasses.fields(TrackOptions))
CAMERA_TRACK_HEADER = ("frame", "x", "y", "z", "look_x", "look_y", "look_z")


class Sequence:
    """An opened sequence folder (frames are read on demand).

    Parameters
    ----------
    folder : str or Path
        The sequence folder, holding ``sequence.toml``.
    """

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        if not self.folder.exists():
            raise MjtrackError(f"{self.folder}: no such sequence folder")
        if not self.folder.is_dir():
            raise MjtrackError(
                f"{self.folder}: not a folder (a sequence is a folder with {SETTINGS_FILE})"
            )
        self.settings_path = self.folder / SETTINGS_FILE
        s = read_settings(self.settings_path)
        self.settings = s
        where = str(self.settings_path)
        self.fps = float(s["sequence"]["fps"])
        self.source = FrameSource(self.folder / s["sequence"]["frames"])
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
        if "track" in cam:
            self._track = self._read_camera_track(self.folder / cam["track"])
        self.model = self._body_model()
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
        bad = self.model.out_of_range(self.q0)
        if bad:
            m = self.model.model
            j = self.model.joint_id(bad[0])
            lo, hi = (math.degrees(x) for x in m.jnt_range[j])
            v = math.degrees(self.q0[m.jnt_qposadr[j]])
            raise MjtrackError(
                f"{where}: [pose] {bad[0]} = {v:.4g} degrees is outside its range "
                f"[{lo:.4g}, {hi:.4g}]"
            )

    def _body_model(self) -> BodyModel:
        body = self.settings.get("body", {})
        where = f"{self.settings_path}: [body]"
        model = body.get("model", "bundled")
        if model == "bundled":
            try:
                size = BodySize.from_height(body.get("height", 1.70), **body.get("size", {}))
            except MjtrackError as exc:
                raise MjtrackError(f"{where} {exc}") from None
            return BodyModel.from_size(size)
        if "height" in body or "size" in body:
            raise MjtrackError(f"{where} height and size apply to the bundled model only")
        path = (self.folder / model).resolve()
        if not path.is_file():
            raise MjtrackError(f"{where} model: no such MJCF file {path}")
        return BodyModel.from_file(path)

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

    def track_options(self, **overrides) -> TrackOptions:
        kw = {k: v for k, v in self.track_settings.items() if k in TRACK_OPTION_KEYS}
        kw.update({k: v for k, v in overrides.items() if v is not None})
        return TrackOptions(**kw)

    def truth_path(self) -> Path:
        return self.folder / "truth.npz"


assert set(TRACK_OPTION_KEYS) <= set(SCHEMA["track"]), "every tracker option belongs in [track]"
