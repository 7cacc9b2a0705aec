"""Result and truth files (.npz): what they hold, writing them whole, reading them with checks.

``result.npz`` (schema version :data:`SCHEMA_VERSION`):

============== ================ ===================================================
key            shape            meaning
============== ================ ===================================================
schema         ()               schema version (int)
kind           ()               "result"
partial        ()               true when tracking was interrupted or stopped early
qpos           (T, nq)          pose per frame, rad and m
qvel           (T, nv)          joint velocity from each frame to the next, rad/s and m/s
                                (zero in the last frame)
frames         (T,)             frame indices
fps            ()               frames per second
joint_names    (nq,)            joint names, qpos order
param_names    (k,)             the estimated parameters
param_vel      (T, k)           estimated parameter velocities, per second
bodies         (B,)             the parts whose pixels were used (the tracked parts)
residual       (T,)             RMS brightness difference after convergence, grey levels
iterations     (T,)             iterations
cond           (T,)             condition number of the system
status         (T,)             "ok", "degraded" or "lost" (the start frame is "ok"); once
                                lost, the rest of that run is lost
support        (T,)             how well the image supports the model, 0 to 1
ms             (T,)             time per frame, ms
stage_ms       (T, 4)           time per stage, ms (stage_names)
stage_names    (4,)             maps, image, solve, integrate
start          ()               the start frame
direction      ()               forward, backward or both
camera_size    (2,)             width, height, pixels
camera_focal   ()               focal length, pixels
camera_pos     (T, 3)           camera position per frame, m
camera_rot     (T, 3, 3)        camera rotation per frame (rows: right, down, forward)
keypoint_names (K,)             keypoint sites
keypoints      (T, K, 3)        keypoint positions, m
settings       ()               the settings used (TOML text)
model_xml      ()               the body model tracked (MJCF text)
limb_scale     ()               its limb lengths as a factor of the settings' body's
                                (``[track] fit_limbs``; 1 where not fitted; optional)
============== ================ ===================================================

``truth.npz`` holds ``kind`` = "truth", ``schema``, ``qpos``, ``frames``, ``fps``,
``joint_names``, ``keypoint_names``, ``keypoints``, ``motion`` and ``model_xml``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import MjtrackError
from .model import BodyModel

SCHEMA_VERSION = 1

RESULT_KEYS = (
    "schema",
    "kind",
    "partial",
    "qpos",
    "qvel",
    "frames",
    "fps",
    "joint_names",
    "param_names",
    "bodies",
    "param_vel",
    "residual",
    "iterations",
    "cond",
    "status",
    "support",
    "ms",
    "stage_ms",
    "stage_names",
    "start",
    "direction",
    "camera_size",
    "camera_focal",
    "camera_pos",
    "camera_rot",
    "keypoint_names",
    "keypoints",
    "settings",
    "model_xml",
)
TRUTH_KEYS = (
    "schema",
    "kind",
    "qpos",
    "frames",
    "fps",
    "joint_names",
    "keypoint_names",
    "keypoints",
    "model_xml",
)
#: Per-frame values that may be non-finite where the frame says why (a lost frame).
NONFINITE_OK = ("residual", "cond")


def keypoint_series(model: BodyModel, qpos: np.ndarray) -> np.ndarray:
    """Keypoint positions (T, K, 3), m, for a pose series (T, nq)."""
    return np.stack([model.keypoints(q) for q in qpos])


def truth_arrays(
    model: BodyModel, qpos: np.ndarray, frames: np.ndarray, fps: float, motion: str
) -> dict:
    return {
        "schema": np.int64(SCHEMA_VERSION),
        "kind": np.str_("truth"),
        "qpos": qpos,
        "frames": np.asarray(frames, np.int64),
        "fps": np.float64(fps),
        "joint_names": np.array(model.joint_names),
        "keypoint_names": np.array(model.keypoint_names),
        "keypoints": keypoint_series(model, qpos),
        "motion": np.str_(motion),
        "model_xml": np.str_(model.xml),
    }


def load_npz(path: str | Path, kind: str) -> dict:
    """Read a result or truth file and check its keys, version, shapes and values.

    Parameters
    ----------
    path : path
    kind : {"result", "truth"}

    Raises
    ------
    MjtrackError
        The file is missing or unreadable, lacks keys, has a newer schema, or holds
        non-finite values where there must be none.
    """
    path = Path(path)
    if path.is_file():
        with open(path, "rb") as f:
            if f.read(4) != b"PK\x03\x04":  # an .npz is a zip archive
                raise MjtrackError(f"{path}: not an .npz file (expected a {kind} file)")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise MjtrackError(f"{path}: no such file") from None
    except Exception as exc:
        raise MjtrackError(
            f"{path}: not a readable .npz file ({type(exc).__name__}: {exc})"
        ) from None
    if "kind" in data and str(data["kind"]) != kind:
        raise MjtrackError(f"{path}: this is a {data['kind']} file, expected a {kind} file")
    keys = RESULT_KEYS if kind == "result" else TRUTH_KEYS
    if kind == "result":  # keys that early version-1 files lack
        if "frames" in data:
            data.setdefault("partial", np.bool_(False))
            data.setdefault("support", np.ones(len(data["frames"])))
        if "model_xml" in data and "bodies" not in data:
            data["bodies"] = np.array(model_of(data).body_names[1:])
    missing = [k for k in keys if k not in data]
    if missing:
        raise MjtrackError(f"{path}: not a {kind} file: missing {', '.join(missing)}")
    version = int(data["schema"])
    if version > SCHEMA_VERSION:
        raise MjtrackError(
            f"{path}: schema version {version} is newer than this mjtrack reads "
            f"({SCHEMA_VERSION}); upgrade mjtrack"
        )
    T = len(data["frames"])
    nq = len(data["joint_names"])
    if data["qpos"].shape != (T, nq):
        raise MjtrackError(f"{path}: qpos has shape {data['qpos'].shape}, expected ({T}, {nq})")
    for k, a in data.items():
        if a.dtype.kind == "f" and k not in NONFINITE_OK and not np.all(np.isfinite(a)):
            raise MjtrackError(f"{path}: {k} holds non-finite values")
    return data


def estimated_joints(result: dict) -> set[str]:
    """The joints whose values a result's run estimated: its ``param_names``, with the
    virtual ``root_forward`` as the two slides it moves, ``root_x`` and ``root_y``."""
    names = {str(p) for p in result["param_names"]}
    if "root_forward" in names:
        names |= {"root_x", "root_y"}
    return names


def model_of(data: dict) -> BodyModel:
    """The body model stored in a result or truth file."""
    return BodyModel(str(data["model_xml"]), source="model_xml of the file")


def throughput(ms: np.ndarray) -> float:
    """Frames per second over all the frames tracked (``ms``: (T,) each frame's time, ms),
    the slow ones included: the frames that search for a lost leg or knee, or start from a
    grid, take ten times a median frame's time, and a median hides them."""
    total = float(np.sum(ms))
    return 1000 * len(ms) / total if total > 0 else float("nan")
