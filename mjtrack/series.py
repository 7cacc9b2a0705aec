"""A tracked series: runs forward, backward or both from the start frame (6.3), joined, with
checkpoints to resume from after a crash and a partial series when interrupted.

Tracking is deterministic (the same input and settings give bit-identical results), so a run
resumed from a checkpoint ends exactly as an uninterrupted one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .camera import Camera
from .errors import MjtrackError
from .options import STAGES, FrameLog
from .tracker import Tracker

CHECKPOINT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class Track:
    """A tracked series in frame order.

    Attributes
    ----------
    frames : (T,) ndarray of int
    qpos : (T, nq) ndarray
        Pose per frame, rad and m.
    vel : (T, k) ndarray
        Parameter velocity from each frame to the next, per frame (zero for the last).
    logs : tuple of FrameLog
        One per frame (the start frame's is a placeholder with status "ok").
    partial : bool
        The run was interrupted (or stopped when tracking was lost) before the end.
    """

    frames: np.ndarray
    qpos: np.ndarray
    vel: np.ndarray
    logs: tuple
    partial: bool = False


class Series:
    """Tracks a sequence's frames run by run, step by step; can checkpoint and resume.

    Parameters
    ----------
    tracker : Tracker
    frames : sequence of int
        The frame indices available, ascending.
    load : callable
        Frame index to grey image (H, W) float32.
    camera_at : callable
        Frame index to Camera.
    q0 : (nq,) ndarray
        Pose in the start frame.
    start : int
    direction : {"forward", "backward", "both"}
    on_lost : {"continue", "stop"}
        When tracking is lost: go on (the frames keep the status "lost") or end the run there.
    """

    def __init__(
        self,
        tracker: Tracker,
        frames: Sequence[int],
        load: Callable[[int], np.ndarray],
        camera_at: Callable[[int], Camera],
        q0: np.ndarray,
        *,
        start: int,
        direction: str = "forward",
        on_lost: str = "continue",
    ):
        frames = list(frames)
        if start not in frames:
            raise MjtrackError(f"start frame {start} is not among the frames")
        if direction not in ("forward", "backward", "both"):
            raise MjtrackError(f"direction must be forward, backward or both, not {direction!r}")
        if on_lost not in ("continue", "stop"):
            raise MjtrackError(f"--on-lost must be continue or stop, not {on_lost!r}")
        self.tracker, self.load, self.camera_at = tracker, load, camera_at
        self.q0, self.start, self.on_lost = np.array(q0, float), start, on_lost
        i0 = frames.index(start)
        self.runs: list[list[int]] = []
        if direction in ("backward", "both"):
            self.runs.append(frames[i0::-1])
        if direction in ("forward", "both"):
            self.runs.append(frames[i0:])
        k = len(tracker.params)
        self.k = k
        self.poses: dict[int, np.ndarray] = {start: self.q0.copy()}
        self.vels: dict[int, np.ndarray] = {}
        placeholder = FrameLog(start, 0.0, 0, float("nan"), "ok", 0.0, 0, False, False,
                               dict.fromkeys(STAGES, 0.0))  # fmt: skip
        self.logs: dict[int, FrameLog] = {start: placeholder}
        self.rewound: set[int] = set()  # runs tracked again with their gait period known
        self.spent: dict[int, tuple[float, dict]] = {}  # a first pass's ms (and stages) per frame
        self.run_index = 0  # the run under way
        self.pos = 0  # index in that run of the last frame with a pose
        self.pred: np.ndarray | None = None
        self._begun = False
        self.total_steps = sum(len(r) - 1 for r in self.runs)  # (grows by a rewind's frames)
        self.steps_done = 0

    @property
    def done(self) -> bool:
        return self.run_index >= len(self.runs)

    def _begin_run(self, gait=None) -> None:
        run = self.runs[self.run_index]
        self._img0 = self.load(run[self.pos])
        self.tracker.begin(self.load(run[0]), self.q0, self.camera_at(run[0]), gait=gait)
        self._begun = True

    def _rewind(self, gait: tuple) -> None:
        """Track the run again from its start, with the gait the tracker has just found (see
        TrackOptions.rewind); the first pass's time stays counted in each frame's log."""
        run = self.runs[self.run_index]
        for f in run[1 : self.pos + 1]:
            log = self.logs.pop(f)
            self.spent[f] = (log.ms, log.stages)
            self.poses.pop(f)
            self.vels.pop(min(f, run[run.index(f) - 1]), None)
        self.rewound.add(self.run_index)
        self.total_steps += self.pos
        self.pos = 0
        self.pred = None
        self._begin_run(gait)

    def step(self) -> FrameLog | None:
        """Track one more frame; returns its log (None when every run is done)."""
        while not self.done and self.pos >= len(self.runs[self.run_index]) - 1:
            self._next_run()
        if self.done:
            return None
        run = self.runs[self.run_index]
        if not self._begun:
            self._begin_run()
        a, b = run[self.pos], run[self.pos + 1]
        img1 = self.load(b)
        q, vel, log = self.tracker.step(a, self.poses[a], (self._img0, img1),
                                        (self.camera_at(a), self.camera_at(b)), self.pred,
                                        keys=(a, b), next_frame=b)  # fmt: skip
        self.poses[b] = q
        # The series keeps velocities in forward time: a backward step's sign is changed.
        if b > a:
            self.vels[a] = vel
        else:
            self.vels[b] = -vel
        if b in self.spent:  # tracked twice (see _rewind): both passes' time
            ms, stages = self.spent.pop(b)
            log = dataclasses.replace(log, ms=log.ms + ms,
                                      stages={s: v + stages[s] for s, v in log.stages.items()})  # fmt: skip
        self.logs[b] = log
        self.pred = vel
        self._img0 = img1
        self.pos += 1
        self.steps_done += 1
        if log.status == "lost" and self.on_lost == "stop":
            self._stopped = True
            self._next_run()
        elif self.tracker.options.rewind and self.run_index not in self.rewound:
            gait = self.tracker.found_gait()
            if gait is not None:
                self._rewind(gait)
        return log

    def _next_run(self) -> None:
        self.run_index += 1
        self.pos = 0
        self.pred = None
        self._begun = False

    def run(self, on_frame: Callable[[FrameLog], None] | None = None,
            checkpoint: Callable[[Series], None] | None = None, every: int = 0,
            on_progress: Callable[[int, int], None] | None = None) -> Track:  # fmt: skip
        """Track to the end; Ctrl-C (KeyboardInterrupt) returns the partial series.

        Parameters
        ----------
        on_frame : callable, optional
            Called with each frame's log.
        on_progress : callable, optional
            Called after each step with the steps done and the steps in all (which grows
            when a run is rewound: see TrackOptions.rewind).
        checkpoint : callable, optional
            Called with the series every ``every`` frames.
        """
        try:
            while True:
                log = self.step()
                if log is None:
                    break
                if on_frame is not None:
                    on_frame(log)
                if on_progress is not None:
                    on_progress(self.steps_done, self.total_steps)
                if checkpoint is not None and every and self.steps_done % every == 0:
                    checkpoint(self)
        except KeyboardInterrupt:
            return self.result(partial=True)
        return self.result(partial=getattr(self, "_stopped", False))

    def result(self, *, partial: bool = False) -> Track:
        order = sorted(self.poses)
        qpos = np.stack([self.poses[f] for f in order])
        vel = np.stack([self.vels.get(f, np.zeros(self.k)) for f in order])
        return Track(np.array(order), qpos, vel, tuple(self.logs[f] for f in order), partial)

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> dict:
        """Everything needed to continue, as arrays (see :meth:`restore`)."""
        order = sorted(self.poses)
        logs = [self.logs[f] for f in order]
        vel_frames = sorted(self.vels)
        out = {
            "checkpoint": np.int64(CHECKPOINT_VERSION),
            "run_index": np.int64(self.run_index),
            "pos": np.int64(self.pos),
            "pred": np.zeros(0) if self.pred is None else self.pred,
            "has_pred": np.bool_(self.pred is not None),
            "stopped": np.bool_(getattr(self, "_stopped", False)),
            "frames": np.array(order, np.int64),
            "qpos": np.stack([self.poses[f] for f in order]),
            "vel_frames": np.array(vel_frames, np.int64),
            "vel": np.stack([self.vels[f] for f in vel_frames])
            if vel_frames
            else np.zeros((0, self.k)),
            "log_float": np.array([[lg.residual, lg.cond, lg.ms, lg.support] for lg in logs]),
            "log_int": np.array(
                [[lg.frame, lg.iterations, lg.samples, lg.clipped, lg.proximal] for lg in logs],
                np.int64,
            ),  # fmt: skip
            "log_status": np.array([lg.status for lg in logs]),
            "log_stages": np.array([[lg.stages[s] for s in STAGES] for lg in logs]),
            "rewound": np.array(sorted(self.rewound), np.int64),
            "steps": np.array([self.steps_done, self.total_steps], np.int64),
            "spent_frames": np.array(sorted(self.spent), np.int64),
            "spent": np.array(
                [
                    [self.spent[f][0]] + [self.spent[f][1][s] for s in STAGES]
                    for f in sorted(self.spent)
                ]
            ).reshape(-1, 1 + len(STAGES)),
        }
        out.update({f"tracker_{k}": v for k, v in self.tracker.state().items()})
        return out

    def restore(self, data: dict) -> None:
        """Continue from :meth:`state` (a series built with the same arguments)."""
        if int(data["checkpoint"]) != CHECKPOINT_VERSION:
            raise MjtrackError("the checkpoint is from another version of mjtrack")
        self.run_index, self.pos = int(data["run_index"]), int(data["pos"])
        self.pred = np.array(data["pred"]) if bool(data["has_pred"]) else None
        if bool(data["stopped"]):
            self._stopped = True
        self.rewound = {int(i) for i in data.get("rewound", ())}
        if "steps" in data:
            self.steps_done, self.total_steps = (int(x) for x in data["steps"])
        else:  # (a checkpoint from before rewinding)
            self.steps_done = sum(len(r) - 1 for r in self.runs[: self.run_index]) + self.pos
        self.spent = {
            int(f): (float(row[0]), dict(zip(STAGES, (float(x) for x in row[1:]), strict=True)))
            for f, row in zip(data.get("spent_frames", ()), data.get("spent", ()), strict=True)
        }
        self.poses = {
            int(f): np.array(q) for f, q in zip(data["frames"], data["qpos"], strict=True)
        }
        self.vels = {
            int(f): np.array(v) for f, v in zip(data["vel_frames"], data["vel"], strict=True)
        }
        self.logs = {}
        for fl, it, st, sg in zip(data["log_float"], data["log_int"], data["log_status"],
                                  data["log_stages"], strict=True):  # fmt: skip
            residual, cond, ms, support = (float(x) for x in fl)
            frame, iters, samples, clipped, proximal = (int(x) for x in it)
            self.logs[frame] = FrameLog(frame, residual, iters, cond, str(st), ms, samples,
                                        bool(clipped), bool(proximal),
                                        dict(zip(STAGES, (float(x) for x in sg), strict=True)),
                                        support)  # fmt: skip
        if not self.done and self.pos > 0:
            self._begin_run()
            state = {k[8:]: v for k, v in data.items() if k.startswith("tracker_")}
            self.tracker.restore(state)
            ref = int(state.get("ref_frame", -1))
            if ref >= 0:  # an anchor reference after a turn (see TrackOptions.reanchor)
                self.tracker.set_reference(self.load(ref), np.array(state["ref_pose"]),
                                           self.camera_at(ref), frame=ref)  # fmt: skip


def load_checkpoint(path: Path) -> dict:
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except Exception as exc:
        raise MjtrackError(f"{path}: not a readable checkpoint ({exc})") from None
