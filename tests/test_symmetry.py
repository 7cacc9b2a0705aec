"""Gait period and the left-right mirror used for hidden limbs (and the re-animation)."""

import numpy as np
import pytest

from mjtrack.options import TrackOptions
from mjtrack.params import resolve
from mjtrack.priors import PosePriors
from mjtrack.symmetry import gait_period, joint_pairs, shifted


def _full_priors(body_model):
    """The pose priors of the full profile at 30 fps, and root_x's qpos address (the tests
    build a history of poses walking along it)."""
    priors = PosePriors(body_model, resolve(body_model, "full"), TrackOptions(), fps=30.0)
    return priors, body_model.model.jnt_qposadr[body_model.joint_id("root_x")]


def _walker_history(body_model, period, joints, frames=70):
    """The full profile's priors and ``frames`` poses of a walker at 1.2 m/s whose near hip
    swings with ``period`` (frames) and whose other joints are ``joints(phase)`` (named
    values)."""
    priors, x = _full_priors(body_model)
    history = []
    for f in range(frames):
        phase = 2 * np.pi * f / period
        q = body_model.qpos_from_named(
            {"root_z": 0.9, "right_hip_flex": 0.4 * np.sin(phase), **joints(phase)}
        )
        q[x] = 1.2 * f / 30.0
        history.append(q)
    return priors, history


def _walker_rows(body_model, period, joints, frames=70):
    """The prior rows (L, b) of that walker, every far body hidden, after ``frames`` frames:
    the mirror is half-period by then."""
    priors, history = _walker_history(body_model, period, joints, frames)
    hidden = np.ones(body_model.model.nbody)
    L, b, _, _, (mode, _) = priors.rows(history, None, history[-1], hidden)
    assert mode == "half-period"
    return L, b


@pytest.mark.parametrize("frames, mode", [(70, "half-period"), (16, "anti-phase")])
def test_a_far_limb_in_view_is_mirrored_too_once_the_period_is_known(body_model, frames, mode):
    """The mirror's weight goes with the square of how hidden the far body is: with every
    far body in view, once the period is known its rows keep SEEN_SHARE^2 of the full
    weight; before that (anti-phase), there are none."""
    from mjtrack.priors import SEEN_SHARE

    priors, history = _walker_history(body_model, 30, lambda phase: {}, frames)
    far = [n for n in body_model.dof_names if n.startswith("left_")]
    rows = {}
    for hidden_far in (1.0, 0.0):
        hidden = np.ones(body_model.model.nbody)
        for n in far:
            hidden[body_model.model.jnt_bodyid[body_model.joint_id(n)]] = hidden_far
        L, _, c, _, (used, _) = priors.rows(history, None, history[-1], hidden)
        assert used == mode
        dof = body_model.dof_names.index("left_hip_flex")  # (no pose prior row of its own)
        mirror = [i for i, row in enumerate(L) if row[dof] == 1.0]
        assert len(mirror) <= 1
        rows[hidden_far] = c[mirror[0]] if mirror else 0.0
    full = (TrackOptions().symmetry / TrackOptions().symmetry_sigma) ** 2
    assert rows[1.0] == pytest.approx(full)
    if mode == "half-period":
        assert 0 < rows[0.0] < rows[1.0]
        assert rows[0.0] == pytest.approx(full * SEEN_SHARE**2)
    else:
        assert rows[0.0] == 0.0


@pytest.mark.parametrize("period", [23.0, 33.3, 47.5])
def test_gait_period_of_a_periodic_series(period):
    t = np.arange(150)
    x = np.sin(2 * np.pi * t / period) + 0.4 * np.sin(4 * np.pi * t / period + 1.0)
    x += np.random.default_rng(0).normal(0, 0.05, len(t))
    assert gait_period(x, min_lag=10, max_lag=80) == pytest.approx(period, abs=0.3)


def test_gait_period_is_the_fundamental_not_twice_it():
    # Two sides' worth of joints, 33 frames a stride, as long histories go (a stride and a
    # quarter up to 9 s): the peak at twice the period is as high, give or take the noise, and
    # it (or a slope at the end of the range) used to be taken, so that the far side followed
    # the near one in phase (the CMU walk's last 10 frames, a far ankle 0.6 m off).
    rng = np.random.default_rng(0)
    for T in range(45, 300, 5):
        t = np.arange(T)
        x = np.stack([np.sin(2 * np.pi * t / 33),
                      0.5 * np.sin(2 * np.pi * t / 33 + 1) + 0.2 * np.sin(4 * np.pi * t / 33)], 1)  # fmt: skip
        x += rng.normal(0, 0.05, x.shape)
        assert gait_period(x, min_lag=12, max_lag=75) == pytest.approx(33, abs=1.0), T


def test_no_period_in_a_ramp_or_noise():
    t = np.arange(120.0)
    assert gait_period(t, min_lag=10, max_lag=80) is None
    noise = np.random.default_rng(1).normal(size=120)
    assert gait_period(noise, min_lag=10, max_lag=80) is None
    assert gait_period(np.zeros(100), min_lag=10, max_lag=80) is None


def test_joint_pairs_and_shifted(body_model):
    pairs = joint_pairs(body_model.joint_names, near="right")
    assert ("left_knee", "right_knee") in pairs and len(pairs) == 9
    assert all(f.startswith("left_") for f, _ in pairs)
    series = np.arange(10.0)[:, None] * [1.0, 2.0]
    np.testing.assert_allclose(shifted(series, 2.5), [2.5, 5.0])
    np.testing.assert_allclose(shifted(series, 20), [9.0, 18.0])  # clamped


@pytest.mark.parametrize(("speed", "mode"), [(0.0, "copy"), (0.05, "copy"), (1.2, "anti-phase")])
def test_auto_mirror_copies_the_near_side_for_a_body_that_stays_in_place(body_model, speed, mode):
    # Half a second of history, without a gait period: a body that stays in place (squat,
    # jump) moves its sides alike; a walker's far side is not copied but mirrored.
    priors, x = _full_priors(body_model)
    history = []
    for f in range(16):
        q = body_model.qpos_from_named({"root_z": 0.9})
        q[x] = speed * f / 30.0
        history.append(q)
    assert priors.mirror_mode(history, None)[0] == mode


def test_before_its_period_shows_a_walkers_hidden_swinging_joints_mirror_the_near_ones(body_model):
    # A walker 0.5 s in (too soon for a period): the far hip, shoulder and elbow are pulled to
    # keep the two sides' sum at the start frame's; the far knee, which does not swing like a
    # sine, is left to the image.
    priors, x = _full_priors(body_model)
    history = []
    start = {"root_z": 0.9, "left_hip_flex": -0.2, "right_hip_flex": 0.3, "left_elbow": 0.5}
    for f in range(16):
        q = body_model.qpos_from_named({**start, "right_hip_flex": 0.3 - 0.05 * f})
        q[x] = 1.2 * f / 30.0
        history.append(q)
    hidden = np.ones(body_model.model.nbody)
    L, b, c, _, (mode, _) = priors.rows(history, None, history[-1], hidden)
    assert mode == "anti-phase"
    dof = {n: i for i, n in enumerate(body_model.dof_names)}
    mirrored = {}
    for row, target in zip(L, b, strict=True):
        far = [n for n in dof if n.startswith("left_") and row[dof[n]] == 1.0]
        if far and row[dof["right_" + far[0][5:]]] == 1.0:
            mirrored[far[0]] = target
    assert set(mirrored) == {"left_hip_flex", "left_shoulder_flex", "left_elbow"}
    assert mirrored["left_hip_flex"] == pytest.approx(0.1)  # -0.2 + 0.3
    assert mirrored["left_elbow"] == pytest.approx(0.5 + 0.0)


@pytest.mark.parametrize(("speed", "used"), [(0.0, "copy"), (1.2, "half-period")])
def test_auto_replay_copies_for_a_body_in_place_and_shifts_for_a_walker(body_model, speed, used):
    from mjtrack.symmetry import complete_sides

    names = body_model.joint_names
    adr = {n: int(body_model.model.jnt_qposadr[body_model.joint_id(n)]) for n in names}
    T = 120
    q = np.zeros((T, body_model.nq))
    q[:, adr["root_x"]] = speed * np.arange(T) / 30.0
    q[:, adr["right_knee"]] = 0.5 + 0.4 * np.sin(2 * np.pi * np.arange(T) / 33.0)
    _, mode, _ = complete_sides(names, adr, q, {"root_x", "right_knee"}, "right", "auto", 30.0)
    assert mode == used


def test_auto_mirror_judges_staying_in_place_on_the_last_seconds(body_model):
    # Eight seconds standing, then a second and a half of walking: a walker by now.
    priors, x = _full_priors(body_model)
    history = []
    for f in range(285):
        q = body_model.qpos_from_named({"root_z": 0.9})
        q[x] = max(0, f - 240) * 1.2 / 30.0
        history.append(q)
    assert priors.mirror_mode(history, None)[0] != "copy"


@pytest.mark.parametrize("frames", [40, 50, 90])
def test_a_gait_period_once_known_is_kept_where_the_history_does_not_show_it(body_model, frames):
    # A second pass knows its walker's period from the first (gait: 33 frames, found at frame
    # 45). Past that frame its own history may not show the period each frame (the stairs at
    # 320x240, seed 1: from frame 45 on, 6 frames of anti-phase mirroring between half-period
    # ones); it is kept. Without a known gait the same history has none.
    priors, x = _full_priors(body_model)
    walk = []
    for f in range(90):
        q = body_model.qpos_from_named({"root_z": 0.9})
        q[x] = 1.2 * f / 30.0
        walk.append(q)
    history, gait = walk[:frames], (33.0, np.array(walk[:45]))
    assert priors.mirror_mode(history, gait) == ("half-period", 33.0)
    assert priors.mirror_mode(history, None)[0] == ("anti-phase" if frames <= 60 else "off")


@pytest.mark.parametrize(("held", "kept"), [(0.3, 0.4), (-0.07, 0.0)])
def test_a_walkers_far_twist_mirrors_the_near_one_with_the_start_poses_asymmetry(
    body_model, held, kept
):
    # Once the period shows: far(t+1) = near(t+1 - P/2) for the flexion; the twist, which a
    # side view hardly sees, keeps the start's difference between the sides as well, where
    # it passes OFFSET_NOISE (3 degrees): 1.7 degrees is taken for the near side's tracking
    # noise half a period on.
    period = 30
    L, b = _walker_rows(body_model, period, lambda phase: {
        "right_hip_twist": 0.1 * np.cos(phase), "left_hip_twist": held,
    })  # fmt: skip
    dof = {n: i for i, n in enumerate(body_model.dof_names)}
    # (the mirror's rows come after the pose prior's, so they are the ones kept)
    target = {n: t for row, t in zip(L, b, strict=True) for n in dof
              if n.startswith("left_hip") and row[dof[n]] == 1.0}  # fmt: skip
    half = 2 * np.pi * (70 - period / 2) / period  # the near side's phase at t+1 - P/2
    assert target["left_hip_flex"] == pytest.approx(0.4 * np.sin(half), abs=0.01)
    # left(0) - right(P/2) = held - 0.1 cos(pi): 0.4, or 0.03
    assert target["left_hip_twist"] == pytest.approx(0.1 * np.cos(half) + kept, abs=0.01)


def test_a_body_in_place_copies_its_near_side_with_the_start_poses_asymmetry(body_model):
    # Standing in place (a squat): the far flexion copies the near one (far - near -> 0); the
    # twist and abduction, which a side view hardly sees, keep the start frame's difference
    # (a squatter's arms held out, one turned in), rather than meet halfway.
    priors, _ = _full_priors(body_model)
    # The difference is the start pose's alone, so a small one is kept too (the hips' 0.03).
    start = {"root_z": 0.9, "left_shoulder_twist": -1.0, "left_shoulder_abduct": 0.3,
             "right_shoulder_twist": 0.0, "right_shoulder_abduct": 0.05,
             "left_hip_abduct": 0.03}  # fmt: skip
    history = []
    for f in range(40):
        q = body_model.qpos_from_named({**start, "right_knee": 0.03 * f, "left_knee": 0.02 * f})
        history.append(q)
    hidden = np.ones(body_model.model.nbody)
    L, b, _, _, (mode, _) = priors.rows(history, None, history[-1], hidden)
    assert mode == "copy"
    mirror = {}  # far dof -> (the near dof, the target of far - near)
    for row, t in zip(L, b, strict=True):
        near = np.flatnonzero(row == -1.0)
        if len(near):
            mirror[body_model.dof_names[int(np.flatnonzero(row == 1.0)[0])]] = (
                body_model.dof_names[int(near[0])],
                t,
            )
    assert mirror["left_knee"] == ("right_knee", 0.0)
    assert mirror["left_shoulder_twist"] == ("right_shoulder_twist", pytest.approx(-1.0))
    assert mirror["left_shoulder_abduct"] == ("right_shoulder_abduct", pytest.approx(0.25))
    assert mirror["left_hip_abduct"] == ("right_hip_abduct", pytest.approx(0.03))


@pytest.mark.parametrize(("held", "kept"), [(0.35, True), (0.09, False)])
def test_a_walkers_far_elbow_keeps_the_start_poses_asymmetry_only_where_it_is_large(
    body_model, held, kept
):
    # Once the period shows: far(t+1) = near(t+1 - P/2), plus the start's difference between
    # the sides where it passes UNEQUAL_MIN (10 degrees): an elbow held 20 degrees more bent
    # than the other is the person's, 5 degrees is taken for the near side's tracking noise.
    period = 30
    L, b = _walker_rows(body_model, period, lambda phase: {
        "right_elbow": 1.6 + 0.2 * np.sin(phase), "left_elbow": 1.6 + held,
    })  # fmt: skip
    elbow = body_model.dof_names.index("left_elbow")
    (target,) = [t for row, t in zip(L, b, strict=True) if row[elbow] == 1.0]
    half = 2 * np.pi * (70 - period / 2) / period  # the near side's phase at t+1 - P/2
    # left(0) - right(P/2) = 1.6 + held - (1.6 + 0.2 sin(pi)) = held
    near = 1.6 + 0.2 * np.sin(half)
    assert target == pytest.approx(near + (held if kept else 0.0), abs=0.01)


@pytest.mark.parametrize(("tracked", "offset"), [(10, -0.2), (25, 0.2)])
def test_a_second_pass_takes_the_start_poses_asymmetry_from_its_own_near_side(
    body_model, tracked, offset
):
    # A second pass, its walker's period (30 frames) known from a first pass of 45 whose near
    # shoulder's abduction strayed from 0.1 to 0.5 about half a period in (frames 12-18). The
    # far shoulder (held at 0.3) mirrors near(t+1 - P/2) + far(0) - near(P/2). Until the
    # second pass has tracked past P/2, near(P/2) is the first pass's (0.5: an offset of
    # -0.2); from then on it is its own (0.1: +0.2, the sides' true difference).
    priors, x = _full_priors(body_model)
    period = 30.0

    def pose(f, near_abduct):
        phase = 2 * np.pi * f / period
        q = body_model.qpos_from_named({
            "root_z": 0.9, "right_hip_flex": 0.4 * np.sin(phase),
            "left_hip_flex": -0.4 * np.sin(phase),
            "right_shoulder_abduct": near_abduct, "left_shoulder_abduct": 0.3,
        })  # fmt: skip
        q[x] = 1.2 * f / 30.0
        return q

    first = [pose(f, 0.5 if 12 <= f <= 18 else 0.1) for f in range(45)]
    history = [pose(f, 0.1) for f in range(tracked)]
    hidden = np.ones(body_model.model.nbody)
    L, b, _, _, (mode, _) = priors.rows(history, (period, np.array(first)), history[-1], hidden)
    assert mode == "half-period"
    far = body_model.dof_names.index("left_shoulder_abduct")
    # (the mirror's row comes after the pose prior's)
    target = [t for row, t in zip(L, b, strict=True) if row[far] == 1.0 and row.sum() == 1.0][-1]
    # near(t+1 - P/2) is 0.1 either way: the first pass's half a period on (frame 25), or the
    # second pass's own half a period back (frame 10).
    assert target == pytest.approx(0.1 + offset, abs=1e-6)


def test_a_walker_who_changes_pace_is_mirrored_at_the_new_period(body_model):
    # The period is found over the last GAIT_WINDOW seconds: half a minute at 40 frames a
    # stride, then as long at 28; over the whole history the old pace would still count.
    from mjtrack.priors import GAIT_WINDOW

    priors, x = _full_priors(body_model)
    knee = body_model.model.jnt_qposadr[body_model.joint_id("right_knee")]
    history, phase = [], 0.0
    for f in range(round(2 * GAIT_WINDOW * 30)):
        phase += 2 * np.pi / (40.0 if f < GAIT_WINDOW * 30 else 28.0)
        q = body_model.qpos_from_named({"root_z": 0.9})
        q[x] = 1.2 * f / 30.0
        q[knee] = 0.6 + 0.4 * np.sin(phase)
        history.append(q)
    mode, period = priors.mirror_mode(history, None)
    assert mode == "half-period"
    assert period == pytest.approx(28.0, abs=0.5)
    # The far knee's target is the near one's value half a period before frame t+1.
    from mjtrack.symmetry import shifted

    hidden = np.ones(body_model.model.nbody)
    L, b, _, _, _ = priors.rows(history, None, history[-1], hidden)
    far = body_model.model.jnt_dofadr[body_model.joint_id("left_knee")]
    (target,) = [t for row, t in zip(L, b, strict=True) if row[far] == 1.0 and row.sum() == 1.0]
    near = np.array(history)[:, knee]
    assert target == pytest.approx(float(shifted(near, len(near) - period / 2)), abs=1e-9)


@pytest.mark.parametrize("in_step", [True, False])
def test_a_second_pass_looks_ahead_only_for_limbs_whose_first_pass_was_in_step(body_model, in_step):
    # A second pass 5 frames in, its walker's period (30 frames) known from a first pass of 45.
    # Its far side mirrors the first pass's near side half a period later where the first
    # pass's far limb did so too; a far leg that did not (a knee held at 0.6 while the near one
    # swings 0.6 +- 0.6: 24 degrees RMS apart, past LOOKAHEAD_AGREE) keeps the anti-phase
    # mirror of a first pass: its hip's sum with the near one's at the start frame's, its knee
    # left to the image. The arms, in step either way, look ahead.
    priors, x = _full_priors(body_model)
    period, first = 30.0, []
    for f in range(45):
        phase = 2 * np.pi * f / period
        far_knee = 0.6 - 0.6 * np.sin(phase) if in_step else 0.6
        q = body_model.qpos_from_named({
            "root_z": 0.9, "right_hip_flex": 0.4 * np.sin(phase), "right_knee": 0.6 + 0.6 * np.sin(phase),
            "left_hip_flex": -0.4 * np.sin(phase), "left_knee": far_knee,
            "right_shoulder_flex": -0.3 * np.sin(phase), "left_shoulder_flex": 0.3 * np.sin(phase),
        })  # fmt: skip
        q[x] = 1.2 * f / 30.0
        first.append(q)
    history, gait = first[:5], (period, np.array(first))
    hidden = np.ones(body_model.model.nbody)
    L, b, _, _, (mode, _) = priors.rows(history, gait, history[-1], hidden)
    assert mode == "half-period"
    dof = {n: i for i, n in enumerate(body_model.dof_names)}

    def mirror(name):  # (the near side's coefficient, the target) of the far joint's rows
        return [(row[dof["right" + name[4:]]], t) for row, t in zip(L, b, strict=True)
                if row[dof[name]] == 1.0]  # fmt: skip

    ahead = 2 * np.pi * (5 + period / 2) / period  # the near side's phase half a period on
    assert mirror("left_shoulder_flex") == [(0.0, pytest.approx(-0.3 * np.sin(ahead), abs=0.01))]
    if in_step:
        assert mirror("left_hip_flex") == [(0.0, pytest.approx(0.4 * np.sin(ahead), abs=0.01))]
        assert mirror("left_knee") == [(0.0, pytest.approx(0.6 + 0.6 * np.sin(ahead), abs=0.01))]
    else:
        assert mirror("left_hip_flex") == [(1.0, pytest.approx(0.0))]  # (-0.4 + 0.4) sin(0)
        assert mirror("left_knee") == []
