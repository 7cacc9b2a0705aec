"""The pose priors: what holds the joints the image sees poorly, frame by frame.

- The weakly seen rotations (abduction, twist, lateral bend, root pitch and roll, and the
  ankle, whose foot shows few pixels) are held toward their start-frame values (or zero, see
  TrackOptions.pose_centre): where the image says little they would wander; where it does see
  them the image overrides the prior.
- With TrackOptions.twist_heading (the default), for a body that moves from the start, the
  twists of the waist and the hips are held in the world as well as at their joint values:
  a walker's pelvis swings about the vertical, 20 degrees either way in the CMU walk, while
  the chest and the legs keep facing the way the body goes.
  A side view barely sees that swing (the pelvis turned and its children turned back looks the
  same), so the prior holds the yaw plus each twist (the chest's or a thigh's heading) at its
  start value, turned as the root's path has turned since. Where the chest turns ahead of the
  path (in a turn, or with a yaw gone astray), the prior fades back to the joint values
  (TURN_FADE), so that it neither holds a turning body back nor keeps a wrong yaw. Half of
  it holds the joint values throughout (TWIST_SHARE): the pelvis swings, but within reason.
  Those values are the start's with the pelvis turned to face along its path (PosePriors.
  path_turn's ``swing``): a start frame at one end of the swing would otherwise hold the
  pelvis there (the CMU walk starts 19 degrees off its path, its chest and legs facing along
  it).
- The limbs of the far side that the camera does not see follow the near side's mirror image
  (the paper's Section 6.4): half a gait period earlier when the near side moves periodically
  ("half-period"), at the same time ("copy"); before a walker's period shows, the swinging
  joints' sum of the two sides is held at the start frame's ("anti-phase": two sines half a
  period apart sum to a constant); weighted by how hidden the far limb is, and once the
  period is known by at least SEEN_SHARE of that.
- With ``heading``, the yaw is pulled toward the way the body has gone, forwards or backwards
  (whichever is nearer): people walk and run along their sagittal plane, not across it. For a
  person in profile the image barely tells a profile from a three-quarter view (the shared
  walk's model drifted 45 to 60 degrees toward the camera without it).

Each prior is a row ``L`` over the degrees of freedom of the hinges and slides, with a target
``b`` and a weight ``c``: the solve adds ``c (L . (q_t + P vel) - b)^2`` to its energy, where
``P vel`` is the step its parameter velocities make (see :class:`mjtrack.problem.Problem`).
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
#: Of those, the joints let go while the body stays in place (see PosePriors.stays_in_place):
#: a squat or a jump's crouch leans at the pelvis as well as at the waist, and there the
#: floor prior holds the feet, so the legs hold the pelvis. (Held, the lean went into the
#: waist and the hips: the CMU jump's pelvis, 31 degrees forward in the crouch, was tracked
#: 9-11 degrees short. Let go throughout, a walker's pitch could run away: with `full` at
#: 320x240 and ``seed = 1``, two of the procedural stairs' four sequences lost the body, the
#: pitch going to 160 degrees.)
FREE_IN_PLACE = ("root_pitch",)
#: Joints (by name ending) that swing to and fro about as sines in walking and running, the two
#: sides half a period apart: before the period shows, the hidden far one mirrors the near one
#: (their sum stays at the start frame's).
SWINGING = ("_hip_flex", "_shoulder_flex", "_elbow")
#: ... for this long from the start of a run, s.
ANTI_PHASE_TIME = 2.0
#: The mirror's weight is its full weight times the square of how hidden the far body is;
#: once the gait's period is known (half-period), of at least SEEN_SHARE hidden, so that it
#: holds a far limb in view too (with a sigma of symmetry_sigma / SEEN_SHARE, 19 degrees).
#: The image places such a limb poorly: it shows past the near one, whose motion its pixels
#: mix with, or the model shows it where the person's is hidden. Held only where hidden, the
#: procedural stairs' far ankle (320x240, seed 0) sat at its 30-degree limit, its foot in
#: view, for 18 frames where the truth is -13 to +5 degrees (1 frame past 10 degrees with
#: SEEN_SHARE, 20 without). With it, the procedural `full` suite (seeds 0-3, two row
#: shuffles) 46.1 -> 44.0 mm and 143 -> 70 frames past 10 degrees, lower at each shuffle;
#: the mocap suite 674.9 -> 674.8 mm, 997.5 -> 993.0 frames; real video the same.
SEEN_SHARE = 0.3
#: The gait's period is found over the last GAIT_WINDOW seconds of the run, and the mirrored
#: side reads the near side's recent values from them: a frame's cost does not grow with the
#: run's length (over a whole 15-minute history, the period alone took 11 ms a frame), and a
#: walker who changes pace is mirrored at the new one.
GAIT_WINDOW = 20.0
#: In a second pass (TrackOptions.rewind), the far side's first half period mirrors the first
#: pass's near side half a period later. A limb whose first pass differs from that by more than
#: LOOKAHEAD_AGREE (rad: the RMS over the half period of the worst of its FLEXIONS) did not
#: start in step with the gait, and keeps the first pass's anti-phase mirror there: walking
#: down from a landing, the procedural stairs' far knee first swings to 79 degrees, and then
#: to 102 each step (the knee differs by 22 to 25 degrees on the stairs' four seeds, by 3 to 9
#: on the walks, the corner and the CMU walk and run; an elbow by up to 15, the CMU run's).
LOOKAHEAD_AGREE = math.radians(18.0)
FLEXIONS = ("_hip_flex", "_knee", "_shoulder_flex", "_elbow")
LEG_JOINTS = ("_hip_flex", "_hip_abduct", "_hip_twist", "_knee", "_ankle")
#: Joints (by name ending) whose mirror keeps the start pose's difference between the sides
#: (half-period: far(t) = near(t - P/2) + far(0) - near(P/2); copy: far(t) = near(t) + far(0)
#: - near(0)): a side view hardly sees them, so the near side's values are mostly its prior's,
#: and real people hold them unequally (one foot turned out, one arm held away).
MIRROR_OFFSET = ("_twist", "_abduct", "_bend")
#: In a second pass, near(P/2) of that offset is the first pass's until the second has tracked
#: this many frames past P/2, and its own from then on: the first pass tracked the near side
#: with the far one mirrored anti-phase or not at all, the second with it mirrored from the
#: start, and the near side is the better for it (on the CMU walk at 640x480 the near
#: shoulder's abduction at P/2 was 24 degrees in the first pass, 5 in the second, 2-4 in
#: truth: an offset 20 degrees off, and the far arm held at its abduction limit).
OWN_OFFSET = 2
#: ... and, mirrored half a period on, the difference is kept only where it passes
#: OFFSET_NOISE (rad): near(P/2) is a tracked value, a degree or so off where the sides are
#: alike (the procedural walk at seed 2: 0.1 to 1.2 degrees, against a truth of 0), and is
#: held for the whole run (dropping it: the procedural `full` suite, seeds 0-3 at two row
#: shuffles, 245 -> 190 frames past 10 degrees; the mocap bench the same). A copy (a body in
#: place) takes both sides from the start pose, and keeps any difference.
OFFSET_NOISE = math.radians(3.0)
#: Joints (by name ending) whose mirror keeps the start pose's difference between the sides
#: only where it passes UNEQUAL_MIN (rad): elbows held unequally (the CMU run's left elbow
#: holds 20 degrees more bent than its right). The difference is taken against the near
#: side's tracked value half a period on, a degree or two off where the sides are alike (the
#: procedural motions), and a small offset is taken for that noise, not the person's.
HELD_UNEQUALLY = ("_elbow",)
UNEQUAL_MIN = math.radians(10.0)
#: Joints (by name ending) whose twist prior holds the heading of the body they turn (the yaw
#: plus the twist) as well as the joint value: a side view cannot tell a pelvis that swings
#: under a chest and legs that keep their heading from one that does not (see
#: PosePriors.path_turn).
HEADING_TWISTS = ("waist_twist", "_hip_twist")
#: The share of those twists' prior that holds the headings; the rest holds the joint values,
#: so that the pelvis swings within reason (a side view hardly sees it: wholly free, it
#: wandered 10 degrees and more on the procedural stairs, whose pelvis does not swing).
TWIST_SHARE = 0.5
#: Where the chest's heading is this far (rad) from its start value turned with the path, the
#: share fades to 0, times exp(-(off / TURN_FADE)^2).
TURN_FADE = math.radians(15.0)
#: PosePriors.path_turn takes the path's direction over this many seconds (a stride, so that
#: the pelvis's sway from side to side cancels).
PATH_TIME = 1.0
#: Before the path is PATH_TIME long, the headings are held only once the root has moved
#: this many seconds (2 frames at least) and as fast as IN_PLACE_SPEED on average since the
#: start: a body in place from the start (a squat, a jump, rising from a chair) keeps its
#: twists at their joint values throughout. Held in the world, their yaw could drift in
#: clutter with the twists making up for it (HDM05 squat with clutter: 27.5 -> 139.3 mm).
MOVE_TIME = 0.05
#: A start pose's pelvis turned further than this (rad) off the direction of its path is not a
#: walker's swing (a side step, a crab walk): its twists' joint values stay the start's.
SWING_MAX = math.radians(30.0)
#: How far (m) the tracked root may stray across its path (mostly in depth, which one camera
#: sees least): the start swing is shrunk toward 0 by atan(PATH_NOISE / the path's length), so
#: that the uncertain direction of a short path does not move the twists' targets. (Moved by
#: the 1 to 4 degrees that a procedural walk's first frames make, whose pelvis faces its path,
#: they lost three stairs at 640x480 in a suite of 41 runs.)
PATH_NOISE = 0.03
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
        # because feet hold a bent ankle for long (sitting, squatting), the root's pitch its
        # own pitch_sigma.
        o = options
        sigmas = {"_ankle": o.ankle_sigma, "root_pitch": o.pitch_sigma}
        self._weak = [
            (int(m.jnt_dofadr[j]),
             next((s for end, s in sigmas.items() if name.endswith(end)), o.pose_sigma))
            for j, name in enumerate(model.joint_names)
            if m.jnt_type[j] == HINGE and name.endswith(WEAK_JOINTS)
        ]  # fmt: skip
        self._free_in_place = {
            int(m.jnt_dofadr[model.joint_id(n)]) for n in FREE_IN_PLACE if n in model.joint_names
        }
        estimated = set(params.names)
        #: (far dof, near qpos address, far body) of each estimated far joint and its mirror.
        self.pairs = [
            (int(m.jnt_dofadr[model.joint_id(far)]), int(m.jnt_qposadr[model.joint_id(near)]),
             int(m.jnt_bodyid[model.joint_id(far)]))
            for far, near in joint_pairs(model.joint_names, params.side)
            if far in estimated
        ]  # fmt: skip
        # Each pair's limb ("leg" or "arm"), for LOOKAHEAD_AGREE.
        self._limb = [
            "leg" if model.dof_names[far_dof].endswith(LEG_JOINTS) else "arm"
            for far_dof, _, _ in self.pairs
        ]
        self._lookahead: tuple | None = None  # (the gait judged, the pairs that may)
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
        # ... and those that keep it where it is large (see HELD_UNEQUALLY).
        self._unequal_pairs = {
            i for i, (far_dof, _, _) in enumerate(self.pairs)
            if model.dof_names[far_dof].endswith(HELD_UNEQUALLY)
        }  # fmt: skip
        self._root_xy = [
            int(m.jnt_qposadr[model.joint_id(n)])
            for n in ("root_x", "root_y")
            if n in model.joint_names
        ]
        self._yaw_dof = (
            int(m.jnt_dofadr[model.joint_id("root_yaw")]) if "root_yaw" in params.names else None
        )
        self._yaw_qadr = self._dof_qadr[self._yaw_dof] if self._yaw_dof is not None else None
        # The sign of each heading twist's axis along the vertical: the world heading of the
        # body it turns is the root's yaw plus sign times the twist (the right side's axes
        # point down).
        self._twist_sign = {
            int(m.jnt_dofadr[j]): float(np.sign(m.jnt_axis[j][2]))
            for j, name in enumerate(model.joint_names)
            if name.endswith(HEADING_TWISTS) and name in estimated and m.jnt_axis[j][2] != 0
        } if options.twist_heading and self._yaw_dof is not None else {}  # fmt: skip
        # The qpos addresses whose sum is the chest's heading: the yaw and the waist's twist.
        self._chest_qadr = [
            self._dof_qadr[dof]
            for dof in (self._yaw_dof, *self._twist_sign)
            if dof is not None and model.dof_names[dof] in ("root_yaw", "waist_twist")
        ]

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
        L_twist, b_twist, c_twist = [], [], []  # the heading twists' rows (see HEADING_TWISTS)
        if o.pose_prior > 0:
            centre = history[0] if o.pose_centre == "start" and history else None
            turn, share, swing = self.path_turn(history, q_t)
            free = self._free_in_place if self.stays_in_place(history) else set()
            for dof, sigma in self._weak:
                if dof in free:
                    continue
                weight = (o.pose_prior / sigma) ** 2
                target = 0.0 if centre is None else float(centre[self._dof_qadr[dof]])
                sign = self._twist_sign.get(dof) if centre is not None else None
                # The joint value; for a heading twist, (1 - share) of the weight, and the
                # start's value with the pelvis turned by ``swing`` to face along its path.
                rows.append(dof)
                b.append(target if sign is None else target + sign * swing)
                c.append(weight if sign is None else weight * (1.0 - share))
                if sign is not None and share > 0:
                    # yaw + sign * twist: the heading of the body the twist turns
                    row = np.zeros(nv)
                    row[self._yaw_dof], row[dof] = 1.0, sign
                    L_twist.append(row)
                    b_twist.append(float(centre[self._yaw_qadr]) + sign * target + turn)
                    c_twist.append(weight * share)
        axis = self.travel_axis(history) if o.heading > 0 else None
        if axis is not None:
            # The body faces along the way it goes (forwards or backwards), not across it.
            yaw = float(q_t[self._yaw_qadr])
            rows.append(self._yaw_dof)
            b.append(yaw + wrap_axis(axis - yaw))
            c.append((o.heading / o.heading_sigma) ** 2)
        L_extra = L_twist
        b += b_twist
        c += c_twist
        mode, period = mirror = self.mirror_mode(history, gait)
        if o.symmetry > 0 and mode != "off":
            first = history[0]
            recent = np.asarray(history[-round(GAIT_WINDOW * self.fps) :])  # (see GAIT_WINDOW)
            for i, (far_dof, near_qadr, body) in enumerate(self.pairs):
                # how hidden the far body is; with the period known, SEEN_SHARE at least
                held = max(float(hidden[body]), SEEN_SHARE if mode == "half-period" else 0.0)
                if held <= 0.05 or (mode == "anti-phase" and i not in self._swinging):
                    continue
                row = np.zeros(nv)
                row[far_dof] = 1.0
                far0 = float(first[self._dof_qadr[far_dof]])  # the start pose's far value
                if mode == "copy":  # both sides alike: far minus near toward zero, or toward
                    # the start pose's difference (see MIRROR_OFFSET)
                    row[self._qadr_dof[near_qadr]] = -1.0
                    target = self._offset(i, far0 - float(first[near_qadr]))
                elif mode == "anti-phase" or (
                    gait is not None
                    and len(history) < period / 2
                    and i not in self._looking_ahead(gait, period)
                ):  # no period yet (or not in step): far plus near as in the start
                    if i not in self._swinging:
                        continue
                    row[self._qadr_dof[near_qadr]] = 1.0
                    target = far0 + float(first[near_qadr])
                elif len(history) >= period / 2 or gait is None:
                    # the near side's value half a period before frame t+1
                    target = float(shifted(recent[:, near_qadr], len(recent) - period / 2))
                else:  # (in a second pass) the first pass's, half a period after it
                    target = float(shifted(gait[1][:, near_qadr], len(history) + period / 2))
                if mode == "half-period" and i in self._offset_pairs | self._unequal_pairs:
                    # plus far(0) - near(P/2): the start pose's asymmetry (see MIRROR_OFFSET),
                    # near(P/2) from this pass once it has tracked past P/2 (see OWN_OFFSET)
                    own = gait is None or len(history) > period / 2 + OWN_OFFSET
                    near = history if own else gait[1]
                    if len(near) > period / 2:
                        near = np.asarray(near[: math.ceil(period / 2) + 2])
                        difference = far0 - float(shifted(near[:, near_qadr], period / 2))
                        target += self._offset(i, difference, noise=OFFSET_NOISE)
                L_extra.append(row)
                b.append(target)
                c.append((o.symmetry / o.symmetry_sigma) ** 2 * held**2)
        L = np.zeros((len(rows), nv))
        L[np.arange(len(rows)), rows] = 1.0
        if L_extra:
            L = np.vstack([L, np.array(L_extra)])
        q_dof = np.where(self._dof_qadr >= 0, q_t[np.maximum(self._dof_qadr, 0)], 0.0)
        return L, np.array(b), np.array(c), q_dof, mirror

    def _looking_ahead(self, gait, period: float) -> set:
        """The pairs whose far side may mirror the first pass's near side half a period later
        through a second pass's first half period: those of the limbs whose first pass agrees
        with that within LOOKAHEAD_AGREE (see there)."""
        if self._lookahead is None or self._lookahead[0] is not gait:
            poses = np.asarray(gait[1])
            n = min(math.ceil(period / 2), len(poses))
            worst: dict[str, float] = {}
            for i, (far_dof, near_qadr, _) in enumerate(self.pairs):
                if not self.model.dof_names[far_dof].endswith(FLEXIONS):
                    continue
                ahead = [float(shifted(poses[:, near_qadr], t + period / 2)) for t in range(n)]
                miss = poses[:n, self._dof_qadr[far_dof]] - np.array(ahead)
                rms = float(np.sqrt(np.mean(miss**2))) if n else 0.0
                worst[self._limb[i]] = max(worst.get(self._limb[i], 0.0), rms)
            agree = {i for i in range(len(self.pairs))
                     if worst.get(self._limb[i], 0.0) <= LOOKAHEAD_AGREE}  # fmt: skip
            self._lookahead = (gait, agree)
        return self._lookahead[1]

    def _offset(self, pair: int, difference: float, *, noise: float = 0.0) -> float:
        """The part of the start pose's ``difference`` (rad) between the sides that pair
        ``pair``'s mirror keeps (see MIRROR_OFFSET, OFFSET_NOISE and HELD_UNEQUALLY); a
        MIRROR_OFFSET pair's only where it passes ``noise`` (rad)."""
        if pair in self._offset_pairs:
            return difference if abs(difference) >= noise else 0.0
        if pair in self._unequal_pairs and abs(difference) >= UNEQUAL_MIN:
            return difference
        return 0.0

    def path_turn(self, history: list, q_t: np.ndarray) -> tuple[float, float, float]:
        """How far the body's path has turned since the run began, the share of the heading
        twists' prior that holds their headings now, and how far the start pose's pelvis was
        turned off its path (see HEADING_TWISTS).

        Returns
        -------
        turn : float
            The root's direction of travel over the last PATH_TIME seconds less its
            direction over the first (rad, -pi to pi); 0 until the path is that long.
        share : float
            TWIST_SHARE exp(-(off / TURN_FADE)^2), off the chest's heading in frame t (the yaw
            plus the waist's twist) less its start value turned by ``turn``: TWIST_SHARE while
            the chest faces along the path as it did at the start, fading out where it turns
            ahead of the path (a turn, or a yaw gone astray).
        swing : float
            The start frame's yaw less the path's direction over its first PATH_TIME seconds
            (so far, before that), modulo pi (a body may walk backwards), shrunk toward 0 by
            the doubt in that direction (PATH_NOISE); 0 beyond SWING_MAX.

        All three are 0 where the root moved slower than IN_PLACE_SPEED over the first or the
        last PATH_TIME seconds (a body in place has no path to turn with), and before that,
        until the root has moved for MOVE_TIME at that speed on average since the start.
        """
        k = max(2, int(round(PATH_TIME * self.fps)))
        if not self._twist_sign or not history or len(self._root_xy) != 2:
            return 0.0, 0.0, 0.0
        turn = 0.0
        if len(history) > k:
            first = history[k][self._root_xy] - history[0][self._root_xy]
            last = history[-1][self._root_xy] - history[-1 - k][self._root_xy]
            slowest = IN_PLACE_SPEED * k / self.fps
            if min(np.linalg.norm(first), np.linalg.norm(last)) < slowest:
                return 0.0, 0.0, 0.0
            turn = wrap_angle(math.atan2(last[1], last[0]) - math.atan2(first[1], first[0]))
        else:  # no turn yet; but a walker from the start, or a body in place?
            first = history[-1][self._root_xy] - history[0][self._root_xy]
            steps = len(history) - 1
            if (
                steps < max(2, round(MOVE_TIME * self.fps))
                or np.linalg.norm(first) < IN_PLACE_SPEED * steps / self.fps
            ):
                return 0.0, 0.0, 0.0
        swing = wrap_axis(float(history[0][self._yaw_qadr]) - math.atan2(first[1], first[0]))
        if abs(swing) > SWING_MAX:  # not a walker's swing
            swing = 0.0
        else:  # less the doubt in the direction of the path (see PATH_NOISE)
            doubt = math.atan2(PATH_NOISE, float(np.linalg.norm(first)))
            swing = math.copysign(max(0.0, abs(swing) - doubt), swing)
        chest = self._chest_qadr
        off = wrap_angle(float(np.sum(q_t[chest]) - np.sum(history[0][chest])) - turn)
        return turn, TWIST_SHARE * math.exp(-((off / TURN_FADE) ** 2)), swing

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
        hist = np.asarray(history[-round(GAIT_WINDOW * self.fps) :])
        if o.mirror == "auto" and self.stays_in_place(history, lags[0]):
            # Judged over the last two seconds: someone who stood and then walks off is a walker.
            return "copy", None
        period = None
        if len(history) > 2 * lags[0]:
            period = gait_period(hist[:, [p[1] for p in self.pairs]], min_lag=lags[0],
                                 max_lag=lags[1])  # fmt: skip
        if period:
            return "half-period", period
        if gait is not None:
            # A second pass: the period the first found. (Past the frame where it was found,
            # a history tracked again need not show it in every frame: the stairs at 320x240,
            # seed 1, mirrored anti-phase in 6 frames between half-period ones.)
            return "half-period", gait[0]
        # No period yet, in the time a walker's takes to show (1.2 periods): the swinging
        # joints. Later, a motion with no period is no gait to mirror.
        walks = (
            o.mirror == "auto"
            and len(self._root_xy) == 2
            and 3 < len(history) <= ANTI_PHASE_TIME * self.fps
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


def wrap_angle(angle: float) -> float:
    """``angle`` (rad) within -pi to pi."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def wrap_axis(angle: float) -> float:
    """``angle`` (rad) modulo pi, within -pi/2 to pi/2: the turn to the nearer end of an axis
    (a body may go forwards or backwards along it)."""
    return (angle + math.pi / 2) % math.pi - math.pi / 2
