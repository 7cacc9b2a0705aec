"""The tracker: per frame, estimate the parameter velocities from image gradients, then move.

Each frame pair (t, t+1) goes through named stages:

1. configuration: the model at the pose of frame t and the prediction r of the velocities;
2. maps: the region and depth maps at frame t give the sample pixels and their 3-D points
   (with ``full``, those that frame t+1 shows where the prediction puts the model);
3. image: both images smoothed at scales tied to the limbs' width in pixels, coarse to fine;
4. solve: at each scale, iterate: move the points by the current estimate, sample frame t+1
   there (the brightness difference e, 5.2), build the rows G J at the moved points, weight
   them (equalised and robust), solve the regularised normal equations for a step (within
   the joint ranges with ``ranges = "bound"``); stop when the sum of squared differences stops
   decreasing (5.3); solved again where the residual jumps (proximal links first) or rises
   (the distal links predicted to stop);
5. integrate: ``mj_integratePos`` by the estimate, joint ranges respected.

The points keep their place on their bodies while moving, so the Jacobians are re-evaluated at
the moved pose: the iteration is Gauss-Newton on the brightness difference.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable

import cv2
import mujoco
import numpy as np

from .body import SIDES, far_side
from .camera import Camera
from .clutter import near_moving_background
from .images import bilinear, smoothed_stack
from .jacobian import brightness_rows, group_rows, point_jacobians
from .maps import RaycastMaps, near_occluder, projected_areas, surface_normals
from .model import BodyModel
from .options import FEW_PARAMS, FINE_SIGMA, FINE_SIGMA_FEW, STAGES, FrameLog, TrackOptions
from .params import ParamSet
from .priors import PosePriors, wrap_angle
from .problem import Estimate, Level, Problem, Samples, photometric_residual, surface_samples
from .search import LimbSearch
from .silhouette import KEYPOINT_SCALE, PersonRows
from .solve import (
    bounded_step,
    condition_number,
    equalising_weights,
    huber_weights,
    robust_scale,
    solve_step,
)

#: Trunk anchors are judged by their foreshortening once the root has turned by more than this
#: about the vertical since the start frame, rad: a body that only bends (a squat, a jump)
#: keeps them, and they hold it against a cluttered background.
ANCHOR_TURN = 0.35
#: ... and those seen more obliquely than this (the cosine of the angle between the surface
#: normal and the way to the camera) are left out: their print is squeezed to a smear.
FACING_MIN = 0.3
#: Frame t+1's view of the sample points is checked at the predicted pose (see
#: TrackOptions.visible_next), and a set of points keeps those it shows only where they are at
#: least this share of the set: fewer, and the prediction is likely off.
NEXT_SEEN = 0.5
#: Sample and anchor points near moving background are left out only where at least this share
#: of their set is left (see Tracker._clear_of_moving_background).
MOVING_KEEP = 0.5
#: A distal link is searched for (Tracker._seed: the first frame, or a solve after a jump in
#: the residual) only where its body has at least this many rows.
SEED_MIN_ROWS = 10
#: The predicted shift of the points (Tracker._clear_of_moving_background) is taken from every
#: SHIFT_EVERY-th sample point.
SHIFT_EVERY = 8
#: A new anchor reference (see TrackOptions.reanchor) once the heading has held within
#: REANCHOR_HOLD[1] rad for REANCHOR_HOLD[0] s.
REANCHOR_HOLD = (1 / 3, math.radians(3.0))
#: Where at most FEW_PARAMS parameters are estimated, a residual SUDDEN_JUMP[0] times its
#: running level that rose SUDDEN_JUMP[1] times since the last frame tracked "ok" is solved
#: again proximal-first too, as a jump (TrackOptions.jump) is, and the re-solve is taken only
#: where the start frame's print shows no worse: a knee that turns from bending to
#: straightening at 10 degrees a frame can leave the capture range the wrong way with the
#: residual up by half only (the corner walk at 320x240, seed 1: bent 50-95 degrees from
#: there on, 169 frames past 10 degrees -> none; the paper's profiles' 32 runs of the
#: procedural bench 204.6 -> 189.9 mm, the corner at 640x480, seed 2, 1.8 -> 2.8 degrees).
#: Not with `full`: there the re-solve's search set a hidden leg astray (the stairs at
#: 320x240, seed 3: 7.0 -> 58.0 mm).
SUDDEN_JUMP = (1.5, 1.3)
#: A re-solve from a stop (TrackOptions.stop_rise) is taken where its robust mean squared
#: difference is below this fraction of the first solve's: most re-solves fit within a few
#: percent either way, and taking those made the stairs' far knee go astray (320x240, seed 2).
STOP_GAIN = 0.92
#: A step that pushes a joint past its range degrades the frame, unless the joint's body is
#: hidden by more than this (see TrackOptions.range_slack).
PUSH_HIDDEN = 0.5
#: The feet may go this far (m) through the floor before the floor prior holds them: a
#: softness, as retargeted and real feet sink a little.
FLOOR_SLACK = 0.01
#: ... and then as a prior of this sigma, m (its lambda is TrackOptions.floor).
FLOOR_SIGMA = 0.01
#: The contact prior (TrackOptions.contact) holds the lowest foot point on the floor with this
#: sigma, m, ...
CONTACT_SIGMA = 0.01
#: ... its weight times exp(-(h / CONTACT_FADE)^2) for that point h m above the floor: a
#: runner's or a jumper's flight lets go.
CONTACT_FADE = 0.02
#: Name prefixes of the limbs' bodies.
LIMB_SIDES = ("left_", "right_")


@dataclasses.dataclass
class _Rows:
    """Stage 3's output: every row's sample and its template at each scale."""

    samples: Samples  # frame t's samples, then the anchors, outline, contour, keypoint rows
    templates: list  # (N,) brightness where each row comes from, per scale
    stacks1: list  # frame t+1 smoothed (with gradients), per scale
    stacks_sil: list  # frame t+1's signed distance to the person, smoothed, per scale (or None)
    sigmas: list  # the scales' smoothing, pixels, coarse to fine
    on_person: np.ndarray  # (N,) weight for rows off the person's pixels (1 elsewhere)


class Tracker(LimbSearch, PersonRows):
    """Estimates parameter velocities frame to frame.

    Parameters
    ----------
    model : BodyModel
    params : ParamSet
    options : TrackOptions
    warn : callable, optional
        Receives warning messages (one line each); by default they are dropped.
    fps : float
        Frames per second (sets the range of gait periods the symmetry prior looks for).
    masks : callable, optional
        Frame index to the person's pixels (H, W) bool (a fixed camera's foreground): then the
        model's outline is drawn to the person's (the silhouette rows) and brightness rows off
        the person count less.
    keypoints : callable, optional
        Frame index to 2-D keypoints at the model's sites (S, 3): u, v in pixels and a
        confidence 0 to 1, NaN rows where there is none (a detector's, see
        :meth:`Sequence.keypoints`): then each site is drawn to its keypoint (the keypoint
        rows, weight ``options.keypoints``).
    """

    def __init__(
        self,
        model: BodyModel,
        params: ParamSet,
        *,
        options: TrackOptions | None = None,
        warn: Callable[[str], None] | None = None,
        fps: float = 30.0,
        masks: Callable[[int], np.ndarray] | None = None,
        keypoints: Callable[[int], np.ndarray] | None = None,
    ):
        self.model = model
        self.fps = fps
        self.masks = masks
        self.keypoints = keypoints
        self.params = params
        self.options = options or TrackOptions()
        self.warn = warn or (lambda msg: None)
        o = self.options
        self._rays = RaycastMaps(model)  # also for the silhouette refinement, at any maps
        if o.maps == "raycast":
            self._maps = self._rays
        elif o.maps == "render":
            self._maps = None  # made on first use, at the image size
        else:
            raise ValueError(f"maps must be 'raycast' or 'render', not {o.maps!r}")
        self._data_t = mujoco.MjData(model.model)
        self._data_w = mujoco.MjData(model.model)
        self._data_n = mujoco.MjData(model.model)
        self._last_maps = None
        self.sigma = np.where(params.angular, o.sigma_rot, o.sigma_trans)
        self._radius = self._limb_radius()
        # Few parameters, each well seen (the paper's profiles): a sharper finest scale, and
        # sudden jumps solved again (SUDDEN_JUMP).
        self._few = len(params) <= FEW_PARAMS
        self.fine_sigma = o.fine_sigma
        if self.fine_sigma is None:
            self.fine_sigma = FINE_SIGMA_FEW if self._few else FINE_SIGMA
        m = model.model
        self.priors = PosePriors(model, params, o, fps)
        pelvis = int(model.body_ids[0])
        self._param_body = np.array(
            [int(m.dof_bodyid[dof]) if dof >= 0 else pelvis for dof in params._dofs], int
        )
        # The parameters that are limited joints (BodyModel.limits): their indices, qpos
        # addresses and ranges, the bounds of a bounded step.
        jnt, adr, lo, hi = model.limits
        at = {int(m.jnt_dofadr[j]): n for n, j in enumerate(jnt)}
        which = [(i, at[dof]) for i, dof in enumerate(params._dofs) if dof in at]
        self._limited = np.array([i for i, _ in which], int)
        rows = [n for _, n in which]
        self._limited_adr, self._limited_lo, self._limited_hi = adr[rows], lo[rows], hi[rows]
        # The links re-acquired when they come back into view: knees and elbows (a foot shows
        # too few points to judge by).
        self._reacquirable = np.array([n.endswith(("knee", "elbow")) for n in params.names])
        # The legs searched for when they slip off the person: (hip flexion, knee) parameters.
        names = list(params.names)
        self._limb_pairs = [
            (names.index(f"{side}_hip_flex"), names.index(f"{side}_knee"))
            for side in SIDES
            if f"{side}_hip_flex" in names and f"{side}_knee" in names
        ]
        # Each body and the bodies below it (a link moves them all).
        self._subtree = [
            [c for c in range(m.nbody) if self._below(m, c, b)] for b in range(m.nbody)
        ]
        self._stack_cache: dict = {}
        self._feet = [i for i, n in enumerate(model.site_names) if n.endswith(("_heel", "_toe"))]
        # The far foot's sites, where its ankle is estimated (a walker's floor: _floor_rows).
        far = far_side(params.side)
        self._far_feet = (
            [i for i in self._feet if model.site_names[i].startswith(f"{far}_")]
            if f"{far}_ankle" in params.names
            else []
        )
        # Both feet's sites where both ankles are estimated (the contact prior, _contact_row):
        # the lowest point of a foot whose pose is not estimated is a guess.
        ankles = {f"{side}_ankle" for side in SIDES}
        self._contact_feet = self._feet if ankles <= set(params.names) else []
        # The sites as samples (kind 4: keypoint rows), and the sites of each limb below its
        # shoulder or hip on the left and the right, paired (the keypoint rows' left-right
        # test; in a side view a shoulder's or a hip's place in the image says more of the
        # trunk's twist than of its side, and the two nearly coincide).
        nsite = m.nsite
        self._site_samples = Samples(np.zeros((nsite, 2)), m.site_bodyid.astype(int).copy(),
                                      m.site_pos.copy(), 4_000_000 + m.site_bodyid.astype(int),
                                      np.zeros(nsite), np.full(nsite, 4, np.int8),
                                      np.zeros((nsite, 4)))  # fmt: skip
        sites = list(model.site_names)
        self._limb_sites = []
        for parts in (("elbow", "wrist"), ("knee", "ankle", "heel", "toe")):
            pair = [[sites.index(f"{side}_{p}") for p in parts if f"{side}_{p}" in sites]
                    for side in ("left", "right")]  # fmt: skip
            if pair[0] and len(pair[0]) == len(pair[1]):
                self._limb_sites.append((np.array(pair[0]), np.array(pair[1])))
        self._floor_z: float | None = None
        # (qpos address, step) of the silhouette refinement's coordinates: the tracked hinges
        # and the root's position.
        self._refine_coords = [
            (int(m.jnt_qposadr[model.joint_id(n)]), math.radians(3.0) if a else 0.01)
            for n, a in zip(params.names, params.angular, strict=True)
            if n in model.joint_names and n not in ("root_y",) and not n.endswith("_twist")
        ]
        # ... and the geoms each moves (its joint's body and those below it).
        self._refine_geoms = [
            np.flatnonzero(model.body_geom_mask & np.isin(
                m.geom_bodyid, self._subtree[m.jnt_bodyid[np.flatnonzero(m.jnt_qposadr == a)[0]]]))
            for a, _ in self._refine_coords
        ]  # fmt: skip
        self._yaw_qadr = int(m.jnt_qposadr[model.joint_id("root_yaw")])
        self._whole_body = set(model.joint_names) <= set(params.names)  # (see reanchor)
        # The limbs (by the model's <side>_<segment> names): the parts a limb in front of them
        # can drag (see TrackOptions.occlusion_margin).
        self._limbs = [b for b, n in enumerate(model.body_names) if n.startswith(LIMB_SIDES)]
        self._is_trunk = np.ones(m.nbody, bool)
        self._is_trunk[[0, *self._limbs]] = False
        self.begin()
        self._warned_cond = False

    @staticmethod
    def _below(m: mujoco.MjModel, body: int, top: int) -> bool:
        """Whether ``body`` is ``top`` or lies below it in the kinematic tree."""
        while body > 0 and body != top:
            body = int(m.body_parentid[body])
        return body == top

    def begin(self, image=None, q=None, camera=None, *, gait=None) -> None:
        """Start a run: forget the last run's history; remember the start frame's appearance.

        ``gait`` is (period, frames; a first pass's poses of this run (n, nq)) when the run is
        tracked again with its gait period known (see TrackOptions.rewind).
        """
        self._ref = None
        self.ref_frame = (None, np.zeros(self.model.nq))  # see set_reference
        self.gait = gait
        self.mirror: tuple[str, float | None] = ("off", None)  # the last frame's mirror mode
        self._was_hidden = np.zeros(self.model.model.nbody, bool)  # see search.REAPPEAR
        self._residual_level: list[float] = []
        self._history: list[np.ndarray] = []
        self.lost = False
        self._low_support = 0  # frames in a row with too little support
        self._floor_z = None
        self._legs_off = 0  # legs off the person in the last frame (see _find_limbs)
        self._leg_wait = np.zeros(len(self._limb_pairs), int)  # frames to a leg's next search
        self._leg_off = np.zeros(len(self._limb_pairs), bool)  # at its last search
        self._leg_fails = np.zeros(len(self._limb_pairs), int)  # vain searches in a row
        if image is not None:
            self._history.append(q.copy())
            self.set_reference(image, q, camera)

    def state(self) -> dict:
        """What a run has learnt so far (levels, history, lost), to checkpoint and resume."""
        return {
            "residual_level": np.array(self._residual_level, float),
            "history": np.array(self._history, float).reshape(len(self._history), self.model.nq),
            "lost": np.bool_(self.lost),
            "low_support": np.int64(self._low_support),
            "warned_cond": np.bool_(self._warned_cond),
            "was_hidden": self._was_hidden.copy(),
            "leg_wait": self._leg_wait.copy(),
            "leg_off": self._leg_off.copy(),
            "leg_fails": self._leg_fails.copy(),
            "ref_frame": np.int64(-1 if self.ref_frame[0] is None else self.ref_frame[0]),
            "ref_pose": self.ref_frame[1],
            "gait_period": np.float64(0.0 if self.gait is None else self.gait[0]),
            "gait_poses": np.zeros((0, self.model.nq)) if self.gait is None else self.gait[1],
        }

    def restore(self, state: dict) -> None:
        """Continue a run from :meth:`state` (after :meth:`begin` with the run's start frame)."""
        self._residual_level = [float(x) for x in state["residual_level"]]
        self._history = [np.array(q) for q in state["history"]]
        self.lost = bool(state["lost"])
        self._low_support = int(state["low_support"])
        self._warned_cond = bool(state["warned_cond"])
        self._was_hidden = np.array(state.get("was_hidden", self._was_hidden), bool)
        self._leg_wait = np.array(state.get("leg_wait", self._leg_wait), int)
        self._leg_off = np.array(state.get("leg_off", self._leg_off), bool)
        self._leg_fails = np.array(state.get("leg_fails", self._leg_fails), int)
        period = float(state.get("gait_period", 0.0))  # (0: none)
        self.gait = (period, np.array(state["gait_poses"])) if period > 0 else None
        self._floor_z = None

    def _initial_translation(self, d, samples, images, cameras, basis) -> np.ndarray:
        """Root translation velocity (as parameters) that moves the body by its image shift."""
        k = len(self.params)
        trans = np.flatnonzero(~self.params.angular)
        cam0, cam1 = cameras
        if trans.size == 0 or len(samples) < 20:
            return np.zeros(k)
        frame_rows = samples.kind == 0
        uv = samples.uv[frame_rows]
        pad = 24
        u0, v0 = np.maximum(uv.min(axis=0).astype(int) - pad, 0)
        u1 = min(int(uv[:, 0].max()) + pad + 1, cam0.width)
        v1 = min(int(uv[:, 1].max()) + pad + 1, cam0.height)
        if u1 - u0 < 16 or v1 - v0 < 16:
            return np.zeros(k)
        a = np.ascontiguousarray(images[0][v0:v1, u0:u1], np.float32)
        b = np.ascontiguousarray(images[1][v0:v1, u0:u1], np.float32)
        mask = np.zeros_like(a)
        mask[(uv[:, 1] - v0).astype(int), (uv[:, 0] - u0).astype(int)] = 1.0
        mask = cv2.GaussianBlur(mask, (0, 0), 4.0)
        mask /= mask.max() or 1.0
        (dx, dy), response = cv2.phaseCorrelate((a - a.mean()) * mask, (b - b.mean()) * mask)
        if response < 0.05 or not (np.isfinite(dx) and np.isfinite(dy)):
            return np.zeros(k)
        # The body's centre, where the shift is measured; the cameras may move too.
        pelvis = self.model.body_ids[0]
        point = d.xpos[pelvis][None]
        from .jacobian import projection_jacobian

        P = basis[:, trans]
        jac = point_jacobians(self.model.model, d, np.array([pelvis]), point, P)
        J = projection_jacobian(cam1, point, jac)[0]  # (2, n_trans)
        wanted = np.array([dx, dy]) - (cam1.project(point)[0] - cam0.project(point)[0])
        v = np.linalg.lstsq(J, wanted, rcond=None)[0]
        out = np.zeros(k)
        out[trans] = v
        return out

    def _support(self, p: Problem, cur: Estimate) -> float:
        """How well the image supports the model here (see FrameLog.support).

        The anchor rows hold the start frame's surface pattern: where the model covers the
        person, the image there correlates with it (normalised cross-correlation per part, the
        parts weighted by their rows); where the person has gone, or the model has slipped
        off them, it does not. Without anchors the support is taken as full.
        """
        lv = p.levels[-1]
        rows = lv.anchor & cur.valid
        if not rows.any():
            return 1.0
        template = lv.template[rows]
        value = cur.value[rows]
        groups = lv.samples.groups[rows]
        _, g = np.unique(groups, return_inverse=True)
        n = np.bincount(g).astype(float)
        ct = template - (np.bincount(g, template) / n)[g]
        cv = value - (np.bincount(g, value) / n)[g]
        denom = np.sqrt(np.bincount(g, ct * ct) * np.bincount(g, cv * cv)) + 1e-9
        ncc = np.bincount(g, ct * cv) / denom
        seen = float(np.mean(cur.valid[lv.anchor]))
        return float(np.sum(np.clip(ncc, 0, 1) * n) / n.sum()) * seen

    def _status(self, residual, level, support, pushed, q_next, legs_off=False) -> str:
        """ok, degraded or lost, from the residual against its running level, the support,
        whether the step pushed a joint past its range by more than ``range_slack`` (a
        straight knee resting at its limit is no sign of trouble, nor is a hidden part's joint
        pushed past it) and whether a leg is off
        the person where the search found it nowhere (``legs_off``, see
        :meth:`_find_limbs`); once lost, a run stays lost. (The condition number of the image
        rows alone is logged and warned about, not counted: the priors hold what it leaves
        open.)"""
        o = self.options
        if self.lost or not math.isfinite(residual) or not np.all(np.isfinite(q_next)):
            self.lost = True
            return "lost"
        if support < o.lost_support:
            self._low_support += 1
            if self._low_support >= o.lost_frames:
                self.lost = True
                return "lost"
            return "degraded"
        self._low_support = 0
        jumped = level is not None and residual > o.jump * level
        if jumped or support < o.degraded_support or pushed:
            return "degraded"
        # Only frames that are fine feed the running levels (a leg off the person leaves the
        # residual of the rest as it is).
        self._residual_level.append(residual)
        return "degraded" if legs_off else "ok"

    def _jumped(self, residual: float, level: float | None) -> bool:
        """Whether this frame's ``residual`` is a jump against its running ``level`` (None: no
        level yet): ``jump`` times it, or (with few parameters) SUDDEN_JUMP[0] times it and
        SUDDEN_JUMP[1] times the last frame tracked "ok"."""
        if level is None:
            return False
        if residual > self.options.jump * level:
            return True
        return (
            self._few
            and residual > SUDDEN_JUMP[0] * level
            and residual > SUDDEN_JUMP[1] * self._residual_level[-1]
        )

    def _stopping(self, residual: float, level: float | None, prediction) -> bool:
        """Whether to solve this frame again from a stop (see TrackOptions.stop_rise): its
        ``residual`` has risen to ``stop_rise`` times its running ``level``, there is a
        prediction (not the first frame), and more than the paper's few parameters."""
        rise = self.options.stop_rise
        return (
            rise > 0 and not self._few and prediction is not None and level is not None
            and residual > rise * level
        )  # fmt: skip

    def _solve_from_stop(self, p: Problem, hidden: np.ndarray) -> tuple[Estimate, int]:
        """Solve again with the distal links the camera sees (``hidden`` (k,) under a half)
        predicted, and held by the prior, at rest instead of at the last frame's velocity."""
        still = self.params.distal & (hidden < 0.5)
        p = dataclasses.replace(p, r=np.where(still, 0.0, p.r),
                                r_prior=np.where(still, 0.0, p.r_prior))  # fmt: skip
        return self._solve(p, False, hidden)

    def _hidden(self, maps, data: mujoco.MjData, camera: Camera) -> np.ndarray:
        """(nbody,) how hidden each body is in frame t: 1 - its pixels / its unhidden area."""
        counts = np.bincount(maps.body[maps.body >= 0].ravel(), minlength=self.model.model.nbody)
        counts = counts * maps.stride**2
        area = projected_areas(self.model, data, camera)
        return np.clip(1.0 - counts / np.maximum(area, 1.0), 0.0, 1.0)

    def found_gait(self) -> tuple[float, np.ndarray] | None:
        """(period, frames; this run's poses so far (n, nq)) when the last frame is the first
        to show the gait period in a first pass (see TrackOptions.rewind), else None."""
        if self.gait is not None or self.mirror[0] != "half-period":
            return None
        return self.mirror[1], np.array(self._history)

    def _floor_rows(self, d: mujoco.MjData, basis: np.ndarray):
        """The feet's heights above the floor's lowest allowed level (f,), m, and their
        Jacobians (f, k) in frame t; none without feet or a floor prior.

        The prior holds both feet of a body that stays in place, and of any body where the
        person's pixels are known (silhouette rows): these tie the legs to the person, so
        feet through the floor are the whole body slipping along the camera's rays (the
        shared real run sank 19 cm, 33 cm farther away). A walker tracked from brightness
        alone has it on the far foot only, where the far leg is estimated (see
        TrackOptions.floor).
        The lowest allowed level is the floor less FLOOR_SLACK (see :meth:`_lowest_level`).
        """
        if self.options.floor <= 0 or not self._history:
            return np.zeros(0), None  # (the start pose, first in the history, places the floor)
        whole = self._silhouettes or self.priors.stays_in_place(self._history)
        feet = self._feet if whole else self._far_feet
        if not feet:
            return np.zeros(0), None
        return d.site_xpos[feet, 2] - self._lowest_level(), self._height_rows(d, feet, basis)

    def _height_rows(self, d: mujoco.MjData, sites, basis: np.ndarray) -> np.ndarray:
        """The Jacobians (n, k) of the heights of ``sites`` (n,) in frame t."""
        m = self.model.model
        jac = np.empty((3, m.nv))
        rows = []
        for i in sites:
            mujoco.mj_jacSite(m, d, jac, None, i)
            rows.append(jac[2] @ basis)
        return np.array(rows)

    def _lowest_level(self) -> float:
        """The floor's height, m, less FLOOR_SLACK. The floor is the plane z = 0 (where
        ``mjtrack synth`` and ``mjtrack init`` put it), or the start pose's lowest foot point
        where that is lower (a hand-written settings file with its floor elsewhere)."""
        if self._floor_z is None:
            d0 = self.model.kinematics(self._history[0], self._data_w)
            self._floor_z = min(0.0, float(d0.site_xpos[self._feet, 2].min())) - FLOOR_SLACK
        return self._floor_z

    def _contact_row(self, d: mujoco.MjData, basis: np.ndarray):
        """The contact prior in frame t: the lowest foot point's height above the floor (m),
        its Jacobian (k,) and its weight, faded with that height (CONTACT_FADE); None where
        there is none (see TrackOptions.contact), or where an ankle is not estimated."""
        o = self.options
        feet = self._contact_feet
        if o.contact <= 0 or not feet or not self._history or self._silhouettes:
            return None
        z = d.site_xpos[feet, 2] - (self._lowest_level() + FLOOR_SLACK)
        i = int(np.argmin(z))
        h = float(z[i])
        fade = math.exp(-((max(h, 0.0) / CONTACT_FADE) ** 2))
        return h, self._height_rows(d, [feet[i]], basis)[0], (o.contact / CONTACT_SIGMA) ** 2 * fade

    def _limb_radius(self) -> float:
        """Median capsule radius of the tracked bodies' geoms, m (for the smoothing scale)."""
        m = self.model.model
        mask = np.isin(m.geom_bodyid, self.params.bodies) & self.model.body_geom_mask
        radii = [
            m.geom_size[g, 0]
            for g in np.flatnonzero(mask)
            if int(m.geom_type[g])
            in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
        ]
        return float(np.median(radii)) if radii else 0.05

    # ------------------------------------------------------------------ stage 2: maps
    def _maps_at(self, data: mujoco.MjData, camera: Camera):
        """Region and depth maps of the model posed in ``data``; the last ones are kept (the
        support of a frame needs the maps that the next step starts from)."""
        key = (data.qpos.tobytes(), camera.position.tobytes(), camera.rotation.tobytes(),
               camera.width, camera.focal)  # fmt: skip
        if self._last_maps is not None and self._last_maps[0] == key:
            return self._last_maps[1]
        maps = self._render_maps(data, camera)
        self._last_maps = (key, maps)
        return maps

    def _render_maps(self, data: mujoco.MjData, camera: Camera):
        if self._maps is None:
            from .maps import RenderMaps

            self._maps = RenderMaps(self.model, camera.width, camera.height)
        if isinstance(self._maps, RaycastMaps):
            return self._maps(data, camera, self._map_stride(camera))
        return self._maps(data, camera)

    def _map_stride(self, camera: Camera) -> int:
        """Ray-cast maps have a ray through every n-th pixel, n growing with the image scale:
        a person covers about the same number of grid points at any resolution."""
        return self.options.map_stride or max(1, round(camera.focal / 300.0))

    def _seen_at(self, data: mujoco.MjData, camera: Camera, uv: np.ndarray):
        """``self._render_maps(data, camera).lookup(uv)``; ray-cast maps cast only the rays
        that the pixels ``uv`` (N, 2) look up."""
        if isinstance(self._maps, RaycastMaps):
            return self._maps.lookup(data, camera, uv, self._map_stride(camera))
        return self._render_maps(data, camera).lookup(uv)

    def _some(self, i: np.ndarray, j: np.ndarray, n: int | None, rng_key) -> tuple:
        """At most ``n`` of the grid points (i, j), drawn at random (seeded by ``rng_key``)."""
        if n is not None and len(i) > n:
            rng = np.random.default_rng([self.options.seed, *rng_key])
            keep = np.sort(rng.choice(len(i), n, replace=False))
            i, j = i[keep], j[keep]
        return i, j

    def _pick(self, maps, data: mujoco.MjData, camera: Camera, n: int | None, rng_key) -> Samples:
        """Up to ``n`` interior pixels of the tracked bodies, with their points on the bodies."""
        body = maps.body
        if min(body.shape) < 3:  # the model is out of view
            body = np.full((3, 3), -1, np.int16)
        inside = np.isin(body, self.params.bodies)
        # Interior pixels only: a pixel whose 4-neighbours show the same body.
        interior = inside.copy()
        interior[1:, :] &= body[1:, :] == body[:-1, :]
        interior[:-1, :] &= body[:-1, :] == body[1:, :]
        interior[:, 1:] &= body[:, 1:] == body[:, :-1]
        interior[:, :-1] &= body[:, :-1] == body[:, 1:]
        interior[[0, -1], :] = False
        interior[:, [0, -1]] = False
        if self.options.occlusion_margin > 0 and body is maps.body:
            # Limb pixels next to a part in front of them mix with it as soon as the model is
            # a little off; left out, a limb behind another is not dragged along with it.
            edge = near_occluder(maps, self.options.occlusion_margin)
            interior &= ~(edge & np.isin(body, self._limbs))
        i, j = self._some(*np.nonzero(interior), n, rng_key)
        return surface_samples(maps, data, camera, i, j, body[i, j].astype(int), kind=0)

    def set_reference(self, image: np.ndarray, q: np.ndarray, camera: Camera, *,
                      frame: int | None = None) -> None:  # fmt: skip
        """Remember the start frame's appearance of the body surface (the anchor); after a
        turn, a later frame's (``frame``, see :meth:`_settled_after_turn`).

        Each frame then also compares the next image with the start frame's brightness of the
        surface points it sees, which ties the model back to the image in absolute terms so that
        frame-to-frame errors do not accumulate (the drift of the paper's Section 7). Once the
        body has turned, a point on the trunk counts only while the camera sees it about as
        obliquely as it did then (see :meth:`_visible_anchors`).
        """
        self.ref_frame = (frame, q.copy())  # (None: the run's start frame)
        if self.options.anchor <= 0:
            self._ref = None
            return
        d = self.model.kinematics(q, mujoco.MjData(self.model.model))
        ref = self._pick(self._maps_at(d, camera), d, camera, None, (0,))
        ref.kind[:] = 1
        ref.groups = ref.bodies + 1_000_000  # anchor rows are equalised apart from frame rows
        self._ref = ref
        # Each point's surface normal in its body frame, and how obliquely the camera saw it.
        world, xmat = ref.posed(d)
        normal = surface_normals(self.model, d, camera, world)
        self._ref_normal = np.einsum("nji,nj->ni", xmat, np.nan_to_num(normal))
        self._ref_facing = _facing(world, normal, camera)
        self._ref_image = image
        for ck in [k for k in self._stack_cache if k[0] == "ref"]:
            del self._stack_cache[ck]

    def _settled_after_turn(self, q_next: np.ndarray) -> bool:
        """Whether the body has turned about the vertical by more than ``reanchor`` since the
        anchor's reference frame and has held its heading since (within REANCHOR_HOLD): its
        print of the start frame is then seen from another side, and frame t+1 becomes the
        reference."""
        o = self.options
        k = int(round(REANCHOR_HOLD[0] * self.fps))
        if o.reanchor <= 0 or not self._whole_body or len(self._history) <= k:
            return False
        if self._turn_since_reference(q_next) <= o.reanchor:
            return False
        yaw = np.unwrap([h[self._yaw_qadr] for h in self._history[-k:]])
        return float(np.ptp(yaw)) < REANCHOR_HOLD[1]

    def _turned(self, data: mujoco.MjData) -> bool:
        """The root has turned about the vertical by more than ANCHOR_TURN since the anchor's
        reference frame."""
        if not self._history:
            return False
        return self._turned_away(data.qpos)

    def _turned_away(self, q: np.ndarray) -> bool:
        """Pose ``q``'s root has turned about the vertical by more than ANCHOR_TURN since the
        anchor's reference frame."""
        return self._turn_since_reference(q) > ANCHOR_TURN

    def _turn_since_reference(self, q: np.ndarray) -> float:
        """How far (rad, 0 to pi) pose ``q``'s root has turned about the vertical since the
        anchor's reference frame."""
        turn = float(q[self._yaw_qadr] - self.ref_frame[1][self._yaw_qadr])
        return abs(wrap_angle(turn))

    def _seen_points(self, bodies: np.ndarray, world: np.ndarray, camera: Camera, lookup):
        """The pixels (..., N, 2) and camera depths (..., N), m, of points on ``bodies`` (N,)
        at ``world`` (..., N, 3), m, and whether the camera sees each (..., N) bool: the maps
        there (``lookup``: pixels to body ids and depths) show its body within
        ``anchor_depth_tol`` of its depth."""
        pc = camera.to_camera(world.reshape(-1, 3))
        uv = camera.image_of(pc).reshape(*world.shape[:-1], 2)
        z = pc[:, 2].reshape(world.shape[:-1])
        seen_body, seen_depth = lookup(uv)
        ok = seen_body == bodies
        ok &= np.abs(seen_depth - z) < self.options.anchor_depth_tol
        return uv, z, ok

    def _seen_at_pose(self, points: Samples, q: np.ndarray, camera: Camera):
        """The pixels (N, 2) of ``points`` with the model at pose ``q``, and whether the camera
        sees each there (N,) bool: rays cast through their pixels (see :meth:`_seen_points`)."""
        uv, ok = self._seen_at_poses(points, q[None], camera)
        return uv[0], ok[0]

    def _seen_at_poses(self, points: Samples, qs: np.ndarray, camera: Camera):
        """:meth:`_seen_at_pose` at each pose of ``qs`` (C, nq): pixels (C, N, 2) and seen
        (C, N) bool. With ray-cast maps and several poses, the points of all poses are
        placed, projected and looked up at once (see :meth:`RaycastMaps.lookup_poses`)."""
        if len(qs) == 1 or not isinstance(self._maps, RaycastMaps):  # a pose at a time
            seen = []
            for q in qs:
                d = self.model.kinematics(q, self._data_w)
                lookup = functools.partial(self._seen_at, d, camera)
                seen.append(self._seen_points(points.bodies, points.posed(d)[0], camera, lookup))
            return np.stack([s[0] for s in seen]), np.stack([s[2] for s in seen])
        world = np.stack([points.posed(self.model.kinematics(q, self._data_w))[0] for q in qs])
        stride = self._map_stride(camera)
        uv, _, ok = self._seen_points(points.bodies, world, camera,
                                      lambda uv: self._maps.lookup_poses(qs, camera, uv, stride))  # fmt: skip
        return uv, ok

    def _seen_next(self, samples: Samples, anchors: Samples | None, q_pred: np.ndarray,
                   camera: Camera) -> tuple[Samples, Samples | None]:  # fmt: skip
        """The sample and anchor points (frame t's) that frame t+1 shows where the model has
        them at the predicted pose ``q_pred`` (see TrackOptions.visible_next): a point that
        another part hides there, or that has turned away, has no brightness of its own to
        match in frame t+1. Where fewer than NEXT_SEEN of a set would be left (a prediction
        far off), the set is kept whole."""
        both = samples if anchors is None else Samples.join(samples, anchors)
        return _keep(samples, anchors, self._seen_at_pose(both, q_pred, camera)[1], NEXT_SEEN)

    def _visible_anchors(self, maps, data: mujoco.MjData, camera: Camera, frame: int):
        """The anchor points that frame t shows (not hidden, not turned away)."""
        ref = self._ref
        world, xmat = ref.posed(data)
        uv, z, ok = self._seen_points(ref.bodies, world, camera, maps.lookup)
        ok &= np.isfinite(uv).all(axis=1)
        ok &= (uv[:, 0] >= 0) & (uv[:, 0] <= camera.width - 1)
        ok &= (uv[:, 1] >= 0) & (uv[:, 1] <= camera.height - 1)
        # On the trunk, seen about as obliquely as in the start frame: a face of the trunk
        # turned toward or away from the camera since shows its print stretched or squeezed
        # (and differently lit), and pulls against the turn (the corner walk's lagged by 7
        # degrees). The limbs keep theirs: a limb's obliquity comes from its estimated pose, so
        # a misplaced limb would lose the very anchors that bring it back.
        if self.options.anchor_squeeze > 0 and self._turned(data):
            normal = np.einsum("nij,nj->ni", xmat, self._ref_normal)
            facing = _facing(world, normal, camera)
            ratio = np.maximum(facing, 1e-6) / np.maximum(self._ref_facing, 1e-6)
            turned = (facing <= FACING_MIN) | (
                np.abs(np.log(ratio)) >= np.log1p(self.options.anchor_squeeze)
            )
            ok &= ~(turned & self._is_trunk[ref.bodies])
        idx = np.flatnonzero(ok)
        n = self.options.anchor_samples
        if len(idx) > n:
            rng = np.random.default_rng([self.options.seed, frame, 1])
            idx = np.sort(rng.choice(idx, n, replace=False))
        out = ref.subset(idx)
        out.depth = z[idx]
        return out

    # ------------------------------------------------------------------ stage 3: image
    def _sigmas(self, camera: Camera, depth: float) -> list[float]:
        o = self.options
        width_px = camera.focal * 2 * self._radius / max(depth, 1e-3)
        coarse = max(o.coarse_fraction * width_px, self.fine_sigma)
        if o.levels <= 1:
            return [self.fine_sigma]
        ratio = (self.fine_sigma / coarse) ** (1 / (o.levels - 1))
        sig = [coarse * ratio**i for i in range(o.levels)]
        # Quantise so consecutive frames share smoothed images.
        return [round(s * 4) / 4 for s in sig]

    def _stack(self, key, gray: np.ndarray, sigma: float) -> np.ndarray:
        ck = (key, sigma)
        if ck not in self._stack_cache:
            self._stack_cache[ck] = smoothed_stack(gray, sigma)
        return self._stack_cache[ck]

    def _retire_frames(self, keep: set) -> None:
        keep = keep | {"ref"} | {("sil", k) for k in keep} | {("field", k) for k in keep}
        for ck in [k for k in self._stack_cache if k[0] not in keep]:
            del self._stack_cache[ck]

    # ------------------------------------------------------------------ stage 4: solve
    def _moved(self, q_t: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Pose q_t moved by parameter velocity ``vel`` (``mj_integratePos``; not clipped)."""
        q = q_t.copy()
        mujoco.mj_integratePos(self.model.model, q, self.params.step(self.model, q_t, vel), 1.0)
        return q

    def _warp(self, q_t: np.ndarray, vel: np.ndarray, samples: Samples, groups=None):
        """Pose q_t moved by parameter velocity ``vel``; world points of the samples there
        (``groups``: :func:`jacobian.group_rows` of their bodies, where known)."""
        d = self.model.kinematics(self._moved(q_t, vel), self._data_w)
        if groups is None:
            groups = group_rows(samples.bodies)
        return d, samples.world(d, groups)

    def _evaluate(self, p: Problem, level: int, vel: np.ndarray, scale: float | None = None):
        """Residuals at ``vel`` on scale ``level``: an Estimate with the robust objective."""
        lv = p.levels[level]
        d, points = self._warp(p.q_t, vel, lv.samples, lv.groups)
        uv1 = p.cam1.project(points)
        val, valid = bilinear(lv.stack1, uv1)
        if lv.stack_sil is not None and lv.outline.any():
            o_ = lv.outline
            val[o_], valid[o_] = bilinear(lv.stack_sil, uv1[o_])
        if lv.contour.any():  # the misfit along the tie's direction, in the outline's units
            c_, tg = lv.contour, lv.samples.target[lv.contour]
            gain = self.options.silhouette_gain
            val[c_, 0] = gain * np.sum((uv1[c_] - tg[:, :2]) * tg[:, 2:], axis=1)
            val[c_, 1:] = gain * tg[:, 2:]
            valid[c_] = np.all(np.isfinite(uv1[c_]), axis=1)
        rho = val[:, 0] - lv.template
        if lv.anchor.any():
            a = lv.anchor
            rho[a] = photometric_residual(val[a, 0], lv.template[a], lv.anchor_parts, valid[a])
        if scale is None:  # a robust scale for each kind of row (frame t, anchor)
            scale = np.empty(len(rho))
            for kind, rows in lv.kinds:
                scale[rows] = robust_scale(rho[rows & valid])
                if kind == 4:  # a detector's misses: a few pixels, so most rows fit "exactly"
                    scale[rows] = np.maximum(
                        scale[rows], KEYPOINT_SCALE * self.options.silhouette_gain
                    )
        c = self.options.huber * scale
        a = np.abs(rho)
        loss = np.where(a <= c, rho**2, 2 * c * a - c * c) if self.options.huber > 0 else rho**2
        wv = lv.eq_w * valid
        wsum = max(float(wv.sum()), 1e-12)
        mean_loss = float(np.sum(wv * loss) / wsum)
        fw = wv * ~lv.anchor * ~lv.outline * ~lv.contour
        frame_loss = float(np.sum(fw * loss) / max(float(fw.sum()), 1e-12))
        prior = p.prior(vel, gradient=False)[0]
        return Estimate(vel, mean_loss + prior, frame_loss, mean_loss, rho, val[:, 1:], valid,
                     val[:, 0], points, d, scale, wsum)  # fmt: skip

    def _solve_scale(self, p: Problem, level: int, vel: np.ndarray, free, *, scale=None,
                     iterations: int | None = None) -> tuple[Estimate, int]:  # fmt: skip
        """Iterate at one scale from ``vel`` while the robust objective keeps falling (5.3)."""
        o = self.options
        m = self.model.model
        cur = self._evaluate(p, level, vel, scale)
        iters = 0
        if iterations is None:
            iterations = o.iterations if o.iterate else 1
        tol = o.tolerance if level == len(p.levels) - 1 else o.coarse_tolerance
        for _ in range(iterations):
            lv = p.levels[level]
            w = lv.eq_w * huber_weights(cur.rho, cur.scale, o.huber) * cur.valid
            A = brightness_rows(m, cur.mjdata, lv.samples.bodies, cur.points, p.basis, p.cam1,
                                cur.grad, lv.groups)  # fmt: skip
            cur.rows, cur.weights = A, w
            _, H, g = p.prior(cur.vel)
            if p.vel_lo is not None:  # within the joints' ranges (ranges = "bound")
                lo, hi = p.vel_lo - cur.vel, p.vel_hi - cur.vel
                step, excess = bounded_step(A, cur.rho, w, H * cur.wsum, g * cur.wsum, lo, hi,
                                            free)  # fmt: skip
            else:
                step = solve_step(A, cur.rho, w, H * cur.wsum, g * cur.wsum, free)
                excess = None
            cur.excess = excess
            iters += 1
            new = self._evaluate(p, level, cur.vel + step, cur.scale)
            if new.objective >= cur.objective:
                break  # the step made it worse: keep the current estimate
            done = new.objective > cur.objective * (1 - tol)
            # The last system solved, for the condition number and the push on the ranges.
            new.rows, new.weights, new.excess = A, w, excess
            cur = new
            if done or np.max(np.abs(step) / self.sigma) < 1e-4:
                break
        return cur, iters

    def _seed(self, p: Problem, vel: np.ndarray, params: np.ndarray) -> np.ndarray:
        """Multi-start search over each distal link's velocity at the coarsest scale.

        The distal links move farther between frames than the texture's capture range when
        nothing predicts them (METHOD.md). For one link at a time, start a few coarse
        iterations (every parameter free, so the proximal ones can make up for the first
        pass) from each velocity on a grid, and keep the start that ends lowest; all starts are
        judged with one robust scale so that their objectives compare.
        """
        o = self.options
        scale = self._evaluate(p, 0, vel).scale
        n_it = 3 if o.iterate else 1

        def attempt(start):  # a few iterations with the prior centred on the start
            trial = dataclasses.replace(p, r=start, r_prior=start)
            return self._solve_scale(trial, 0, start, None, scale=scale, iterations=n_it)[0]

        best = attempt(vel)
        for i in params:
            step = (
                o.seed_step if self.params.angular[i] else o.seed_step * o.sigma_trans / o.sigma_rot
            )
            start = best.vel
            for kk in range(-o.seed_range, o.seed_range + 1):
                if kk == 0:
                    continue
                cand = start.copy()
                cand[i] += kk * step
                e = attempt(cand)
                if e.data < best.data:  # judged by the images alone
                    best = e
        return best.vel

    def _solve(self, p: Problem, proximal: bool, hidden: np.ndarray) -> tuple[Estimate, int]:
        """Solve coarse to fine; ``proximal``: the proximal links first, then a search over the
        velocities of the distal links. ``hidden`` (k,): how hidden each parameter's body is;
        the links more than half hidden are left out of the search (the image's noise would
        choose their velocity), except with silhouette rows, which judge a link by where it
        meets the person's outline too (on the shared real walk, leaving them out turned the
        model round where she stops, in one seed of three more)."""
        distal = self.params.distal
        passes = [~distal, None] if proximal and distal.any() else [None]
        vel = p.r.copy()
        total = 0
        cur = None
        for n, free in enumerate(passes):
            if proximal and n == 1:
                # The search's result stands in for the missing (or failed) prediction, held
                # weakly: it lies on a grid.
                seen = hidden < 0.5 if not self._silhouettes else np.ones_like(distal)
                # ... and those without rows of their own (left out near moving background,
                # see _clear_of_moving_background): every start would judge them alike.
                bodies = p.levels[-1].samples.bodies
                rows = np.bincount(bodies[bodies >= 0], minlength=self.model.model.nbody)
                seen = seen & (rows[self._param_body] >= SEED_MIN_ROWS)
                vel = self._seed(p, vel, np.flatnonzero(distal & seen))
                p = dataclasses.replace(p, r=vel, r_prior=vel, prior_c=0.01 * p.prior_c)
            cur, it = self._coarse_to_fine(p, vel, free)
            vel = cur.vel
            total += it
        return cur, total

    def _coarse_to_fine(self, p: Problem, vel: np.ndarray, free) -> tuple[Estimate, int]:
        """:meth:`_solve_scale` at each scale in turn, coarse to fine, each starting where the
        last ended; the last scale's estimate and the iterations over all."""
        total = 0
        for level in range(len(p.levels)):
            cur, it = self._solve_scale(p, level, vel, free)
            vel = cur.vel
            total += it
        return cur, total

    # ------------------------------------------------------------------ one frame
    def step(
        self,
        frame: int,
        q_t: np.ndarray,
        images: tuple[np.ndarray, np.ndarray],
        cameras: tuple[Camera, Camera],
        prediction: np.ndarray | None,
        *,
        keys: tuple = (None, None),
        next_frame: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray, FrameLog]:
        """Estimate the motion from ``images[0]`` (pose ``q_t``) to ``images[1]``.

        Parameters
        ----------
        frame : int
            Index of the first image (seeds the sample choice).
        q_t : (nq,) ndarray
            Pose in the first image.
        images : pair of (H, W) float32 ndarrays
            Grey images of frames t and t+1.
        cameras : pair of Camera
            The cameras of frames t and t+1.
        prediction : (k,) ndarray or None
            Predicted parameter velocity (per frame); None for no prediction (first frame).
        keys : pair
            Cache keys of the images (frame indices), so smoothed images are reused.
        next_frame : int, optional
            The index of the second image (for the log); ``frame + 1`` by default.

        Returns
        -------
        q_next : (nq,) ndarray
            Pose in the second image.
        vel : (k,) ndarray
            Parameter velocity, per frame (rad or m).
        log : FrameLog
        """
        o = self.options
        t0 = time.perf_counter()
        stages = dict.fromkeys(STAGES, 0.0)
        f1 = frame + 1 if next_frame is None else next_frame
        cam0 = cameras[0]
        # 1. configuration: the model at frame t's pose, and the prediction
        d = self.model.kinematics(q_t, self._data_t)
        basis = self.params.basis(self.model, q_t)
        k = len(self.params)
        r = np.zeros(k) if prediction is None or not o.predict else np.asarray(prediction, float)
        # 2. maps: the sample points, how hidden each body is, the anchor points in view
        maps = self._maps_at(d, cam0)
        samples = self._pick(maps, d, cam0, o.samples, (frame,))
        hidden = self._hidden(maps, d, cam0)
        hidden_p = hidden[self._param_body]  # how hidden each parameter's body is
        if prediction is not None and o.hold_hidden:
            # A part the camera hardly sees keeps its pose rather than carry its velocity on.
            r = r * (1.0 - np.clip(2 * hidden_p - 1, 0.0, 1.0))
        anchors = None
        if self._ref is not None:
            anchors = self._visible_anchors(maps, d, cam0, frame)
        if o.visible_next and self._whole_body:  # ... those frame t+1 shows, as predicted
            samples, anchors = self._seen_next(samples, anchors, self._moved(q_t, r), cameras[1])
        t1 = time.perf_counter()
        stages["maps"] = t1 - t0
        if len(samples) < max(3 * k, 20):
            self.lost = True
            q_next = self._moved(q_t, r)
            self.model.clip_to_range(q_next)
            log = FrameLog(f1, float("nan"), 0, float("inf"), "lost",
                           (time.perf_counter() - t0) * 1e3, len(samples), False, False,
                           {s: v * 1e3 for s, v in stages.items()})  # fmt: skip
            return q_next, r, log
        # 3. image: the rows' templates and frame t+1 smoothed at each scale
        rows = self._image_rows(samples, anchors, maps, d, q_t, r, images, cameras,
                                (frame, f1), keys)  # fmt: skip
        t2 = time.perf_counter()
        stages["image"] = t2 - t1
        # 4. solve: the problem (rows per scale, priors, bounds), solved, checked, searched
        prob = self._problem(frame, q_t, basis, r, prediction, d, hidden, rows, images, cameras)
        cur, residual, level, iters, proximal = self._solve_frame(prob, prediction, hidden,
                                                                  anchors is not None)  # fmt: skip
        cond = self._condition(cur, frame)
        t3 = time.perf_counter()
        stages["solve"] = t3 - t2
        # 5. integrate: move by the estimate within the ranges, then judge the frame
        q_next, vel, clipped, support, status = self._integrate(prob, cur, hidden, residual,
                                                                level, images[1], f1)  # fmt: skip
        t4 = time.perf_counter()
        stages["integrate"] = t4 - t3
        log = FrameLog(
            frame=f1,
            residual=residual,
            iterations=iters,
            cond=cond,
            status=status,
            ms=(t4 - t0) * 1e3,
            samples=len(rows.samples),
            clipped=clipped,
            proximal=proximal,
            stages={s: v * 1e3 for s, v in stages.items()},
            support=support,
        )
        return q_next, vel, log

    def _image_rows(self, samples, anchors, maps, d, q_t, r, images, cameras, frames, keys):
        """Stage 3: the rows of frame t's samples, the anchors, the silhouette and the
        keypoints (see :class:`_Rows`), with their templates and frame t+1 smoothed at each
        scale (``_sigmas``, by the samples' depth)."""
        o = self.options
        cam0 = cameras[0]
        f1 = frames[1]
        sigmas = self._sigmas(cam0, float(np.median(samples.depth)))
        k0, k1 = keys
        if k0 is None or k1 is None:  # no keys: nothing to reuse, nor to confuse with
            k0, k1 = object(), object()
        self._retire_frames({k0, k1})
        stacks0 = [self._stack(k0, images[0], s) for s in sigmas]
        stacks1 = [self._stack(k1, images[1], s) for s in sigmas]
        # With a prediction (on the first frame the body's own motion would count as the
        # background's) and a fixed camera (where a still background stays put):
        if o.moving_background and r.any() and _same_camera(*cameras):
            e0, e1 = stacks0[0][..., 0], stacks1[0][..., 0]
            samples, anchors = self._clear_of_moving_background(samples, anchors, maps, d, q_t,
                                                                r, cam0, e0, e1, sigmas[0])  # fmt: skip
        iu = samples.uv[:, 0].astype(int)
        iv = samples.uv[:, 1].astype(int)
        templates = [s0[iv, iu, 0] for s0 in stacks0]
        if anchors is not None and len(anchors):
            au = anchors.uv[:, 0].astype(int)
            av = anchors.uv[:, 1].astype(int)
            ref = [self._stack("ref", self._ref_image, s)[av, au, 0] for s in sigmas]
            templates = [np.concatenate([t, r]) for t, r in zip(templates, ref, strict=True)]
            samples = Samples.join(samples, anchors)
        stacks_sil = [None] * len(sigmas)
        on_person = np.ones(len(samples))
        if self._silhouettes:
            extra, stacks_sil, on_person = self._silhouette_rows(
                samples, maps, d, cameras, q_t, r, sigmas, frames, k1
            )
            want = np.where(extra.kind == 2, -(maps.stride + 1) / 2 * o.silhouette_gain, 0.0)
            templates = [np.concatenate([t, want]) for t in templates]
            samples = Samples.join(samples, extra)
        if self.keypoints is not None and o.keypoints > 0:
            kp, confidence = self._keypoint_rows(d, q_t, r, cameras, f1)
            templates = [np.concatenate([t, np.zeros(len(kp))]) for t in templates]
            samples = Samples.join(samples, kp)
            on_person = np.concatenate([on_person, confidence])
        return _Rows(samples, templates, stacks1, stacks_sil, sigmas, on_person)

    def _clear_of_moving_background(self, samples, anchors, maps, d, q_t, r, camera, e0, e1,
                                    sigma):  # fmt: skip
        """The sample and anchor points away from background that moves between frames t and
        t+1 (``e0``, ``e1``: smoothed at the coarsest ``sigma``; a fixed camera), see
        :mod:`mjtrack.clutter`. Background counts from the model's outline (at pose ``q_t``,
        in ``d``) plus the prediction ``r``'s largest shift of a point and twice ``sigma``; a
        point within twice ``sigma`` more of a change is left out; a set is kept whole where
        fewer than MOVING_KEEP of its points would be left."""
        some = samples.subset(slice(None, None, SHIFT_EVERY))
        moved = some.posed(self.model.kinematics(self._moved(q_t, r), self._data_w))[0]
        shift = np.linalg.norm(camera.project(moved) - some.uv, axis=1)
        gap = float(np.percentile(np.nan_to_num(shift, nan=0.0), 98)) + 2 * sigma + 2
        uv = samples.uv  # frame t's pixels; an anchor's uv is the reference image's
        if anchors is not None:
            uv = np.concatenate([uv, camera.project(anchors.posed(d)[0])])
        near = near_moving_background(
            uv, maps, e0, e1, gap=gap, reach=2 * sigma + 1, step=max(round(sigma / 2), 1)
        )
        if not near.any():
            return samples, anchors
        return _keep(samples, anchors, ~near, MOVING_KEEP)

    def _problem(self, frame, q_t, basis, r, prediction, d, hidden, rows: _Rows, images,
                 cameras) -> Problem:  # fmt: skip
        """Stage 4's problem: the rows weighted (equalised, by kind, on the person) and
        shuffled into a Level per scale; the priors; the prediction (on the first frame, the
        body's shift between the images); the floor and the velocity bounds."""
        o = self.options
        samples, n, k = rows.samples, len(rows.samples), len(self.params)
        eq_w = equalising_weights(samples.groups) if o.equalize else np.ones(n)
        eq_w = eq_w * np.select(
            [samples.kind == 1, samples.kind == 2, samples.kind == 3, samples.kind == 4],
            [o.anchor, o.silhouette, o.silhouette * o.contour, o.keypoints],
            1.0,
        )
        eq_w = eq_w * rows.on_person
        # Shuffle once so that every stride of the rows is a fair sample of all parts.
        order = np.random.default_rng([o.seed, frame, 2]).permutation(n)
        samples = samples.subset(order)
        scales = len(rows.sigmas)
        strides = [o.coarse_stride ** (scales - 1 - i) for i in range(scales)]
        layouts = {st: Level.layout(samples, st) for st in set(strides)}
        levels = [
            Level.make(layouts[st], t[order], s1, eq_w[order], sigma, sil)
            for st, t, s1, sil, sigma in zip(strides, rows.templates, rows.stacks1,
                                             rows.stacks_sil, rows.sigmas, strict=True)
        ]  # fmt: skip
        L, b, c, q_dof, self.mirror = self.priors.rows(self._history, self.gait, q_t, hidden)
        if prediction is None and o.predict:
            # No prediction (the first frame): the body's shift between the frames, found by
            # phase correlation, predicts the root's translation, so that a fast mover (a
            # runner's 10 cm a frame) starts inside the capture range.
            r = self._initial_translation(d, samples, images, cameras, basis)
        decay = np.where(self.params.angular | o.decay_translation, o.prior_decay, 1.0)
        floor_h, floor_J = self._floor_rows(d, basis)
        contact = self._contact_row(d, basis) or (0.0, None, 0.0)
        vel_lo = vel_hi = None
        if o.ranges == "bound":  # the velocities that keep the limited joints in range
            vel_lo, vel_hi = np.full(k, -np.inf), np.full(k, np.inf)
            vel_lo[self._limited] = self._limited_lo - q_t[self._limited_adr]
            vel_hi[self._limited] = self._limited_hi - q_t[self._limited_adr]
        return Problem(q_t, basis, r, decay * r, levels, cameras[1], (o.lam / self.sigma) ** 2,
                       L, b, c, q_dof, floor_h, floor_J,
                       (o.floor / FLOOR_SIGMA) ** 2, vel_lo, vel_hi, *contact)  # fmt: skip

    def _solve_frame(self, prob: Problem, prediction, hidden, anchored: bool):
        """Stage 4's solve: coarse to fine (proximal links first on the first frame); again
        proximal-first after a jump in the residual (see :meth:`_jumped`), or from a stop
        after a rise (see :meth:`_stopping`); then the links back in view re-acquired and
        the legs off the person searched for (with anchors).

        Returns the estimate, its residual (grey levels), the running residual level (None
        at the start), the iterations, and whether the estimate was solved proximal-first.
        """
        o = self.options
        hidden_p = hidden[self._param_body]
        proximal = o.proximal_first == "always" or (
            o.proximal_first == "auto" and prediction is None
        )
        cur, iters = self._solve(prob, proximal, hidden_p)
        residual = math.sqrt(cur.loss)
        level = None
        if self._residual_level:  # the running residual level, at least the noise floor
            level = max(float(np.median(self._residual_level[-30:])), o.residual_floor)
        if o.proximal_first == "auto" and not proximal and self._jumped(residual, level):
            alt, it2 = self._solve(prob, True, hidden_p)
            iters += it2
            # The re-solve's search judges its starts by the images alone, where a background
            # edge can match a forearm better than its own place does (the corner walk at
            # 640x480, seed 2): with few parameters, it is taken where the start frame's print
            # shows no worse too (SUDDEN_JUMP).
            holds = not self._few or self._support(prob, alt) >= self._support(prob, cur)
            if alt.data < cur.data and holds:
                cur, residual, proximal = alt, math.sqrt(alt.loss), True
        if not proximal and self._stopping(residual, level, prediction):
            alt, it2 = self._solve_from_stop(prob, hidden_p)
            iters += it2
            better = alt.data < STOP_GAIN * cur.data
            if better and self._support(prob, alt) >= self._support(prob, cur):
                cur, residual = alt, math.sqrt(alt.loss)
        back = self._reacquirable & self._back_in_view(hidden)[self._param_body]
        if o.reacquire and anchored and back.any():
            cur, it3 = self._reacquire(prob, cur, np.flatnonzero(back))
            iters += it3
            residual = math.sqrt(cur.loss)
        self._legs_off = 0
        if o.find_limbs and anchored and self._limb_pairs:
            cur, it4 = self._find_limbs(prob, cur)
            iters += it4
            residual = math.sqrt(cur.loss)
        return cur, residual, level, iters, proximal

    def _condition(self, cur: Estimate, frame: int) -> float:
        """The condition number of the estimate's system; warned of once where it passes
        ``cond_warn``, with the parameters the image barely constrains."""
        o = self.options
        if cur.rows is None:
            return float("inf")
        cond, weakest = condition_number(cur.rows, cur.weights, self.sigma)
        if cond > o.cond_warn and not self._warned_cond:
            top = np.argsort(-np.abs(weakest))[:3]
            names = ", ".join(self.params.names[i] for i in top)
            self.warn(
                f"frame {frame}: condition number {cond:.3g} > {o.cond_warn:g}: the image "
                f"barely constrains {names} here (hidden, or redundant with each other)"
            )
            self._warned_cond = True
        return cond

    def _integrate(self, prob: Problem, cur: Estimate, hidden, residual, level, image1, f1):
        """Stage 5: the pose of frame t+1 (joint ranges respected, refined onto the
        silhouette where there is one), the velocity really applied, whether a joint was
        clipped, the frame's support and status; a new anchor reference after a turn.
        """
        o = self.options
        q_t, cam1 = prob.q_t, prob.cam1
        hidden_p = hidden[self._param_body]
        vel = cur.vel
        q_next = self._moved(q_t, vel)
        # A joint of a part the camera hardly sees (a far elbow behind the trunk, held
        # straight) can be pushed past its range by rows that do not see it: no sign that
        # the tracking is off.
        unseen = hidden[self.model.model.jnt_bodyid] > PUSH_HIDDEN
        pushed = self.model.range_excess(q_next, skip=unseen) > o.range_slack
        if cur.excess is not None:  # (bounded steps: how far the rows push past a range)
            pushed |= (
                float(np.max(cur.excess[hidden_p <= PUSH_HIDDEN], initial=0.0)) > o.range_slack
            )
        clipped = self.model.clip_to_range(q_next)
        if clipped:  # the velocity that was really applied
            dq = np.empty(self.model.nv)
            mujoco.mj_differentiatePos(self.model.model, dq, 1.0, q_t, q_next)
            vel = self.params.velocity(self.model, q_t, dq)
        if self._silhouettes and o.refine > 0:
            q_next = self._refine(q_next, cam1, f1)
        self._history.append(q_next.copy())
        if self._silhouettes:
            support = self._overlap(q_next, cam1, f1)
        else:
            support = self._support(prob, cur)
        status = self._status(residual, level, support, pushed, q_next, self._legs_off > 0)
        if self._ref is not None and status == "ok" and self._settled_after_turn(q_next):
            self.set_reference(image1, q_next, cam1, frame=f1)
        return q_next, vel, clipped, support, status


def _keep(samples: Samples, anchors: Samples | None, keep: np.ndarray, share: float):
    """``samples`` and ``anchors`` with only the points ``keep`` (one bool for each sample,
    then each anchor) marks; a set keeps all its points where fewer than ``share`` of them
    are marked."""
    out = []
    for points, mine in ((samples, keep[: len(samples)]), (anchors, keep[len(samples) :])):
        if points is not None and mine.sum() >= share * len(mine):
            points = points.subset(np.flatnonzero(mine))
        out.append(points)
    return out[0], out[1]


def _same_camera(a: Camera, b: Camera) -> bool:
    """Whether two frames' cameras are one (a fixed camera: still background stays put)."""
    return a is b or (
        (a.width, a.height, a.focal) == (b.width, b.height, b.focal)
        and np.array_equal(a.position, b.position)
        and np.array_equal(a.rotation, b.rotation)
    )


def _facing(world: np.ndarray, normal: np.ndarray, camera: Camera) -> np.ndarray:
    """(N,) cosine between surface normals and the direction to the camera (1: face on);
    -1 where the normal is NaN."""
    to_cam = camera.position - world
    to_cam /= np.linalg.norm(to_cam, axis=1, keepdims=True)
    c = np.sum(to_cam * normal, axis=1)
    return np.clip(np.where(np.isfinite(c), c, -1.0), -1.0, 1.0)
