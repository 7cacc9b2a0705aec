"""The estimator on two frames: a known motion is recovered, each part of Sections 2 to 5."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from mjtrack.body import BodySize
from mjtrack.camera import Camera
from mjtrack.images import smoothed_stack, to_gray
from mjtrack.motions import Motion
from mjtrack.params import resolve
from mjtrack.tracker import Tracker, TrackOptions


@pytest.fixture(scope="module")
def scene():
    from mjtrack.render import SceneRenderer
    from mjtrack.synth import scene_model

    m = scene_model(
        BodySize.from_height(),
        Motion("walk", np.zeros((1, 1)), "fixed", {}, "walk", root=np.zeros((1, 3))),
        seed=0,
    )
    cam = Camera.look_at([1.2, -2.6, 1.2], [0, 0, 0.95], width=320, height=240, fovy=45)
    r = SceneRenderer(m, cam.width, cam.height, shadows=False)
    d = mujoco.MjData(m)

    def render(q):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        return to_gray(r.render(d, cam))

    yield render, cam
    r.close()


MOTION = {
    "root_forward": 0.012,
    "root_z": -0.004,
    "right_shoulder_flex": 0.04,
    "right_elbow": 0.05,
    "right_hip_flex": 0.035,
    "right_knee": -0.05,
}


def two_frames(body_model, scene, pset, velocity):
    render, cam = scene
    q0 = body_model.qpos_from_named(
        {
            "root_z": 0.9,
            "right_hip_flex": 15,
            "right_knee": 30,
            "right_elbow": 25,
            "left_hip_flex": -10,
        },
        degrees=True,
    )
    v = np.array([velocity.get(n, 0.0) for n in pset.names])
    q1 = q0.copy()
    mujoco.mj_integratePos(body_model.model, q1, pset.basis(body_model, q0) @ v, 1.0)
    return q0, q1, v, render(q0), render(q1), cam


@pytest.mark.parametrize("predict", [False, True])
def test_known_motion_is_recovered_from_two_frames(body_model, scene, predict):
    pset = resolve(body_model, "walk", side="right")
    q0, q1, v, img0, img1, cam = two_frames(body_model, scene, pset, MOTION)
    tracker = Tracker(body_model, pset)
    pred = v * 0.7 if predict else None  # a prediction that is off by 30%
    q_est, v_est, log = tracker.step(0, q0, (img0, img1), (cam, cam), pred, keys=(0, 1))
    err = v_est - v
    ang = pset.angular
    assert np.degrees(np.abs(err[ang])).max() < 0.3, dict(
        zip(pset.names, np.degrees(err), strict=True)
    )
    assert np.abs(err[~ang]).max() < 2e-3  # m
    assert log.status == "ok" and log.iterations >= 2 and log.residual < 5


def test_no_motion_gives_no_motion(body_model, scene):
    pset = resolve(body_model, "walk", side="right")
    q0, _, _, img0, _, cam = two_frames(body_model, scene, pset, {})
    _, v_est, _ = Tracker(body_model, pset).step(0, q0, (img0, img0), (cam, cam), None, keys=(0, 0))
    np.testing.assert_allclose(v_est, 0, atol=1e-4)


def errors_by_options(body_model, scene, motion, variants):
    pset = resolve(body_model, "walk", side="right")
    q0, _, v, img0, img1, cam = two_frames(body_model, scene, pset, motion)
    errs = {}
    for name, opts in variants.items():
        t = Tracker(body_model, pset, options=TrackOptions(**opts))
        _, v_est, _ = t.step(0, q0, (img0, img1), (cam, cam), None, keys=(0, 1))
        errs[name] = np.abs(np.degrees(v_est - v)[pset.angular]).max()
    return errs


def test_iterating_and_coarse_to_fine_beat_one_step(body_model, scene):
    """One Gauss-Newton step at one scale (the paper without 5.3) is less exact."""
    errs = errors_by_options(
        body_model,
        scene,
        MOTION,
        {
            "iterate": {"proximal_first": "never"},
            "one step": {"iterate": False, "levels": 1, "proximal_first": "never"},
        },
    )
    assert errs["iterate"] < 0.3, errs
    assert errs["one step"] > 2 * errs["iterate"], errs


def test_the_coarse_scales_stop_sooner_and_the_finest_keeps_the_accuracy(body_model, scene):
    """coarse_tolerance ends the coarser scales' iterations sooner; the finest scale, still at
    ``tolerance``, recovers the motion as exactly."""
    pset = resolve(body_model, "walk", side="right")
    q0, _, v, img0, img1, cam = two_frames(body_model, scene, pset, MOTION)
    iterations, errors = {}, {}
    for coarse in (1e-3, 0.5):
        opts = TrackOptions(proximal_first="never", coarse_tolerance=coarse)
        _, v_est, log = Tracker(body_model, pset, options=opts).step(
            0, q0, (img0, img1), (cam, cam), None, keys=(0, 1)
        )
        iterations[coarse] = log.iterations
        errors[coarse] = np.abs(np.degrees(v_est - v)[pset.angular]).max()
    assert iterations[0.5] < iterations[1e-3], iterations
    assert max(errors.values()) < 0.3, errors


def test_proximal_first_finds_large_distal_motion(body_model, scene):
    """With no prediction, forearm and shin moving far fall into a wrong solution (METHOD.md);
    solving the proximal links first and searching the distal ones recovers them."""
    big = {k: 5 * x for k, x in MOTION.items()}
    errs = errors_by_options(
        body_model, scene, big, {"auto": {}, "never": {"proximal_first": "never"}}
    )
    assert errs["auto"] < 2.0, errs
    assert errs["never"] > 5.0, errs


@pytest.mark.parametrize("reacquire", [True, False])
def test_a_link_back_in_view_is_found_where_its_start_print_is(body_model, scene, reacquire):
    """A shin that comes out from behind the other leg 25 degrees off: the frame-to-frame rows
    sample the image where the model has it, so they hold it there; the re-acquisition
    search finds the angle where frame t+1 shows the start frame's print of it."""
    pset = resolve(body_model, "walk", side="right")
    render, cam = scene
    q0, _, _, img0, _, _ = two_frames(body_model, scene, pset, {})
    knee = body_model.model.joint("right_knee").qposadr[0]
    wrong = q0.copy()
    wrong[knee] += math.radians(25)
    tracker = Tracker(body_model, pset, options=TrackOptions(reacquire=reacquire))
    tracker.begin(img0, q0, cam)  # the start frame, aligned
    tracker._was_hidden[:] = True  # every link was hidden
    zero = np.zeros(len(pset))
    q1, _, _ = tracker.step(1, wrong, (img0, img0), (cam, cam), zero, keys=(0, 0))
    err = abs(math.degrees(q1[knee] - q0[knee]))
    if reacquire:
        assert err < 4.0, err
    else:
        assert err > 15.0, err


@pytest.mark.parametrize("find_limbs", [True, False])
def test_a_leg_off_the_person_is_found_where_its_start_print_is(body_model, scene, find_limbs):
    """The near leg's hip 40 degrees and knee 30 degrees off, at their ranges' ends (a leg
    caught on the background): frame t+1 does not show its start print there, and the
    search over the hip and knee finds where it does."""
    pset = resolve(body_model, "walk", side="right")
    q0, _, _, img0, _, cam = two_frames(body_model, scene, pset, {})
    hip, knee = (body_model.model.joint(n).qposadr[0] for n in ("right_hip_flex", "right_knee"))
    wrong = q0.copy()
    wrong[hip] -= math.radians(40)
    wrong[knee] -= math.radians(30)
    body_model.clip_to_range(wrong)
    options = TrackOptions(find_limbs=find_limbs, reacquire=False)
    tracker = Tracker(body_model, pset, options=options)
    tracker.begin(img0, q0, cam)  # the start frame, aligned
    zero = np.zeros(len(pset))
    q1, _, _ = tracker.step(1, wrong, (img0, img0), (cam, cam), zero, keys=(0, 0))
    err = max(abs(math.degrees(q1[a] - q0[a])) for a in (hip, knee))
    if find_limbs:
        assert err < 4.0, err
    else:
        assert err > 15.0, err


@pytest.mark.parametrize("knee_off", [60, 80])
def test_a_leg_with_its_thigh_in_place_and_its_shin_off_is_searched_for(
    body_model, scene, knee_off
):
    """The near knee folded far off (toward its range's end) with the thigh where it is: the
    thigh's print shows, the shin's does not. Scored by the lower of the two (LIMB_SEEN),
    the leg is searched for and its knee found; pooled over the leg's points, or averaged
    over the two, the thigh's print hid the shin's and the leg was not searched for."""
    pset = resolve(body_model, "walk", side="right")
    q0, _, _, img0, _, cam = two_frames(body_model, scene, pset, {})
    knee = body_model.model.joint("right_knee").qposadr[0]
    wrong = q0.copy()
    wrong[knee] += math.radians(knee_off)
    body_model.clip_to_range(wrong)
    tracker = Tracker(body_model, pset, options=TrackOptions(reacquire=False))
    tracker.begin(img0, q0, cam)  # the start frame, aligned
    zero = np.zeros(len(pset))
    q1, _, _ = tracker.step(1, wrong, (img0, img0), (cam, cam), zero, keys=(0, 0))
    assert abs(math.degrees(q1[knee] - q0[knee])) < 4.0, math.degrees(q1[knee] - q0[knee])


def test_a_leg_that_shows_its_print_near_where_it_is_is_not_searched_for(
    body_model, scene, monkeypatch
):
    """The search over a leg's hip and knee is made only where some pose could show its
    print LIMB_GAIN better than near the current one: with the leg where it is (its print
    shows with a correlation near 1) and the lost threshold raised so that the search is
    entered, the leg is kept after the look at its pose alone (there the print shows better
    than 1 - LIMB_GAIN, so no pose can beat it by LIMB_GAIN), not the grid's hundreds."""
    pset = resolve(body_model, "walk", side="right")
    q0, _, _, img0, _, cam = two_frames(body_model, scene, pset, {})
    monkeypatch.setattr("mjtrack.search.LIMB_LOST", 1.01)  # "lost" wherever it is
    tracker = Tracker(body_model, pset, options=TrackOptions(reacquire=False))
    tracker.begin(img0, q0, cam)
    scored = []  # the poses scored
    matches = tracker._print_matches
    monkeypatch.setattr(tracker, "_print_matches",
                        lambda qs, *a: scored.extend(qs) or matches(qs, *a))  # fmt: skip
    zero = np.zeros(len(pset))
    q1, _, _ = tracker.step(1, q0, (img0, img0), (cam, cam), zero, keys=(0, 0))
    n_legs = len(tracker._limb_pairs)
    # Per leg: the look where the model has it, and the one at its pose at the finest scale.
    assert len(scored) == n_legs * 2, len(scored)
    assert not any(tracker._leg_off), tracker._leg_off
    assert np.abs(q1 - q0).max() < math.radians(1.0)


def test_the_print_of_many_poses_is_scored_as_each_pose_alone(body_model, scene):
    """LimbSearch._print_matches, which scores a search's poses at once, gives for each pose
    the lowest of its parts' normalised cross-correlations over the points seen there (parts
    seen at fewer than REACQUIRE_POINTS points left out; -1 where none is left), and the count
    of points seen."""
    from mjtrack.images import bilinear
    from mjtrack.search import REACQUIRE_POINTS

    pset = resolve(body_model, "walk", side="right")
    q0, _, _, img0, img1, cam = two_frames(body_model, scene, pset, {"right_knee": 0.05})
    tracker = Tracker(body_model, pset, options=TrackOptions())
    tracker.begin(img0, q0, cam)
    m = body_model.model
    thigh, shin = m.body("right_thigh").id, m.body("right_shin").id
    rows = np.flatnonzero(np.isin(tracker._ref.bodies, tracker._subtree[thigh]))
    ref = tracker._ref.subset(rows)
    parts = np.isin(ref.bodies, tracker._subtree[shin]).astype(int)
    values = tracker._print_values(1.5)[rows]
    stack = smoothed_stack(to_gray(img1), 1.5)
    hip, knee = (m.jnt_qposadr[body_model.joint_id(n)] for n in ("right_hip_flex", "right_knee"))
    qs = np.repeat(q0[None], 9, axis=0)
    qs[:, hip] += np.linspace(-1.2, 1.2, 9)
    qs[:, knee] += np.linspace(0.0, 1.4, 9)
    qs[0] = q0  # the leg where it is (0.05 rad from frame 1's)
    qs[8, :3] += [0.0, 0.0, 5.0]  # out of view

    def ncc(a, b):
        a, b = a - a.mean(), b - b.mean()
        return np.sum(a * b) / (np.sqrt(np.sum(a * a) * np.sum(b * b)) + 1e-9)

    got = tracker._print_matches(qs, ref, cam, stack, values, parts)
    whole = tracker._print_matches(qs, ref, cam, stack, values)
    for q, (score, n), (score_whole, n_whole) in zip(qs, got, whole, strict=True):
        uv, ok = tracker._seen_at_pose(ref, q, cam)
        assert n == n_whole == ok.sum()
        b = bilinear(stack, uv[ok])[0][:, 0] if ok.any() else np.zeros(0)
        a, labels = values[ok], parts[ok]
        each = [ncc(a[labels == k], b[labels == k]) for k in (0, 1)
                if np.sum(labels == k) >= REACQUIRE_POINTS]  # fmt: skip
        # (The print is float32: summed in float64 the correlations agree to about 1e-8.)
        assert score == pytest.approx(min(each) if each else -1.0, abs=1e-6)
        enough = ok.sum() >= REACQUIRE_POINTS
        assert score_whole == pytest.approx(ncc(a, b) if enough else -1.0, abs=1e-6)
    scores = [s for s, _ in got]
    assert got[8] == (-1.0, 0) and scores[0] > 0.7 and max(scores[1:]) < scores[0] - 0.3


def test_a_jump_is_a_residual_far_above_its_level_or_a_sudden_rise_above_it(body_model):
    """The residual against its running level: TrackOptions.jump times it is a jump, and so is
    SUDDEN_JUMP[0] times it where it also rose SUDDEN_JUMP[1] times since the last frame
    tracked "ok"; a slow climb to the same height is not, nor is anything before a level."""
    from mjtrack.tracker import SUDDEN_JUMP

    pset = resolve(body_model, "walk", side="right")
    tracker = Tracker(body_model, pset, options=TrackOptions(jump=2.5))
    level = 3.0
    high, rise = SUDDEN_JUMP[0] * level, SUDDEN_JUMP[1]
    tracker._residual_level = [level] * 10  # steady, then a sudden rise
    assert tracker._jumped(2.5 * level * 1.01, level)
    assert tracker._jumped(high * 1.01, level)
    assert not tracker._jumped(high * 0.99, level)
    tracker._residual_level[-1] = high * 1.01 / rise * 1.01  # climbed there over frames
    assert not tracker._jumped(high * 1.01, level)
    assert tracker._jumped(2.5 * level * 1.01, level)
    assert not tracker._jumped(100.0, None)
    # With every joint estimated, only the first rule (SUDDEN_JUMP's note says why).
    full = Tracker(body_model, resolve(body_model, "full", side="right"),
                   options=TrackOptions(jump=2.5))  # fmt: skip
    full._residual_level = [level] * 10
    assert not full._jumped(high * 1.01, level)
    assert full._jumped(2.5 * level * 1.01, level)


@pytest.mark.parametrize("given", ["keypoints", "swapped", "none"])
def test_keypoints_draw_a_misplaced_arm_to_them(body_model, scene, given):
    """The near arm's shoulder 35 degrees and elbow 30 degrees off, on a frame pair that does
    not move: the brightness rows hold the arm where it is, and a detector's 2-D keypoints
    at the true sites draw it back. A detector that swaps the person's left and right
    limbs (as one often does in a side view) gives the same pull."""
    pset = resolve(body_model, "side", side="right")
    q0, _, _, img0, _, cam = two_frames(body_model, scene, pset, {})
    names = ("right_shoulder_flex", "right_elbow")
    adr = [body_model.model.joint(n).qposadr[0] for n in names]
    wrong = q0.copy()
    wrong[adr[0]] += math.radians(35)
    wrong[adr[1]] += math.radians(30)
    body_model.clip_to_range(wrong)
    sites = list(body_model.site_names)
    truth = np.column_stack([cam.project(body_model.kinematics(q0).site_xpos),
                             np.ones(len(sites))])  # fmt: skip
    truth[sites.index("head")] = np.nan  # (a site no detector gives)
    if given == "swapped":  # the limbs below the shoulders and hips, left for right
        other = [s.replace("left_", "R_").replace("right_", "left_").replace("R_", "right_")
                 if not s.endswith(("shoulder", "hip")) else s for s in sites]  # fmt: skip
        truth = truth[[sites.index(s) for s in other]]
    keypoints = None if given == "none" else (lambda frame: truth)
    options = TrackOptions(keypoints=1.0, reacquire=False, find_limbs=False)
    tracker = Tracker(body_model, pset, options=options, keypoints=keypoints)
    tracker.begin(img0, q0, cam)
    q1 = wrong
    for _ in range(3):
        q1, _, _ = tracker.step(1, q1, (img0, img0), (cam, cam), np.zeros(len(pset)),
                                keys=(0, 0))  # fmt: skip
    err = max(abs(math.degrees(q1[a] - q0[a])) for a in adr)
    print(
        {k: round(v, 1) for k, v in body_model.named(q1 - q0, degrees=True).items() if abs(v) > 0.5}
    )
    if given == "none":
        assert err > 25.0, err
    else:  # (the rest is the waist's and the shoulder's other axes, which the 2-D sites
        # leave free to trade against these)
        assert err < 10.0, err


def wiped_leg(body_model, scene):
    """Two frames of the walker, the near leg's print wiped out of the second (noise where
    its shin and foot are): (pset, q0, img0, img1, cam)."""
    pset = resolve(body_model, "walk", side="right")
    q0, _, _, img0, _, cam = two_frames(body_model, scene, pset, {})
    d = body_model.kinematics(q0)
    uv = cam.project(np.array([d.site_xpos[body_model.site_names.index(n)]
                               for n in ("right_knee", "right_ankle", "right_toe")]))  # fmt: skip
    (u0, v0), (u1, v1) = uv.min(axis=0).astype(int) - 12, uv.max(axis=0).astype(int) + 12
    img1 = img0.copy()
    rng = np.random.default_rng(0)
    img1[v0:v1, u0:u1] = rng.uniform(0, 255, (v1 - v0, u1 - u0)).astype(img1.dtype)
    return pset, q0, img0, img1, cam


def test_points_another_part_hides_in_the_next_frame_are_left_out(body_model, scene):
    """The near arm swings down in front of the trunk's side between frames t and t+1: the
    trunk points it covers at the predicted pose are left out, and the points frame t+1
    still shows are kept (judged by a separate render of the predicted pose)."""
    from mjtrack.maps import RenderMaps

    render, cam = scene
    q0 = body_model.qpos_from_named({"root_z": 0.93, "right_shoulder_flex": 80}, degrees=True)
    q1 = body_model.qpos_from_named({"root_z": 0.93, "right_shoulder_flex": 5}, degrees=True)
    tracker = Tracker(body_model, resolve(body_model, "full"))
    d0 = body_model.kinematics(q0, mujoco.MjData(body_model.model))
    samples = tracker._pick(tracker._maps_at(d0, cam), d0, cam, None, (0,))
    kept, anchors = tracker._seen_next(samples, None, q1, cam)
    assert anchors is None
    d1 = body_model.kinematics(q1, mujoco.MjData(body_model.model))
    r = RenderMaps(body_model, cam.width, cam.height)
    try:
        shown, _ = r(d1, cam).lookup(cam.project(samples.posed(d1)[0]))
    finally:
        r.close()
    arm = [body_model.body_names.index(f"right_{s}") for s in ("upper_arm", "forearm")]
    trunk = np.isin(samples.bodies, [body_model.body_names.index(n) for n in ("pelvis", "chest")])
    covered = trunk & np.isin(shown, arm)
    own = shown == samples.bodies
    # (a sample is known by its pixel in frame t: one sample a pixel)
    is_kept = np.isin(samples.uv.view(complex).ravel(), kept.uv.view(complex).ravel())
    assert covered.sum() > 100, covered.sum()
    assert np.mean(is_kept[covered]) < 0.05
    assert np.mean(is_kept[own]) > 0.97
    # A prediction that hides most points (the body 5 m to the side, out of view) is taken
    # for one far off: the set is kept whole.
    away = q1.copy()
    away[body_model.model.jnt_qposadr[body_model.joint_id("root_x")]] += 5.0
    assert len(tracker._seen_next(samples, None, away, cam)[0]) == len(samples)
    # A step predicted to move so samples fewer rows, unless visible_next is off.
    pset = resolve(body_model, "full")
    dq = np.zeros(body_model.nv)
    mujoco.mj_differentiatePos(body_model.model, dq, 1.0, q0, q1)
    pred = pset.velocity(body_model, q0, dq)
    rows = {}
    for on in (True, False):
        t = Tracker(body_model, pset, options=TrackOptions(visible_next=on, anchor=0))
        _, _, log = t.step(0, q0, (render(q0), render(q1)), (cam, cam), pred, keys=(0, 1))
        rows[on] = log.samples
    assert rows[False] - rows[True] > 50, rows


def test_rows_beside_background_that_moves_are_left_out(body_model, scene):
    """A textured band on the background along the body's right side slides 4 pixels between
    frames t and t+1 (a fixed camera): the sample points within reach of it are left out, all
    the others are kept; with the band still, or the camera moved, every point is kept."""
    import cv2

    render, cam = scene
    q0 = body_model.qpos_from_named({"root_z": 0.93, "right_elbow": 20}, degrees=True)
    away = q0.copy()
    away[body_model.model.jnt_qposadr[body_model.joint_id("root_x")]] += 5.0
    image = render(q0)
    body = np.abs(image - render(away)) > 0.5
    ring = (cv2.dilate(body.astype(np.uint8), np.ones((25, 25), np.uint8)) > 0) & ~body
    band = ring & (np.arange(cam.width)[None, :] > np.nonzero(body)[1].mean())
    texture = np.random.default_rng(0).uniform(0, 255, (cam.height, cam.width + 8))
    f0, f1 = image.copy(), image.copy()
    f0[band] = texture[:, 4:-4][band]
    f1[band] = texture[:, :-8][band]
    pset = resolve(body_model, "full")
    tracker = Tracker(body_model, pset)
    d0 = body_model.kinematics(q0, mujoco.MjData(body_model.model))
    maps = tracker._maps_at(d0, cam)
    samples = tracker._pick(maps, d0, cam, None, (0,))
    sigma = tracker._sigmas(cam, float(np.median(samples.depth)))[0]
    e0, e1 = (smoothed_stack(f, sigma)[..., 0] for f in (f0, f1))
    r = np.zeros(len(pset))
    r[0] = 1e-3  # a prediction of a millimetre
    kept = tracker._clear_of_moving_background(samples, None, maps, d0, q0, r, cam, e0, e1, sigma)[
        0
    ]
    is_kept = np.isin(samples.uv.view(complex).ravel(), kept.uv.view(complex).ravel())
    # How far each sample is from the band, pixels.
    dist = cv2.distanceTransform((~band).astype(np.uint8), cv2.DIST_L2, 5)
    at = dist[samples.uv[:, 1].astype(int), samples.uv[:, 0].astype(int)]
    bound = (2 * sigma + 2) + (2 * sigma + 1) + 2  # the gap (little shift), reach and rounding
    assert (~is_kept).sum() > 100, (~is_kept).sum()
    assert np.all(at[~is_kept] < bound)
    assert np.all(is_kept[at > bound])
    # An anchor is judged where frame t has it, not by its pixel in the reference image.
    anchors = dataclasses.replace(samples, uv=samples.uv + [60.0, 0.0])
    both = tracker._clear_of_moving_background(samples, anchors, maps, d0, q0, r, cam, e0, e1,
                                               sigma)  # fmt: skip
    assert np.array_equal(both[0].uv, kept.uv)
    # (frame t's pixel of an anchor is its point's projection, a fraction of a pixel off)
    anchor_kept = np.isin((samples.uv + [60.0, 0.0]).view(complex).ravel(),
                          both[1].uv.view(complex).ravel())  # fmt: skip
    assert np.sum(anchor_kept != is_kept) < 0.02 * len(samples), np.sum(anchor_kept != is_kept)
    still = tracker._clear_of_moving_background(samples, None, maps, d0, q0, r, cam, e0, e0, sigma)[
        0
    ]
    assert len(still) == len(samples)
    # In a step: with moving_background off, or the camera moved, every point is kept.
    moved = Camera.look_at([1.2, -2.61, 1.2], [0, 0, 0.95], width=320, height=240, fovy=45)
    rows = {}
    for on, cams in ((True, (cam, cam)), (False, (cam, cam)), (True, (cam, moved))):
        t = Tracker(body_model, pset, options=TrackOptions(moving_background=on, anchor=0))
        rows[on, cams[1] is cam] = t.step(0, q0, (f0, f1), cams, r, keys=(0, 1))[2].samples
    assert rows[False, True] == rows[True, False] > rows[True, True] + 100, rows


@pytest.mark.parametrize("stop_rise", [0.0, 1.2])
def test_a_knee_that_reverses_is_solved_again_from_a_stop(body_model, scene, stop_rise):
    """The near knee straightens by 8 degrees while the prediction has it bend on by 10: the
    solve from the prediction leaves the capture range the way it goes; with the residual
    risen, the re-solve from a stop finds the knee (and is taken). The search for a leg off
    the person is off: it finds this knee too, by the shin's print."""
    render, cam = scene
    pose = {"root_z": 0.93, "right_hip_flex": 30, "left_hip_flex": -10}
    q0, q1, bent = (body_model.qpos_from_named({**pose, "right_knee": k}, degrees=True)
                    for k in (60, 52, 70))  # fmt: skip
    pset = resolve(body_model, "full")
    dq = np.zeros(body_model.nv)
    mujoco.mj_differentiatePos(body_model.model, dq, 1.0, q0, bent)
    img0, img1 = render(q0), render(q1)
    # (a clean rendered pair has a residual under the default floor of the running level)
    options = TrackOptions(stop_rise=stop_rise, residual_floor=0.5, find_limbs=False)
    tracker = Tracker(body_model, pset, options=options)
    tracker.begin(img0, q0, cam)
    tracker._residual_level = [1.0] * 10  # the level of the frames before
    q, _, log = tracker.step(1, q0, (img0, img1), (cam, cam), pset.velocity(body_model, q0, dq),
                             keys=(0, 1))  # fmt: skip
    knee = math.degrees(q[body_model.model.jnt_qposadr[body_model.joint_id("right_knee")]])
    if stop_rise:
        assert abs(knee - 52) < 3, knee
        assert log.residual < 1.0, log
    else:
        assert knee > 60, knee  # bent on, away from the truth


@pytest.mark.parametrize("find_limbs", [True, False])
def test_a_leg_whose_print_shows_nowhere_degrades_the_frame(body_model, scene, find_limbs):
    """The near leg's print wiped out of frame t+1: the search finds it nowhere, and the
    frame says so; without the search it is "ok"."""
    pset, q0, img0, img1, cam = wiped_leg(body_model, scene)
    tracker = Tracker(body_model, pset, options=TrackOptions(find_limbs=find_limbs))
    tracker.begin(img0, q0, cam)
    zero = np.zeros(len(pset))
    _, _, log = tracker.step(1, q0, (img0, img1), (cam, cam), zero, keys=(0, 1))
    assert log.status == ("degraded" if find_limbs else "ok"), log


def test_a_leg_searched_for_in_vain_is_searched_for_each_frame_then_less_often(
    body_model, scene, monkeypatch
):
    """A leg whose print shows nowhere, frame after frame: it is searched for in every frame
    up to LIMB_PATIENCE after the first vain search (a leg caught on a staircase's pattern
    shows its print again a few frames on), then once every LIMB_WAIT; every frame says
    the leg is off, searched or not."""
    from mjtrack import search

    monkeypatch.setattr(search, "LIMB_PATIENCE", 0.1)  # 3 frames at 30 fps
    pset, q0, img0, img1, cam = wiped_leg(body_model, scene)
    tracker = Tracker(body_model, pset, fps=30.0)
    tracker.begin(img0, q0, cam)
    hip = pset.names.index("right_hip_flex")
    searched, statuses = [], []  # (frame, how) of the near leg's searches; each frame's status
    search_leg = tracker._search_leg

    def spy(p, vel, pair, *rest):
        found, how = search_leg(p, vel, pair, *rest)
        if pair[0] == hip:
            searched.append((len(statuses), how))  # (the frames stepped so far)
        return found, how

    monkeypatch.setattr(tracker, "_search_leg", spy)
    for frame in range(12):
        _, _, log = tracker.step(frame, q0, (img0, img1), (cam, cam), np.zeros(len(pset)),
                                 keys=(0, 1))  # fmt: skip
        statuses.append(log.status)
    # waits of 0, 0, 0 frames (up to 0.1 s after the first search), then 3 (LIMB_WAIT)
    assert searched == [(f, "off") for f in (0, 1, 2, 3, 7, 11)], searched
    assert statuses == ["degraded"] * 12, statuses


def test_a_link_that_comes_out_over_several_frames_is_back_in_view_once(body_model):
    """A shin comes out from behind the other leg over a few frames: it is back in view in
    the frame its hiddenness passes under REAPPEAR[1], however slowly it fell from over
    REAPPEAR[0]; a link that never was half hidden is never back."""
    from mjtrack.search import REAPPEAR

    tracker = Tracker(body_model, resolve(body_model, "walk", side="right"))
    tracker.begin()
    shin, thigh = (body_model.model.body(n).id for n in ("left_shin", "left_thigh"))
    hidden = np.zeros(body_model.model.nbody)
    hi, lo = REAPPEAR
    came_back = []
    for h in [
        0.3,
        hi + 0.1,
        hi + 0.05,
        (hi + lo) / 2,
        lo - 0.05,
        lo - 0.1,
        (hi + lo) / 2,
        lo - 0.1,
    ]:
        hidden[shin] = h
        hidden[thigh] = (hi + lo) / 2
        back = tracker._back_in_view(hidden)
        assert not back[thigh]
        came_back.append(bool(back[shin]))
    assert came_back == [False, False, False, False, True, False, False, False]


def test_condition_number_flags_parameters_the_image_does_not_constrain(body_model, scene):
    """A joint whose part gives no pixels makes the system singular: the log and a warning say so."""
    walk = resolve(body_model, "walk", side="right")
    q0, _, _, img0, img1, cam = two_frames(body_model, scene, walk, MOTION)
    _, _, log_ok = Tracker(body_model, walk).step(
        0, q0, (img0, img1), (cam, cam), None, keys=(0, 1)
    )
    assert log_ok.cond < 1e3
    hidden = resolve(
        body_model, ["root_z", "right_hip_flex", "left_elbow"], bodies=["pelvis", "right_thigh"]
    )
    warnings = []
    t = Tracker(
        body_model, hidden, options=TrackOptions(lam=0.0, pose_prior=0.0), warn=warnings.append
    )
    _, v, log = t.step(0, q0, (img0, img1), (cam, cam), None, keys=(0, 1))
    assert log.cond > 1e6
    assert len(warnings) == 1 and "left_elbow" in warnings[0] and "barely constrains" in warnings[0]
    assert v[2] == pytest.approx(0.0, abs=1e-9)  # with no support the joint does not move


def test_equalised_constraints_weigh_parts_equally():
    from mjtrack.solve import equalising_weights

    groups = np.array([1] * 90 + [2] * 10)
    w = equalising_weights(groups)
    assert w[:90].sum() == pytest.approx(w[90:].sum())
    assert w.mean() == pytest.approx(1.0)


def test_huber_weights_downweight_outliers():
    from mjtrack.solve import huber_weights, robust_scale

    r = np.concatenate([np.random.default_rng(0).normal(0, 2, 1000), [80.0, -90.0]])
    s = robust_scale(r)
    assert s == pytest.approx(2, rel=0.15)
    w = huber_weights(r, s)
    assert w[:1000].mean() > 0.9 and w[-2:].max() < 0.05


def test_prior_pulls_unsupported_parameters_to_the_prediction():
    from mjtrack.solve import solve_step

    A = np.zeros((50, 2))
    A[:, 0] = 1.0  # the second parameter has no rows at all
    rho = -np.ones(50) * 0.5
    c = np.array([0.0, 1.0])
    offset = np.array([0.0, 0.3])  # the estimate is 0.3 past the prediction
    s = solve_step(A, rho, np.ones(50), np.diag(c), c * offset)
    assert s[0] == pytest.approx(0.5)
    assert s[1] == pytest.approx(-0.3)


def test_the_bounded_step_holds_a_joint_at_its_limit_and_the_rest_make_up():
    """Where the unbounded step takes a parameter past its bound, the bounded step holds it
    there and solves the others again: the best step within the bounds, better than
    clipping the unbounded one."""
    from mjtrack.solve import bounded_step, solve_step

    rng = np.random.default_rng(3)
    A = rng.normal(size=(40, 3))
    A[:, 1] += 0.8 * A[:, 0]  # coupled parameters, so the others must make up
    rho = -A @ np.array([0.5, -0.2, 0.1]) + rng.normal(0, 0.01, 40)
    H, g, w = np.diag([0.1, 0.1, 0.1]), np.zeros(3), np.ones(40)
    lo, hi = np.full(3, -np.inf), np.array([0.3, np.inf, np.inf])

    def cost(s):
        return float(np.sum(w * (A @ s + rho) ** 2) + s @ H @ s + 2 * g @ s)

    free = solve_step(A, rho, w, H, g)
    assert free[0] > 0.45  # the unbounded step passes the bound
    s, excess = bounded_step(A, rho, w, H, g, lo, hi)
    assert s[0] == pytest.approx(0.3) and excess[0] == pytest.approx(free[0] - 0.3)
    assert np.all(excess[1:] == 0)
    # The others solved with the first held at its bound: the box's optimum here.
    rest = solve_step(A[:, 1:], rho + 0.3 * A[:, 0], w, H[1:, 1:], g[1:] + 0.3 * H[1:, 0])
    np.testing.assert_allclose(s[1:], rest, atol=1e-9)
    clipped = np.minimum(free, hi)
    assert cost(s) < cost(clipped) - 1e-3
    for trial in rng.uniform(-0.2, 0.2, (200, 3)):  # no step within the bounds does better
        assert cost(np.minimum(s + trial, hi)) >= cost(s) - 1e-9
    # Within the bounds it is the unbounded step.
    s, excess = bounded_step(A, rho, w, H, g, lo, np.full(3, np.inf))
    np.testing.assert_allclose(s, free) and not excess.any()


@pytest.mark.parametrize("ranges", ["clip", "bound"])
def test_a_joint_asked_past_its_range_stays_in_it_and_degrades_the_frame(body_model, scene,
                                                                         ranges):  # fmt: skip
    """The second frame shows a knee bent the wrong way (past its range, as a swapped
    keypoint or a wrong leg would ask): the estimate keeps the knee at its limit, and the
    frame is degraded, since the rows push well past the range (with bounded steps too,
    where the pose never leaves the range)."""
    render, cam = scene
    pset = resolve(body_model, "walk", side="right")
    q0 = body_model.qpos_from_named({"root_z": 0.9, "right_hip_flex": 20, "right_knee": 8},
                                    degrees=True)  # fmt: skip
    knee = body_model.model.jnt_qposadr[body_model.joint_id("right_knee")]
    q1 = q0.copy()
    q1[knee] = math.radians(-14)  # (rendered as it is: the renderer has no ranges)
    tracker = Tracker(body_model, pset, options=TrackOptions(ranges=ranges))
    q_est, _, log = tracker.step(0, q0, (render(q0), render(q1)), (cam, cam), None, keys=(0, 1))
    assert q_est[knee] == pytest.approx(0.0, abs=1e-6) and not body_model.out_of_range(q_est)
    assert log.status == "degraded", log


def test_photometric_residual_absorbs_gain_and_offset_per_part():
    from mjtrack.problem import photometric_residual

    rng = np.random.default_rng(2)
    template = rng.uniform(20, 200, 300)
    groups = np.repeat([0, 1, 2], 100)  # the part of each row
    gain = np.array([1.3, 0.8, 1.0])[np.repeat([0, 1, 2], 100)]
    value = gain * template + np.repeat([10.0, -5.0, 0.0], 100)
    res = photometric_residual(value, template, groups, np.ones(300, bool))
    np.testing.assert_allclose(res, 0, atol=1e-9)
    value[5] += 50.0  # a pattern change stays in the residual
    assert photometric_residual(value, template, groups, np.ones(300, bool))[5] > 45


@pytest.mark.parametrize("centre", ["start", "zero"])
def test_pose_prior_holds_what_the_image_does_not_show_at_the_start_pose(body_model, centre):
    # A blank image says nothing: the weakly seen rotations follow the pose prior alone, toward
    # the start frame's values (the default) or toward the neutral pose.
    pset = resolve(body_model, "full")
    q0 = body_model.qpos_from_named(
        {"root_z": 0.9, "left_hip_abduct": 12, "right_shoulder_twist": -20}, degrees=True
    )
    cam = Camera.look_at([1.2, -2.6, 1.2], [0, 0, 0.95], width=160, height=120, fovy=45)
    blank = np.full((120, 160), 128.0, np.float32)
    tracker = Tracker(body_model, pset, options=TrackOptions(pose_centre=centre, anchor=0))
    tracker.begin(blank, q0, cam)
    q = q0
    for f in range(5):
        q, _, _ = tracker.step(f, q, (blank, blank), (cam, cam), None, keys=(f, f + 1))
    after = body_model.named(q, degrees=True)
    if centre == "start":
        assert after["left_hip_abduct"] == pytest.approx(12, abs=0.05)
        assert after["right_shoulder_twist"] == pytest.approx(-20, abs=0.05)
    else:
        assert abs(after["left_hip_abduct"]) < 6 and abs(after["right_shoulder_twist"]) < 10


def test_silhouette_refinement_moves_a_misplaced_limb_back_onto_the_person(body_model):
    from mjtrack.maps import RaycastMaps

    cam = Camera.look_at([0.4, -3.0, 1.1], [0, 0, 0.9], width=320, height=240, fovy=45)
    truth = body_model.qpos_from_named(
        {"root_z": 0.92, "right_hip_flex": 25, "right_knee": 40, "right_elbow": 30}, degrees=True
    )
    person = RaycastMaps(body_model)(body_model.kinematics(truth), cam).body >= 0
    pset = resolve(body_model, "side", side="right")
    tracker = Tracker(body_model, pset, masks=lambda frame: person, options=TrackOptions(refine=2))
    off = body_model.qpos_from_named(
        {"root_x": 0.02, "root_z": 0.92, "right_hip_flex": 31, "right_knee": 33, "right_elbow": 30},
        degrees=True,
    )
    from mjtrack.silhouette import REFINE_STRIDE

    overlap = tracker._silhouette_score(cam, 0)

    def score(q):
        return overlap(RaycastMaps(body_model)(body_model.kinematics(q), cam, REFINE_STRIDE))

    refined = tracker._refine(off, cam, 0)
    assert score(refined) > score(off) + 0.02
    err = {n: abs(v) for n, v in body_model.named(refined - truth, degrees=True).items()}
    before = {n: abs(v) for n, v in body_model.named(off - truth, degrees=True).items()}
    assert err["right_knee"] < before["right_knee"] - 2
    assert err["right_hip_flex"] < before["right_hip_flex"] - 2
    assert abs(refined[0] - truth[0]) < 0.02  # root_x, m


@pytest.mark.parametrize(("yaw", "target"), [(150.0, 180.0), (30.0, 0.0), (-100.0, -180.0)])
def test_the_heading_prior_turns_the_body_along_the_way_it_goes(body_model, yaw, target):
    """A body that has moved along +x at 1.2 m/s is pulled to face +x or -x, whichever is
    nearer (people walk forwards, and sometimes backwards, but not sideways). Through a stop,
    even one where the root drifts 30 cm in depth (as a single camera's estimate does), and a
    reversal, the walk's axis holds; after standing for longer than HEADING_HOLD there is no
    way to face; with the option off there is no pull at all."""
    from mjtrack.priors import HEADING_HOLD, PosePriors

    m = body_model.model
    x = m.jnt_qposadr[body_model.joint_id("root_x")]
    y = m.jnt_qposadr[body_model.joint_id("root_y")]
    dof = m.jnt_dofadr[body_model.joint_id("root_yaw")]
    q = body_model.qpos_from_named({"root_z": 0.9, "root_yaw": yaw}, degrees=True)

    def yaw_targets(priors, history):
        L, b, _, _, _ = priors.rows(history, None, history[-1], np.zeros(m.nbody))
        return [math.degrees(t) for row, t in zip(L, b, strict=True)
                if row[dof] == 1.0 and np.count_nonzero(row) == 1]  # fmt: skip

    def then(history, n, vx, vy):  # n more frames at (vx, vy) m/s
        for _ in range(n):
            history.append(history[-1].copy())
            history[-1][x] += vx / 30
            history[-1][y] += vy / 30

    for heading in (4.0, 0.0):
        priors = PosePriors(body_model, resolve(body_model, "full"),
                            TrackOptions(heading=heading), fps=30)  # fmt: skip
        history = [q.copy()]
        then(history, 40, 1.2, 0.0)  # 1.3 s along +x
        moving = yaw_targets(priors, history)
        then(history, 15, 0.0, 0.6)  # a stop, the root drifting 30 cm in depth in 0.5 s
        stopped = yaw_targets(priors, history)
        then(history, 20, -0.8, 0.0)  # back along -x
        back = yaw_targets(priors, history)
        then(history, int(HEADING_HOLD * 30) + 20, 0.0, 0.0)  # standing
        standing = yaw_targets(priors, history)
        if heading:
            assert moving == pytest.approx([target])
            assert stopped == pytest.approx([target], abs=10.0)  # the drift: 90 degrees off
            assert back == pytest.approx([target], abs=5.0)
            assert standing == []
        else:
            assert moving == stopped == back == standing == []


def test_the_floor_prior_is_one_sided_and_its_gradient_is_exact():
    """Energy c * min(0, h + J v)^2 summed over the feet: nothing for a foot above the floor;
    its Hessian and half-gradient match finite differences below it."""
    from mjtrack.problem import Problem

    rng = np.random.default_rng(0)
    k = 4
    J = rng.normal(size=(3, k))
    p = Problem(np.zeros(1), np.eye(k), np.zeros(k), np.zeros(k), [], None, np.zeros(k),
                 np.zeros((0, k)), np.zeros(0), np.zeros(0), np.zeros(k),
                 floor_h=np.array([0.05, -0.02, 0.01]), floor_J=J, floor_c=1e4)  # fmt: skip
    assert p.prior(np.zeros(k))[0] == pytest.approx(1e4 * 0.02**2)
    v = rng.normal(size=k) * 0.01
    e, H, g = p.prior(v)
    h = p.floor_h + J @ v
    assert e == pytest.approx(1e4 * np.sum(np.minimum(h, 0) ** 2))
    eps = 1e-7
    fd = [(p.prior(v + eps * d)[0] - p.prior(v - eps * d)[0]) / (4 * eps) for d in np.eye(k)]
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-9)
    below = h < 0
    np.testing.assert_allclose(H, 1e4 * J[below].T @ J[below])
    lifted = np.array([0.05, 0.02, 0.01])  # every foot above the floor: no energy, no pull
    p_up = dataclasses.replace(p, floor_h=lifted)
    e, H, g = p_up.prior(np.zeros(k))
    assert e == 0 and not g.any() and not H.any()


@pytest.mark.parametrize("speed, masks, profile, held", [
    (0.0, False, "full", ("left", "right")),
    (1.2, False, "full", ("left",)),
    (1.2, False, "side", ()),
    (1.2, True, "full", ("left", "right")),
])  # fmt: skip
def test_the_floor_holds_the_feet_a_walker_its_far_foot(body_model, speed, masks, profile, held):
    """The feet's heights above the floor (z = 0, less the 1 cm slack) and their Jacobians:
    both feet of a body that stays in place, or of any body whose pixels are known
    (silhouette rows); a walker (m/s) tracked from brightness alone has only its far foot
    held (the left, with the right side nearest the camera), and none where the far leg is
    not estimated."""
    from mjtrack.tracker import FLOOR_SLACK

    pset = resolve(body_model, profile, side="right")
    person = (lambda frame: np.ones((240, 320), bool)) if masks else None
    tracker = Tracker(body_model, pset, fps=30, masks=person,
                      options=TrackOptions(silhouette=1.0))  # fmt: skip
    q = body_model.qpos_from_named({"root_z": 0.95, "left_knee": 30}, degrees=True)
    tracker.begin()
    for t in range(5):
        qt = q.copy()
        qt[0] += speed * t / 30
        tracker._history.append(qt)
    d = body_model.kinematics(qt)
    h, J = tracker._floor_rows(d, pset.basis(body_model, qt))
    feet = [body_model.site_names.index(f"{s}_{p}") for s in held for p in ("heel", "toe")]
    assert len(h) == len(feet)
    if feet:
        np.testing.assert_allclose(sorted(h), sorted(d.site_xpos[feet, 2] + FLOOR_SLACK))
        z = pset.names.index("root_z")
        np.testing.assert_allclose(J[:, z], 1.0, atol=1e-9)  # raising the root raises the feet
    if "left" in held and "right" not in held:
        ankle = pset.names.index("left_ankle")
        assert np.abs(J[:, ankle]).max() > 0.01  # the far foot's own ankle turns it


def test_the_contact_prior_is_two_sided_and_its_gradient_is_exact():
    """Energy c (h + J v)^2 of the lowest foot point: it pulls a foot above the floor down and
    one below it up; its Hessian and half-gradient match finite differences."""
    from mjtrack.problem import Problem

    rng = np.random.default_rng(1)
    k = 4
    J = rng.normal(size=k)
    p = Problem(np.zeros(1), np.eye(k), np.zeros(k), np.zeros(k), [], None, np.zeros(k),
                 np.zeros((0, k)), np.zeros(0), np.zeros(0), np.zeros(k),
                 contact_h=0.01, contact_J=J, contact_c=1e4)  # fmt: skip
    for h0 in (0.01, -0.01):
        q = dataclasses.replace(p, contact_h=h0)
        assert q.prior(np.zeros(k))[0] == pytest.approx(1e4 * 0.01**2)
        v = rng.normal(size=k) * 0.01
        e, H, g = q.prior(v)
        assert e == pytest.approx(1e4 * (h0 + J @ v) ** 2)
        eps = 1e-7
        fd = [(q.prior(v + eps * d)[0] - q.prior(v - eps * d)[0]) / (4 * eps) for d in np.eye(k)]
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(H, 1e4 * np.outer(J, J))
        step = -np.linalg.solve(H + 1e-9 * np.eye(k), g)  # the prior alone puts the foot on it
        assert abs(h0 + J @ (v + step)) < 1e-6


@pytest.mark.parametrize("lift, masks, contact, profile, held", [
    (0.0, False, 0.5, "full", True),
    (0.05, False, 0.5, "full", "faded"),
    (0.0, True, 0.5, "full", False),
    (0.0, False, 0.0, "full", False),
    (0.0, False, 0.5, "walk", False),
])  # fmt: skip
def test_the_contact_prior_holds_the_lowest_foot_point(body_model, lift, masks, contact,
                                                       profile, held):  # fmt: skip
    """The lowest heel or toe's height above the floor (z = 0) and its Jacobian; its weight
    (0.5 / 1 cm)^2 on the floor, faded to almost none 5 cm above it (a flight); none where
    the person's pixels are known (silhouette rows), with ``contact = 0``, or where the
    ankles are not estimated (the paper's profiles)."""
    from mjtrack.tracker import CONTACT_SIGMA

    pset = resolve(body_model, profile, side="right")
    person = (lambda frame: np.ones((240, 320), bool)) if masks else None
    tracker = Tracker(body_model, pset, fps=30, masks=person,
                      options=TrackOptions(silhouette=1.0, contact=contact))  # fmt: skip
    q = body_model.qpos_from_named({"left_knee": 40, "left_hip_flex": 30}, degrees=True)
    tracker.begin()
    tracker._history.append(q.copy())  # the start pose: the right foot flat on the floor,
    # the left one lifted
    qt = q.copy()
    qt[body_model.model.jnt_qposadr[body_model.joint_id("root_z")]] += lift
    d = body_model.kinematics(qt)
    row = tracker._contact_row(d, pset.basis(body_model, qt))
    if not held:
        assert row is None
        return
    h, J, c = row
    feet = [body_model.site_names.index(f"{s}_{p}") for s in ("left", "right")
            for p in ("heel", "toe")]  # fmt: skip
    assert h == pytest.approx(d.site_xpos[feet, 2].min(), abs=1e-9)
    assert h == pytest.approx(lift, abs=1e-9)  # the right foot's, lifted by ``lift``
    assert J[pset.names.index("root_z")] == pytest.approx(1.0)  # raising the root raises it
    full = (0.5 / CONTACT_SIGMA) ** 2
    assert c == pytest.approx(full) if held is True else c < 0.01 * full


def test_a_start_pose_below_z_0_lowers_the_floor(body_model):
    """A hand-written settings file may put the floor elsewhere: the start pose's feet are
    never through it."""
    pset = resolve(body_model, "full")
    tracker = Tracker(body_model, pset, fps=30)
    q = body_model.qpos_from_named({"root_z": 0.80}, degrees=True)  # feet 15 cm below z = 0
    tracker.begin()
    tracker._history += [q.copy()] * 3
    h, _ = tracker._floor_rows(body_model.kinematics(q), pset.basis(body_model, q))
    assert h.min() == pytest.approx(0.01)  # the slack, as for feet on the floor


def test_few_parameters_are_solved_at_a_sharper_finest_scale(body_model, scene):
    # The paper's profiles (6 or 7 parameters) end at half a pixel, the full profile at one,
    # and a setting overrides both.
    walk, full = resolve(body_model, "walk", side="right"), resolve(body_model, "full")
    assert Tracker(body_model, walk).fine_sigma == 0.5
    assert Tracker(body_model, full).fine_sigma == 1.0
    assert Tracker(body_model, walk, options=TrackOptions(fine_sigma=0.8)).fine_sigma == 0.8
    # ... and the sharper scale recovers a known motion more exactly.
    errs = errors_by_options(
        body_model, scene, MOTION, {"auto": {}, "one pixel": {"fine_sigma": 1.0}}
    )
    assert errs["auto"] < errs["one pixel"], errs
