"""The pose priors: what holds the joints the image sees poorly, frame by frame.

- The weakly seen rotations (abduction, twist, lateral bend, root pitch and roll, and the
  ankle, whose foot shows few pixels) are held toward their start-frame values (or zero, see
  TrackOptions.pose_centre): where the image says little they would wander; where it does see
  them the image overrides the prior.
- The limbs of the far side that the camera does not see follow the near side's mirror image
  (the paper's Section 6.4): half a gait period earlier when the near side moves periodically
  ("half-period"), at the same time ("copy"); before a walker's period shows, the swinging
  joints' sum of the two sides is held at the start frame's ("anti-phase": two sines half a
  period apart sum to a constant); weighted by how hidden the far limb is.
- With ``heading``, the yaw is pulled toward the way the body has gone, forwards or backwards
  (whichever is nearer): people walk and run along their sagittal plane, not across it. For a
  person in profile the image barely tells a profile from a three-quarter view (the shared
  walk's model drifted 45 to 60 degrees toward the camera without it).

Each prior is a row ``L`` over the degrees of freedom of the hinges and slides, with a target
``b`` and a weight ``c``: the solve adds ``c (L . (q_t + P vel) - b)^2`` to its energy, where
``P vel`` is the step its parameter velocities make (see :class:`mjtrack.tracker._Problem`).
"""

from __future__ import annotations

import math

import numpy as np

from .model import HINGE, SLIDE, BodyModel
from .options import TrackOptions
from .params import ParamSet
from .symmetry import IN_PLACE_SPEED, gait_period, in_place, joint_pairs, shifted

#: Joints (by name ending) with a prior toward the neutral pose (see PosePriors.rows):
#: rotations a side view sees mostly in depth, and the ankle, whose foot shows few pixels.
WEAK_JOINTS = ("_abduct", "_twist", "_bend", "root_pitch", "root_roll", "_ankle")
#: Joints (by name ending) that swing to and fro about as sines in walking and running, the two
#: sides half a period apart: before the period shows, the hidden far one mirrors the near one
#: (their sum stays at the start frame's).
SWINGING = ("_hip_flex", "_shoulder_flex", "_elbow")
#: ... for this long from the start of a run, s.
ANTI_PHASE_TIME = 2.0
#: Joints (by name ending) whose mirror keeps the start pose's difference between the sides
#: (half-period: far(t) = near(t - P/2) + far(0) - near(P/2); copy: far(t) = near(t) + far(0)
#: - near(0)): a side view hardly sees them, so the near side's values are mostly its prior's,
#: and real people hold them unequally (one foot turned out, one arm held away).
MIRROR_OFFSET = ("_twist", "_abduct", "_bend")
#: The travel direction of the heading prior is the root's over this many seconds.
TRAVEL_TIME = 0.5
#: ... over windows ending in the last this many seconds (see PosePriors.travel_axis).
HEADING_HOLD = 2.0


class PosePriors:
    """The pose prior rows of a tracker's parameters.

    A run's history is passed in on each call: ``history`` is the list of the poses tracked
    so far, (nq,) each, the start frame first; ``gait`` is (period, frames; a first pass's
    poses (n, nq)) in a second pass with the gait period known (see TrackOptions.rewind),
    else None.

    Parameters
    ----------
    model : BodyModel
    params : ParamSet
    options : TrackOptions
    fps : float
        Frames per second (sets the range of gait periods looked for).
    """

    def __init__(self, model: BodyModel, params: ParamSet, options: TrackOptions, fps: float):
        self.model = model
        self.options = options
        self.fps = fps
        m = model.model
        self._dof_qadr = np.full(m.nv, -1)  # the qpos address of each hinge or slide dof
        for j in range(m.njnt):
            if int(m.jnt_type[j]) in (HINGE, SLIDE):
                self._dof_qadr[m.jnt_dofadr[j]] = m.jnt_qposadr[j]
        self._qadr_dof = {int(a): dof for dof, a in enumerate(self._dof_qadr) if a >= 0}
        # (dof, sigma) of the weakly seen rotations; an ankle gets the looser ankle_sigma
        # because feet hold a bent ankle for long (sitting, squatting).
        o = options
        self._weak = [
            (int(m.jnt_dofadr[j]), o.ankle_sigma if name.endswith("_ankle") else o.pose_sigma)
            for j, name in enumerate(model.joint_names)
            if m.jnt_type[j] == HINGE and name.endswith(WEAK_JOINTS)
        ]
        estimated = set(params.names)
        #: (far dof, near qpos address, far body) of each estimated far joint and its mirror.
        self.pairs = [
            (int(m.jnt_dofadr[model.joint_id(far)]), int(m.jnt_qposadr[model.joint_id(near)]),
             int(m.jnt_bodyid[model.joint_id(far)]))
            for far, near in joint_pairs(model.joint_names, params.side)
            if far in estimated
        ]  # fmt: skip
        # The pairs that swing to and fro like sines in a gait (hips, shoulders, elbows): half
        # a period apart, the two sides' sum stays where it started.
        self._swinging = {
            i for i, (far_dof, _, _) in enumerate(self.pairs)
            if model.dof_names[far_dof].endswith(SWINGING)
        }  # fmt: skip
        # The pairs whose mirror keeps the start pose's asymmetry (see MIRROR_OFFSET).
        self._offset_pairs = {
            i for i, (far_dof, _, _) in enumerate(self.pairs)
            if model.dof_names[far_dof].endswith(MIRROR_OFFSET)
        }  # fmt: skip
        self._root_xy = [
            int(m.jnt_qposadr[model.joint_id(n)])
            for n in ("root_x", "root_y")
            if n in model.joint_names
        ]
        self._yaw_dof = (
            int(m.jnt_dofadr[model.joint_id("root_yaw")]) if "root_yaw" in params.names else None
        )

    def rows(self, history: list, gait, q_t: np.ndarray, hidden: np.ndarray):
        """The prior rows for the step from frame t (pose ``q_t``).

        Parameters
        ----------
        history, gait
            The run so far (see the class).
        q_t : (nq,) ndarray
        hidden : (nbody,) ndarray
            How hidden each body is in frame t, 0 to 1.

        Returns
        -------
        L : (n, nv) ndarray
        b, c : (n,) ndarray
            Targets (rad and m) and weights.
        q_dof : (nv,) ndarray
            ``q_t`` at each hinge and slide dof (0 elsewhere), so ``L @ q_dof`` is the rows'
            value now.
        mirror : (str, float or None)
            The mirror mode and its period (frames), as :meth:`mirror_mode`.
        """
        o = self.options
        nv = self.model.nv
        rows, b, c = [], [], []
        if o.pose_prior > 0:
            centre = history[0] if o.pose_centre == "start" and history else None
            for dof, sigma in self._weak:
                rows.append(dof)
                b.append(0.0 if centre is None else float(centre[self._dof_qadr[dof]]))
                c.append((o.pose_prior / sigma) ** 2)
        axis = self.travel_axis(history) if o.heading > 0 else None
        if axis is not None:
            # The body faces along the way it goes (forwards or backwards), not across it.
            yaw = float(q_t[self._dof_qadr[self._yaw_dof]])
            rows.append(self._yaw_dof)
            b.append(yaw + (axis - yaw + math.pi / 2) % math.pi - math.pi / 2)
            c.append((o.heading / o.heading_sigma) ** 2)
        L_extra = []
        mode, period = mirror = self.mirror_mode(history, gait)
        if o.symmetry > 0 and mode != "off":
            hist = np.asarray(history)
            for i, (far_dof, near_qadr, body) in enumerate(self.pairs):
                if hidden[body] <= 0.05 or (mode == "anti-phase" and i not in self._swinging):
                    continue
                row = np.zeros(nv)
                row[far_dof] = 1.0
                far0 = float(hist[0, self._dof_qadr[far_dof]])  # the start pose's far value
                if mode == "copy":  # both sides alike: far minus near toward zero, or toward
                    # the start pose's difference (see MIRROR_OFFSET)
                    row[self._qadr_dof[near_qadr]] = -1.0
                    target = far0 - float(hist[0, near_qadr]) if i in self._offset_pairs else 0.0
                elif mode == "anti-phase":  # no period yet: far plus near as in the start
                    row[self._qadr_dof[near_qadr]] = 1.0
                    target = far0 + float(hist[0, near_qadr])
                elif len(hist) >= period / 2 or gait is None:
                    # the near side's value half a period before frame t+1
                    target = float(shifted(hist[:, near_qadr], len(hist) - period / 2))
                else:  # (in a second pass) the first pass's, half a period after it
                    target = float(shifted(gait[1][:, near_qadr], len(hist) + period / 2))
                if mode == "half-period" and i in self._offset_pairs:
                    # plus far(0) - near(P/2): the start pose's asymmetry (see MIRROR_OFFSET)
                    near = gait[1] if gait is not None else hist
                    if len(near) > period / 2:
                        target += far0 - float(shifted(near[:, near_qadr], period / 2))
                L_extra.append(row)
                b.append(target)
                c.append((o.symmetry / o.symmetry_sigma) ** 2 * hidden[body] ** 2)
        L = np.zeros((len(rows), nv))
        L[np.arange(len(rows)), rows] = 1.0
        if L_extra:
            L = np.vstack([L, np.array(L_extra)])
        q_dof = np.where(self._dof_qadr >= 0, q_t[np.maximum(self._dof_qadr, 0)], 0.0)
        return L, np.array(b), np.array(c), q_dof, mirror

    def mirror_mode(self, history: list, gait) -> tuple[str, float | None]:
        """How the far side follows the near one now: "half-period" (with the period, frames),
        "copy", "anti-phase" (a body that travels before its period shows: see
        :data:`SWINGING`), or "off"."""
        o = self.options
        if o.mirror == "none" or not self.pairs or not history:
            return "off", None
        if o.mirror == "copy":
            return "copy", None
        lags = (max(2, int(0.4 * self.fps)), int(2.5 * self.fps))
        hist = np.asarray(history)
        if o.mirror == "auto" and self.stays_in_place(history, lags[0]):
            # Judged over the last two seconds: someone who stood and then walks off is a walker.
            return "copy", None
        period = None
        if len(history) > 2 * lags[0]:
            period = gait_period(hist[:, [p[1] for p in self.pairs]], min_lag=lags[0],
                                 max_lag=lags[1])  # fmt: skip
        if period:
            return "half-period", period
        if gait is not None and len(hist) <= len(gait[1]):
            # A second pass, up to where the first found its period: that period.
            return "half-period", gait[0]
        # No period yet, in the time a walker's takes to show (1.2 periods): the swinging
        # joints. Later, a motion with no period is no gait to mirror.
        walks = (
            o.mirror == "auto"
            and len(self._root_xy) == 2
            and 3 < len(hist) <= ANTI_PHASE_TIME * self.fps
            and not self.stays_in_place(history)
        )
        return ("anti-phase", None) if walks else ("off", None)

    def stays_in_place(self, history: list, after: int = 1) -> bool:
        """Whether the body has stayed in place over the last two seconds (see
        :func:`mjtrack.symmetry.in_place`); False where its position is not tracked, and
        until ``after`` frames are tracked."""
        if len(self._root_xy) != 2 or len(history) <= after:
            return False
        hist = np.asarray(history[-int(2 * self.fps) :])
        return in_place(hist[:, self._root_xy], self.fps)

    def travel_axis(self, history: list) -> float | None:
        """The axis (rad, world yaw, modulo pi) the root has travelled along lately, or None.

        The axial mean of its displacements over TRAVEL_TIME seconds, for windows ending in
        the last HEADING_HOLD seconds, each weighted by its length squared and by its age
        (halving each TRAVEL_TIME * ln 2): a walk's strides outweigh the small moves of a
        stop, and a reversal (forwards, then backwards) keeps its axis. So a root that drifts
        in depth while the person stands, which a single camera sees poorly, does not turn
        the body to face the camera. None when the root moved slower than IN_PLACE_SPEED
        throughout (standing), when the windows disagree (no one axis), or when the yaw is
        not tracked."""
        k = max(2, int(round(TRAVEL_TIME * self.fps)))
        if self._yaw_dof is None or len(self._root_xy) < 2 or len(history) <= k:
            return None
        n = k + 1 + int(round(HEADING_HOLD * self.fps))
        xy = np.asarray(history[-n:])[:, self._root_xy]
        d = xy[k:] - xy[:-k]  # displacements over k frames, the latest last
        length2 = np.sum(d * d, axis=1)
        if np.sqrt(length2.max()) * self.fps / k < IN_PLACE_SPEED:
            return None
        age = np.arange(len(d))[::-1] / self.fps
        w = length2 * np.exp(-age / TRAVEL_TIME)
        two = 2 * np.arctan2(d[:, 1], d[:, 0])
        c, s = float(np.sum(w * np.cos(two))), float(np.sum(w * np.sin(two)))
        if math.hypot(c, s) < 0.5 * float(w.sum()):
            return None
        return 0.5 * math.atan2(s, c)
