"""``mjtrack run``: track a sequence folder and write a result file."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .errors import MjtrackError
from .io import write_npz
from .limbs import MIN_FRAMES, LimbFit, fit_limb_scale
from .model import BodyModel
from .options import STAGES, FrameLog
from .params import ParamSet, resolve
from .result import SCHEMA_VERSION, keypoint_series
from .sequence import Sequence
from .series import Series, Track, load_checkpoint
from .settings import format_settings
from .tracker import Tracker

#: The longer side of the frames as tracked, pixels (``[track] work_size``; 0 for full size).
WORK_SIZE = 640
#: The frames the limb lengths are fitted over (``[track] fit_limbs``; see :mod:`mjtrack.limbs`).
FIT_LIMBS = 45


@dataclasses.dataclass(frozen=True)
class RunResult:
    """What a run produced: the series and the result arrays as written."""

    track: Track
    params: ParamSet
    arrays: dict
    limbs: LimbFit | None = None  # the fitted limb lengths, where they were fitted


def run_sequence(
    seq: Sequence,
    *,
    params: str | None = None,
    start: int | None = None,
    direction: str | None = None,
    options: dict | None = None,
    warn: Callable[[str], None] | None = None,
    on_frame: Callable[[FrameLog], None] | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    frames: list[int] | None = None,
    on_lost: str = "continue",
    checkpoint: Path | None = None,
    checkpoint_every: int = 50,
    resume: bool = False,
    tracker_class: type[Tracker] = Tracker,
    on_fit_progress: Callable[[int, int], None] | None = None,
) -> RunResult:
    """Track ``seq``; the arguments override its settings.

    Parameters
    ----------
    seq : Sequence
    params : str, optional
        A profile or comma-separated joints (``--params``).
    start : int, optional
        The start frame (its pose must be the settings' pose).
    direction : {"forward", "backward", "both"}, optional
    options : dict, optional
        Tracker options (see :class:`mjtrack.tracker.TrackOptions`).
    warn : callable, optional
        Receives one-line warnings.
    on_frame : callable, optional
        Called with each frame's log.
    on_progress : callable, optional
        Called after each step with the steps done and in all (see :meth:`Series.run`).
    frames : list of int, optional
        Track only these frames (default: all of the sequence).
    on_lost : {"continue", "stop"}
        When tracking is lost, go on or stop there (the result says which frames are lost).
    checkpoint : Path, optional
        Write the state here every ``checkpoint_every`` frames (atomically); removed at the end.
    resume : bool
        Continue from ``checkpoint`` (made with the same settings) instead of from the start.
    tracker_class : type
        :class:`Tracker` or a subclass (``tools/one_step.py`` starts each step from the truth).
    on_fit_progress : callable, optional
        Called as the limb lengths are fitted (``[track] fit_limbs``) with the window's steps
        done and expected in all; last with the two equal.

    A KeyboardInterrupt stops tracking cleanly: the result holds the frames done and says it is
    partial (``partial`` is true).
    """
    ts = seq.track_settings
    where = f"{seq.settings_path}: [track]"
    spec = params if params is not None else ts.get("params", "full")
    start = seq.start if start is None else start
    if start not in seq.frames:
        raise MjtrackError(
            f"--start {start}: not a frame of {seq.folder} "
            f"(frames {seq.frames[0]} to {seq.frames[-1]})"
        )
    q0 = seq.q0
    if start != seq.start:
        q0 = _truth_pose(seq, start, warn)
    direction = direction or ts.get("direction", "forward")
    side = ts.get("side", "auto")
    if side == "auto":
        side = seq.model.camera_side(q0, seq.camera_at(start).position)
    bodies = ts.get("bodies")
    if isinstance(bodies, str):
        bodies = [b.strip() for b in bodies.split(",") if b.strip()]
    where_params = "--params" if params is not None else f"{where} params"
    pset = resolve(seq.model, spec, side=side, bodies=bodies, where=where_params)
    opts = seq.track_options(**(options or {}))
    # Large frames are tracked at a working size (the result's cameras are the frames' own).
    size = seq.work_size(int(ts.get("work_size", WORK_SIZE)))
    load, camera_at, _ = seq.resized(size)
    # The person's pixels (a fixed camera's median background, or MediaPipe's segmentation):
    # the silhouette rows; a detector's keypoints: the keypoint rows.
    masks = seq.masks(size) if seq.has_masks and opts.silhouette > 0 else None
    if masks is not None:
        masks = _checked_masks(seq, masks, q0, camera_at(start), start, warn)
    keypoints = seq.keypoints(size) if opts.keypoints > 0 else None
    frames = seq.frames if frames is None else frames
    if warn is not None:
        _warn_gaps(seq, frames, warn)

    def series_of(model: BodyModel, frames: list[int], warn, on_lost: str = on_lost) -> Series:
        ps = pset if model is seq.model else resolve(model, spec, side=side, bodies=bodies,
                                                     where=where_params)  # fmt: skip
        tracker = tracker_class(model, ps, options=opts, warn=warn, fps=seq.fps, masks=masks,
                                keypoints=keypoints)  # fmt: skip
        return Series(tracker, frames, load, camera_at, q0, start=start, direction=direction,
                      on_lost=on_lost)  # fmt: skip

    model, fit = seq.model, None
    window = _fit_window(frames, start, direction, int(ts.get("fit_limbs", FIT_LIMBS)))
    if seq.body_size is not None and len(window) >= MIN_FRAMES:
        steps, scales = len(window) - 1, []

        def cost(scale: float) -> float:
            k = len(scales)
            scales.append(scale)
            shown = None
            if on_fit_progress is not None:  # three scales at least, a window's steps each

                def shown(done: int, total: int) -> None:
                    on_fit_progress(k * steps + steps * done // total, max(3, k + 1) * steps)

            m = BodyModel.from_size(seq.body_size.scaled(scale))
            tr = series_of(m, window, None, on_lost="continue").run(on_progress=shown)
            if tr.partial:  # Ctrl-C while fitting: nothing is tracked yet, so stop here
                raise KeyboardInterrupt
            return float(np.mean([lg.residual for lg in tr.logs if lg.frame != start]))

        t0 = time.perf_counter()
        fit = fit_limb_scale(cost, len(window))
        fit = dataclasses.replace(fit, seconds=time.perf_counter() - t0)
        if on_fit_progress is not None:
            on_fit_progress(len(scales) * steps, len(scales) * steps)
        if fit.scale != 1.0:
            model = BodyModel.from_size(seq.body_size.scaled(fit.scale))
    series = series_of(model, frames, warn)
    pset = series.tracker.params
    if series.total_steps == 0 and warn is not None:
        warn(f"{seq.folder}: no frames {direction} of the start frame {start} (frames "
             f"{frames[0]} to {frames[-1]}): the result holds the start frame only")  # fmt: skip
    fingerprint = _fingerprint(seq, model, spec, start, direction, opts, frames, on_lost)
    if resume:
        if checkpoint is None or not checkpoint.exists():
            raise MjtrackError(f"--resume: no checkpoint {checkpoint} to resume from")
        data = load_checkpoint(checkpoint)
        if str(data.get("fingerprint", "")) != fingerprint:
            raise MjtrackError(f"{checkpoint}: made with other settings or frames; remove it, "
                               "or run without --resume")  # fmt: skip
        series.restore(data)
    save = None
    if checkpoint is not None:

        def save(s: Series) -> None:
            write_npz(checkpoint, {**s.state(), "fingerprint": np.str_(fingerprint)},
                      allow_nonfinite=("log_float",))  # fmt: skip

    tr = series.run(on_frame=on_frame, checkpoint=save, every=checkpoint_every,
                    on_progress=on_progress)  # fmt: skip
    if not np.all(np.isfinite(tr.qpos)):
        raise MjtrackError(f"{seq.folder}: tracking produced non-finite poses")
    settings = dict(seq.settings)
    settings["track"] = {**ts, "params": spec, "start": start, "direction": direction, "side": side}
    arrays = result_arrays(seq, tr, pset, settings, model=model)
    arrays["limb_scale"] = np.float64(fit.scale if fit is not None else 1.0)
    return RunResult(tr, pset, arrays, fit)


def _fit_window(frames: list[int], start: int, direction: str, n: int) -> list[int]:
    """The frames the limb lengths are fitted over: the start frame and up to ``n - 1``
    after it in the tracked direction ("both": forwards, unless fewer frames lie that way);
    none for ``n = 0``."""
    if n <= 0 or start not in frames:
        return []
    i = frames.index(start)
    ahead, behind = frames[i : i + n], frames[max(0, i - n + 1) : i + 1]
    if direction == "backward" or (direction == "both" and len(behind) > len(ahead)):
        return behind
    return ahead


def _warn_gaps(seq: Sequence, frames: list[int], warn) -> None:
    """Warn where the frame numbers jump (a dropped image): the tracker takes every step as
    one frame at the settings' rate, so the motion across a gap is a larger step than the
    prediction expects."""
    steps = np.diff(np.asarray(frames, np.int64))
    gaps = np.flatnonzero(steps > 1)
    if len(gaps):
        i = int(gaps[0])
        missing = int(np.sum(steps[gaps] - 1))
        warn(f"{seq.folder}: {missing} frame number{'s' * (missing > 1)} missing "
             f"(the first gap: {frames[i]} to {frames[i + 1]}); each gap is tracked as one "
             f"step at {seq.fps:g} fps")  # fmt: skip


#: The least share of the start pose's silhouette that the start frame's foreground must cover
#: for the foreground to be used (below it, the background model holds the person, or the
#: pose is far off).
MASK_MIN_COVER = 0.5


def _checked_masks(seq: Sequence, masks, q0, camera, start: int, warn):
    """``masks``, if the start frame's foreground matches the start pose, else None (warned)."""
    from .background import iou
    from .maps import RaycastMaps

    model = RaycastMaps(seq.model)(seq.model.kinematics(q0), camera).body >= 0
    mask = masks(start)
    score = iou(model, mask)
    # The share of the model that the foreground covers: low where the background holds the
    # (still) person, and only their moving parts show; a misaligned pose still covers some.
    covered = float(np.sum(model & mask) / max(int(model.sum()), 1))
    if covered >= MASK_MIN_COVER:
        return masks
    if warn is not None:
        warn(f"{seq.folder}: the foreground of frame {start} covers {covered:.0%} of the start "
             f"pose's silhouette (IoU {score:.2f}); a person who hardly moves is part of the "
             "median background, or the pose is off: tracking without silhouette rows")  # fmt: skip
    return None


def _fingerprint(seq: Sequence, model, spec, start, direction, opts, frames, on_lost) -> str:
    """A digest of everything a run's result depends on (a checkpoint must match it)."""
    import hashlib

    from . import __version__

    text = repr((__version__, seq.settings, spec, start, direction, dataclasses.asdict(opts),
                 list(frames), on_lost, model.xml))  # fmt: skip
    return hashlib.sha256(text.encode()).hexdigest()


def _truth_pose(seq: Sequence, frame: int, warn) -> np.ndarray:
    """The start pose for another start frame: only ground truth can give it."""
    from .result import load_npz

    if not seq.truth_path().exists():
        raise MjtrackError(
            f"--start {frame}: {seq.settings_path} gives the pose of frame {seq.start}; "
            f"set [track] start = {frame} and the [pose] of that frame"
        )
    truth = load_npz(seq.truth_path(), "truth")
    if list(truth["joint_names"]) != list(seq.model.joint_names) or frame not in truth["frames"]:
        raise MjtrackError(f"--start {frame}: {seq.truth_path()} has no pose of this model there")
    if warn is not None:
        warn(f"start pose of frame {frame} taken from {seq.truth_path().name}")
    return truth["qpos"][list(truth["frames"]).index(frame)].copy()


def result_arrays(
    seq: Sequence, tr: Track, pset: ParamSet, settings: dict, *, model: BodyModel | None = None
) -> dict:
    """The result file's arrays (see :mod:`mjtrack.result`) of a track of ``seq`` with
    ``model`` (default: the sequence's)."""
    model = seq.model if model is None else model
    T = len(tr.frames)
    cams = [seq.camera_at(int(f)) for f in tr.frames]
    qvel = np.zeros((T, model.nv))
    for i in range(T):
        qvel[i] = pset.step(model, tr.qpos[i], tr.vel[i]) * seq.fps
    logs = tr.logs
    return {
        "schema": np.int64(SCHEMA_VERSION),
        "kind": np.str_("result"),
        "partial": np.bool_(tr.partial),
        "qpos": tr.qpos,
        "qvel": qvel,
        "frames": tr.frames.astype(np.int64),
        "fps": np.float64(seq.fps),
        "joint_names": np.array(model.joint_names),
        "param_names": np.array(pset.names),
        "bodies": np.array([model.body_names[b] for b in pset.bodies]),
        "param_vel": tr.vel * seq.fps,
        "residual": np.array([lg.residual for lg in logs]),
        "iterations": np.array([lg.iterations for lg in logs], np.int64),
        "cond": np.array([lg.cond for lg in logs]),
        "status": np.array([lg.status for lg in logs]),
        "support": np.array([lg.support for lg in logs]),
        "ms": np.array([lg.ms for lg in logs]),
        "stage_ms": np.array([[lg.stages[s] for s in STAGES] for lg in logs]),
        "stage_names": np.array(STAGES),
        "start": np.int64(settings["track"]["start"]),
        "direction": np.str_(settings["track"]["direction"]),
        "camera_size": np.array([seq.width, seq.height], np.int64),
        "camera_focal": np.float64(seq.camera.focal),
        "camera_pos": np.stack([c.position for c in cams]),
        "camera_rot": np.stack([c.rotation for c in cams]),
        "keypoint_names": np.array(model.keypoint_names),
        "keypoints": keypoint_series(model, tr.qpos),
        "settings": np.str_(format_settings(settings)),
        "model_xml": np.str_(model.xml),
    }


def write_result(path: str | Path, arrays: dict) -> None:
    from .result import NONFINITE_OK

    write_npz(path, arrays, allow_nonfinite=NONFINITE_OK)
