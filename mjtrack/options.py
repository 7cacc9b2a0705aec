"""Tracking options and the per-frame log: what the tracker may be told, and what it reports."""

from __future__ import annotations

import dataclasses

#: Per-frame statuses, from best to worst.
STATUSES = ("ok", "degraded", "lost")
#: The named stages of a frame (see mjtrack.tracker), timed in FrameLog.stages.
STAGES = ("maps", "image", "solve", "integrate")
#: The finest smoothing sigma, pixels (TrackOptions.fine_sigma), and half of it where at most
#: FEW_PARAMS parameters are estimated (the paper's profiles have 6 or 7).
FINE_SIGMA = 1.0
FINE_SIGMA_FEW = 0.5
FEW_PARAMS = 9


@dataclasses.dataclass(frozen=True)
class TrackOptions:
    """Tracking options (keyword-only; the defaults work for walking at 30 fps).

    Attributes
    ----------
    samples : int
        Sample pixels per frame (at most).
    levels : int
        Smoothing scales, coarse to fine.
    coarse_fraction : float
        The coarsest smoothing sigma as a fraction of the limbs' width in pixels (METHOD.md: keep
        it below a third).
    fine_sigma : float or None
        The finest smoothing sigma, pixels. None (the default): FINE_SIGMA_FEW (half a pixel)
        where at most FEW_PARAMS parameters are estimated, as in the paper's profiles, else
        FINE_SIGMA (a pixel). With few parameters, each one well seen, the sharper scale pins
        them more exactly: the corner walk at 320x240 (7 parameters, seeds 0-3) drifted 0.3
        m in depth after its turn on three seeds, and goes 15.8/82.8/325.3/93.0 ->
        14.5/44.5/75.4/16.3 mm, and most other paper-profile runs go 10-50% lower (the corner
        at 640x480 over its four seeds 43.1 -> 35.0 mm, two of them a little higher). With
        the full profile it is not kept: the hidden far legs of the synthetic stairs and walks
        are lost more often (41 runs: 747 -> 1106 mm; with a fourth scale kept at a pixel,
        the stairs at 640x480 lose a run of 755 mm), though the motion capture clips gain.
    coarse_stride : int
        Each coarser scale uses every n-th row of the next finer one (its blurred neighbours
        say the same): 1 uses all rows at every scale.
    iterations : int
        Most iterations per scale.
    tolerance : float
        Stop iterating when the sum of squared differences falls by less than this fraction.
    coarse_tolerance : float
        ``tolerance`` at the coarser scales, which need only bring the estimate within the
        finest one's reach. On the notes' 20-run panel, 0.005 (against 0.001 at every scale)
        takes 10.9 iterations a frame rather than 13.0, the MPJPE sum 235.6 -> 232.8 mm and
        230 -> 229 frames past 10 degrees; 0.01 and 0.02 take 10.0 and 9.5, for 236.2 and
        235.8 mm and 230 and 264 frames.
    lam : float
        The regulariser lambda (5.2), grey levels: a deviation of sigma from the prediction costs
        as much as a residual of lambda grey levels on every pixel.
    prior_decay : float
        For rotations, the prior pulls toward the prediction times this: below 1, a turning
        rate the image does not confirm decays instead of carrying a past error forward.
    decay_translation : bool
        Decay translations too (a walker's speed persists, so by default they do not).
    sigma_rot, sigma_trans : float
        Expected deviation from the prediction: rad per frame and m per frame (the W of 5.2).
        A walker's knee and ankle change their rate by up to 10 degrees a frame from one
        frame to the next at 30 fps (at toe off and heel strike): at 0.05 rad the prediction
        held the procedural walkers' swinging knees and ankles back (frames past 10 degrees
        on the notes' 20-run panel 538 -> 278 at 0.1). ``mjtrack init`` writes 0.05 for real
        video, whose noisier images want the steadier prediction (the shared walk's mean IoU
        0.817 at 0.05, 0.808 at 0.1).
    predict : bool
        Predict the velocities as the previous frame's (5.2); otherwise predict zero.
    iterate : bool
        Iterate (5.3); otherwise one step per scale.
    equalize : bool
        Equalise the constraints of the parts (5.1).
    huber : float
        Huber threshold in robust standard deviations; 0 for plain least squares.
    proximal_first : str
        "auto" (first frame, and after a jump in the residual), "always" or "never".
    jump : float
        A residual this many times its running level counts as a jump.
    residual_floor : float
        The running level is at least this, grey levels (a still scene has zero residual).
    stop_rise : float
        With more than the paper's few parameters, a frame whose residual is this many times
        its running level (and not already solved again proximal-first after a jump) is
        solved again with the distal links the camera sees (knees, elbows, ankles) predicted
        to stop rather than to go on at the last frame's velocity. The re-solve is taken
        where its robust mean squared difference is under ``tracker.STOP_GAIN`` (0.92) times
        the first solve's and the start frame's print shows no worse. A knee that stops
        bending and straightens (a step down a stair) otherwise leaves the capture range the
        way the prediction goes. 0 for none.
    ranges : str
        How a step keeps the joints in their ranges: "clip" (the step is solved without them
        and the pose clipped to them afterwards) or "bound" (the step is solved within them,
        :func:`mjtrack.solve.bounded_step`: a joint held at its limit, the others make up for
        it). ``mjtrack init`` writes "bound" for real video, where the silhouette and
        keypoint rows tie the others to the person; on frame-to-frame rows alone the others'
        making up for a leg on the wrong part of the image carried the root away (the
        synthetic stairs, `full`: 26 -> 265 mm on one seed of four at 320x240).
    range_slack : float
        A frame is degraded when the rows push a joint more than this (rad or m) past its
        range: its step would take it there (with ``ranges = "bound"``, the step solved
        without that joint's bound).
    degraded_support, lost_support, lost_frames : float, float, int
        A frame whose support (FrameLog.support) is below ``degraded_support`` is degraded;
        below ``lost_support`` for ``lost_frames`` frames in a row, tracking is lost.
    maps : str
        "raycast" (mj_multiRay) or "render" (one OpenGL pass).
    map_stride : int
        Ray cast every n-th pixel (0: by the image scale, one ray per pixel at 320x240, every
        2nd at 640x480).
    cond_warn : float
        Warn when the condition number passes this.
    pose_prior, pose_sigma, ankle_sigma, pitch_sigma : float
        A prior toward the start (or neutral) pose on the rotations a side view sees least
        (abduction, twist, lateral bend, root pitch and roll, and the ankles; the root's
        pitch not while the body stays in place, see ``priors.FREE_IN_PLACE``): lambda in grey
        levels and sigma in rad (ankle_sigma for the ankles: loose, since the foot shows
        enough to be seen where it moves: the procedural stairs' near ankle, which swings from
        -27 to 25 degrees, was held 20 degrees off the truth at 0.6 rad; pitch_sigma for the
        root's pitch: tight, since a walker's pelvis tilts a few degrees and its few pixels
        hardly show it, while the waist and the hips can bend to undo it. At 0.3 the
        procedural stairs at 320x240, seed 3, pitched the pelvis 30-67 degrees forward with
        the chest bent back and lost the body from frame 245 (53.4 mm); at 0.1 it gives 9.7.
        Over the procedural suite, ``full``, seeds 0-3 at two row shuffles, 0.3 / 0.15 / 0.1
        give 51.5 / 47.5 / 47.1 mm summed over rows and 230 / 187 / 157 frames past 10
        degrees; the mocap bench 675.4 / 681.9 / 684.8 mm and 1008.5 / 999 / 993.5 frames.
        ``mjtrack init`` writes 0.3 for real video, see ``init.PITCH_SIGMA``).
    pose_centre : str
        Where that prior pulls: "start" (the start frame's values: what the camera does not
        see keeps its aligned pose; real motion holds a twisted hip or an abducted arm) or
        "zero" (the neutral pose).
    twist_heading : bool
        With ``pose_centre = "start"`` and the yaw and the twists estimated, for a body that
        moves from the start: half that prior holds the waist's and the hips' twists in the
        world, the yaw plus each twist (the chest's and each thigh's heading) at its start
        value turned as the root's path turns, so that the pelvis may swing under them as a
        walker's does; the other half holds the twists at their start values with the pelvis
        turned to face along its path (see :mod:`mjtrack.priors`). False: all of it at their
        start values (the CMU walk 35.2 mm with it, 40.8 without; the CMU run 40.9 and 41.0,
        with noise 37.1 and 42.5; the procedural walks, whose pelvis does not swing, a little
        worse).
    symmetry, symmetry_sigma : float
        The prior that pulls hidden far-side limbs toward the near side's mirror image
        (lambda in grey levels, sigma in rad), weighted by how hidden the limb is; 0 for none.
    mirror : str
        How hidden far-side limbs follow the near side: "half-period" (walking: the near
        side half a gait period earlier, once the period shows in the series), "copy" (both
        sides alike, as in standing up), "auto" (copy when the body stays in place, see
        :func:`mjtrack.symmetry.in_place`; else half-period once the motion shows a period,
        and before that, while the body travels, the swinging joints (hips, shoulders,
        elbows) mirrored about the start pose: far plus near as in the start frame) or
        "none".
    rewind : bool
        When a walker's gait period first shows in a run, track the run's frames so far
        again with the period known from its start frame: before the period showed, only the
        swinging joints were mirrored, and only about the start pose; in the second pass
        every hidden far-side joint follows the near side half a period apart (through the
        first half period, the first pass's near side half a period later, for each limb
        whose first pass was in step with that: see ``priors.LOOKAHEAD_AGREE``), and the period
        stays known for the rest of the run (where the history does not show it). Those frames,
        about 1.2 gait periods, are tracked twice; their logs count both passes' time.
    reanchor : float
        Once the body has turned about the vertical by more than this (rad) since the
        anchor's reference frame and has held its heading for a third of a second, in a
        frame tracked "ok", that frame becomes the reference: after a turn the camera sees
        the start frame's print from another side (the corner walk's depth drifted 30-50 mm
        after its turn without it). Only where every joint is estimated (``full``). 0 for
        the start frame only.
    heading, heading_sigma : float
        The prior that turns the body to face along the way it has moved lately (through
        stops and reversals), forwards or backwards (lambda in grey levels, sigma in rad; see
        :class:`mjtrack.priors.PosePriors`); 0 for none.
        ``mjtrack init`` writes 4 for real video.
    floor : float
        The prior that keeps the feet (their heel and toe sites) out of the floor while the
        body stays in place (standing up, squatting, jumping: see
        :func:`mjtrack.symmetry.in_place`), and throughout where the person's pixels are
        known (``silhouette`` > 0 with masks), one-sided: lambda in grey levels per
        ``FLOOR_SIGMA`` (1 cm) that a foot sinks deeper than ``FLOOR_SLACK`` (1 cm); 0 for
        none. The floor is the plane z = 0, where ``mjtrack synth`` and ``mjtrack init`` put
        it, or the start pose's lowest foot point where that is lower. Feet planted for long
        hold the body's height and depth, which a side view sees poorly. With the silhouette
        rows holding the legs, a foot through the floor is the whole body slipping along the
        camera's rays, and the floor holds it. A walker or a runner tracked from brightness
        alone has the far foot held, where the far leg is estimated: it shows past the near
        leg, whose motion its pixels mix with, and the image turned the procedural walk's
        far ankle 20 degrees toe-down through the floor at heel strike (seed 2, 320x240).
        Its near foot is not: the image places it, and where the legs are mistaken, the
        floor makes them mistaken differently (with both feet held, the procedural corner at
        640x480 went from 0 to 21 frames past 10 degrees).
    contact : float
        The prior that holds the lowest of the feet's points (heels and toes) on the floor,
        two-sided, where both ankles are estimated (``full``) and the person's pixels are not
        known (tracking from brightness alone): lambda in grey levels per ``CONTACT_SIGMA``
        (1 cm), faded as that point rises, times exp(-(h / ``CONTACT_FADE``)^2) for h m above
        the floor, so that a runner's or a jumper's flight lets go; 0 for none. Someone
        stands on the floor, and a foot there ties the body's height and depth, which a
        single camera sees least, to the floor where the image shows the foot (the
        procedural corner at 320x240, seed 3: 21.3 -> 18.5 mm, 26 -> 15 frames past 10
        degrees; the procedural ``full`` suite at seeds 0-3 and two row shuffles 47.1 -> 46.1
        mm, 157 -> 143 frames past 10 degrees; the mocap suite 684.8 -> 674.9 mm, both lower
        at each shuffle). With silhouette rows it is off: there the floor (``floor``) holds
        both feet already, and real video lost IoU with it (the shared run 0.772 -> 0.765).
        Without the ankles (the paper's profiles) the lowest point may be a foot whose pose
        is a guess, and the prior cost the paper's walk and corner their 2-degree bound in
        the tests.
    hold_hidden : bool
        A part more than half hidden has its predicted velocity damped toward zero (fully when
        it is wholly hidden): what the camera does not see keeps its pose.
    anchor : float
        Weight of the rows that compare with the start frame's appearance of the body (the
        anchor, see :meth:`Tracker.set_reference`) against the frame-to-frame rows; 0 for the
        paper's frame-to-frame tracking alone.
    silhouette, silhouette_gain, silhouette_samples, off_person : float, float, int, float
        With the person's pixels known (a fixed camera's foreground): the weight of the rows
        that draw the model's outline onto the person's, their gain (grey levels per pixel of
        misfit), how many, and the weight left to brightness rows that fall off the person.
        Off (0) unless the settings ask: ``mjtrack init`` writes 1 (real video, where the
        clothes often show little texture); a person who stays in one place is part of the
        median background, and then the rows mislead (the chair sequence).
    contour : float
        Weight of the contour rows (the person's outline drawn to the model's nearest outline
        point, see :meth:`Tracker._contour`) relative to the silhouette rows: they pull a limb
        over to where the person's is, but tie ambiguously where limbs cross.
    keypoints : float
        With a keypoint detector (``[sequence] keypoints = "mediapipe"``): the weight of the
        rows that draw the model's sites (shoulders, elbows, wrists, hips, knees, ankles,
        heels, toes) to the detector's 2-D keypoints, as the contour rows are weighted (the
        misfit in pixels times ``silhouette_gain``); 0 for none. The detector's keypoints
        miss by 2-7 pixels, so a high weight costs where the brightness says more: on a
        synthetic walk (MediaPipe on the rendered body, 320x240) 0, 0.3 and 1 give 11.3, 13.7
        and 23.6 mm. ``mjtrack init`` writes 3 for real video (``mjtrack.init.KEYPOINTS``): a
        runner's near arm overlapped by the far one's mirror image is held to its keypoints.
    refine : int
        With silhouette rows on: passes (0 to 2, at steps of 3 degrees and 1 cm, then half
        that) of the silhouette refinement after each frame's solve (see
        :meth:`Tracker._refine`); 0 for none. ``mjtrack init`` writes 2 for real video, where
        the model and the person differ in shape; the default is 0, because on synthetic
        frames (the model's own shape) it buys a little overlap for a little 3-D accuracy.
    occlusion_margin : int
        Limb pixels within this many map grid steps of a part in front of them are not
        sampled: they mix with the occluder as soon as the model is a little off, and dragged
        a leg behind the other along with it; 0 keeps them.
    moving_background : bool
        With a fixed camera: leave out the brightness and anchor rows near the model's outline
        where the background beside it moves between the two frames (see
        :mod:`mjtrack.clutter`): through the smoothing they see that motion too, and drag the
        model along with it.
    visible_next : bool
        Leave out the sample and anchor points that the model, moved by the prediction,
        hides in frame t+1 (a far shin that passes behind the near one, a trunk point behind
        a swinging arm): frame t+1 shows another part there, whose brightness would pull the
        point's part along (see :meth:`Tracker._seen_next`). Only where every joint is
        estimated (``full``): with fewer, the parts not estimated keep their start pose, and
        what the model hides is not what the person does (the corner walk's ``corner``
        profile, 320x240, seeds 0-3: MPJPE 142 -> 229 mm).
    anchor_samples : int
        Anchor rows per frame (at most).
    anchor_depth_tol : float
        An anchor point counts as seen when its depth is within this of the depth map, m.
    anchor_squeeze : float
        ... and, on the trunk of a body that has turned (by 20 degrees or more about the
        vertical, see ``tracker.ANCHOR_TURN``), while the camera sees its surface no more than
        this fraction more or less foreshortened than in the start frame (a turned face looks
        different);
        0 keeps every anchor (``mjtrack init`` writes 0 for real video).
    reacquire : bool
        Where a knee or elbow comes back into view after being hidden, search its angle for
        where its anchors (the start frame's appearance) match best (see
        :meth:`Tracker._reacquire`); needs ``anchor`` on.
    find_limbs : bool
        Where a leg's start-frame print no longer shows where the model has it (it has slipped
        off the person), search its hip flexion and knee over their ranges for where the
        print shows best (see :meth:`Tracker._find_limbs`); needs ``anchor`` on.
    seed_step, seed_range : float, int
        The grid tried for each distal link's velocity when the start is poor: ``seed_range``
        steps of ``seed_step`` rad per frame either side of the estimate.
    seed : int
        Seeds the choice of sample pixels (tracking is deterministic).
    """

    samples: int = 2000
    levels: int = 3
    coarse_fraction: float = 0.3
    fine_sigma: float | None = None
    coarse_stride: int = 1
    iterations: int = 8
    tolerance: float = 1e-3
    coarse_tolerance: float = 5e-3
    lam: float = 0.5
    prior_decay: float = 0.8
    decay_translation: bool = False
    sigma_rot: float = 0.1
    sigma_trans: float = 0.02
    predict: bool = True
    iterate: bool = True
    equalize: bool = True
    huber: float = 1.345
    proximal_first: str = "auto"
    jump: float = 2.5
    residual_floor: float = 2.0
    stop_rise: float = 1.2
    ranges: str = "clip"
    range_slack: float = 0.1
    degraded_support: float = 0.5
    lost_support: float = 0.3
    lost_frames: int = 3
    maps: str = "raycast"
    map_stride: int = 0
    cond_warn: float = 1e4
    pose_prior: float = 2.0
    pose_sigma: float = 0.3
    pose_centre: str = "start"
    twist_heading: bool = True
    ankle_sigma: float = 3.0
    pitch_sigma: float = 0.1
    symmetry: float = 2.0
    mirror: str = "auto"
    hold_hidden: bool = False
    rewind: bool = True
    reanchor: float = 0.7
    heading: float = 0.0
    heading_sigma: float = 0.3
    floor: float = 2.0
    contact: float = 0.5
    symmetry_sigma: float = 0.1
    anchor: float = 0.5
    silhouette: float = 0.0
    silhouette_gain: float = 4.0
    silhouette_samples: int = 600
    off_person: float = 0.1
    contour: float = 0.3
    keypoints: float = 0.3
    occlusion_margin: int = 2
    moving_background: bool = True
    visible_next: bool = True
    refine: int = 0
    anchor_samples: int = 1000
    anchor_depth_tol: float = 0.02
    anchor_squeeze: float = 0.2
    reacquire: bool = True
    find_limbs: bool = True
    seed_step: float = 0.06
    seed_range: int = 8
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class FrameLog:
    """What the tracker did for one frame.

    Attributes
    ----------
    frame : int
        The frame whose pose was estimated.
    residual : float
        RMS brightness difference after convergence at the finest scale, grey levels.
    iterations : int
        Iterations over all scales.
    cond : float
        Condition number of the final system.
    status : str
        "ok", "degraded" or "lost".
    ms : float
        Wall time, milliseconds.
    samples : int
        Sample pixels used.
    clipped : bool
        The step hit a joint range.
    proximal : bool
        The proximal-first solve was used.
    stages : dict of str to float
        Milliseconds per stage.
    support : float
        How well the image supports the model, 0 to 1: where the person's pixels are known (a
        fixed camera), the IoU of the model's silhouette with them; else the correlation of
        the start frame's surface pattern with the image where the model shows it now.
    """

    frame: int
    residual: float
    iterations: int
    cond: float
    status: str
    ms: float
    samples: int
    clipped: bool
    proximal: bool
    stages: dict
    support: float = 1.0
