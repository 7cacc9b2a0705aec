"""The pose priors' twists of the waist and the hips, held about the body's heading."""

import math

import mujoco
import numpy as np
import pytest

from mjtrack.options import TrackOptions
from mjtrack.params import resolve
from mjtrack.priors import MOVE_TIME, PATH_NOISE, PATH_TIME, TWIST_SHARE, PosePriors
from mjtrack.symmetry import IN_PLACE_SPEED

FPS = 30.0
ON = TrackOptions(twist_heading=True, symmetry=0.0)  # (no mirror rows: see _twist_rows)
TWISTS = ("waist_twist", "left_hip_twist", "right_hip_twist")
BODIES = {"waist_twist": "chest", "left_hip_twist": "left_thigh", "right_hip_twist": "right_thigh"}


def _twist_rows(priors, body_model, history):
    """{twist name: (row value at the last pose, target, weight)} of the rows that couple a
    twist with the root's yaw, and {name: (value, target, weight)} of the plain ones (with
    ``symmetry = 0``: a far twist's mirror rows, which hold a far limb in view too once the
    period is known, would be taken for its plain one)."""
    m = body_model.model
    L, b, c, q_dof, _ = priors.rows(history, None, history[-1], np.zeros(m.nbody))
    yaw = m.jnt_dofadr[body_model.joint_id("root_yaw")]
    coupled, plain = {}, {}
    for name in TWISTS:
        dof = m.jnt_dofadr[body_model.joint_id(name)]
        for row, target, weight in zip(L, b, c, strict=True):
            if row[dof] != 0:
                into = coupled if row[yaw] != 0 else plain
                into[name] = (float(row @ q_dof), float(target), float(weight))
    return coupled, plain


def _pose(body_model, yaw, x=0.0, y=0.0, **twists):
    return body_model.qpos_from_named(
        {"root_x": x, "root_y": y, "root_z": 0.9, "root_yaw": yaw, **twists}
    )


def _walk(body_model, yaws, speed=1.2, **twists):
    """Poses along a path whose direction turns as ``yaws`` (rad, one a frame) do."""
    poses, x, y = [], 0.0, 0.0
    for yaw in yaws:
        x, y = x + speed / FPS * math.cos(yaw), y + speed / FPS * math.sin(yaw)
        poses.append(_pose(body_model, yaw, x, y, **twists))
    return poses


def test_a_twist_row_measures_the_world_heading_of_the_body_it_turns(body_model):
    """The coupled row's value (the yaw plus or minus the twist) is the heading of the chest or
    thigh in the world, by MuJoCo's forward kinematics, on either side."""
    priors = PosePriors(body_model, resolve(body_model, "full"), ON, fps=FPS)
    m, d = body_model.model, mujoco.MjData(body_model.model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        yaw, *values = rng.uniform(-0.7, 0.7, 4)
        history = _walk(body_model, [yaw] * 40, **dict(zip(TWISTS, values, strict=True)))
        coupled, _ = _twist_rows(priors, body_model, history)
        d.qpos[:] = history[-1]
        mujoco.mj_kinematics(m, d)
        for name in TWISTS:
            xmat = d.xmat[m.body(BODIES[name]).id].reshape(3, 3)
            heading = math.atan2(xmat[1, 0], xmat[0, 0])  # where the body's x axis points
            assert coupled[name][0] == pytest.approx(heading, abs=1e-9), name


def _swinging_walk(body_model, n=75, swing=0.35):
    """A walk along +x whose pelvis swings 20 degrees (0.35 rad) either way once a second, from
    a swing's end, while the chest and the thighs keep facing +x."""
    poses = []
    for t in range(n):
        yaw = swing * math.cos(2 * math.pi * t / FPS)
        poses.append(_pose(body_model, yaw, x=1.2 * t / FPS, waist_twist=-yaw,
                           left_hip_twist=-yaw, right_hip_twist=yaw))  # fmt: skip
    return poses


def test_a_swinging_pelvis_under_steady_legs_and_chest_meets_the_twist_prior(body_model):
    """The CMU walk's pelvis swings under a chest and legs that keep their heading. Held at
    their start values, the waist and hip twists would be pulled 40 degrees off the truth at
    the other end of the swing. Held about the heading, the true pose meets the coupled rows'
    targets, which take TWIST_SHARE of the prior's weight; the rest holds the joint values at
    the start's with the pelvis facing along its path, the middle of the swing (0 here), less
    the doubt in the path's direction (PATH_NOISE over its length, 1.2 m/s for up to 1 s)."""
    poses = _swinging_walk(body_model)
    world = PosePriors(body_model, resolve(body_model, "full"), ON, fps=FPS)
    off = TrackOptions(twist_heading=False, symmetry=0.0)
    joint = PosePriors(body_model, resolve(body_model, "full"), off, fps=FPS)
    for t in range(2, len(poses)):  # from 2 frames on (MOVE_TIME)
        coupled, plain = _twist_rows(world, body_model, poses[: t + 1])
        assert set(coupled) == set(plain) == set(TWISTS)
        for name, (value, target, weight) in coupled.items():
            assert value == pytest.approx(target, abs=1e-9)
            share = weight / (weight + plain[name][2])
            assert share == pytest.approx(TWIST_SHARE)
        doubt = math.atan2(PATH_NOISE, 1.2 * min(t, round(PATH_TIME * FPS)) / FPS)
        for name, (_, target, _) in plain.items():  # (the whole swing, while in doubt)
            assert abs(target) == pytest.approx(min(0.35, doubt), abs=1e-9), name
        coupled, plain = _twist_rows(joint, body_model, poses[: t + 1])
        assert coupled == {} and set(plain) == set(TWISTS)
        if t == 45:  # the swing's other end
            assert min(abs(v - b) for v, b, _ in plain.values()) > math.radians(40)


def test_in_a_turn_the_twist_prior_lets_go_and_then_turns_with_the_body(body_model):
    """Straight, then a 90-degree turn in one second, then straight again: in the turn the
    chest's heading runs ahead of the path's and the coupled rows fade out, so the prior does
    not hold the body back; after it, they hold the twists about the new heading."""
    priors = PosePriors(body_model, resolve(body_model, "full"), ON, fps=FPS)
    twist = {"waist_twist": 0.1, "left_hip_twist": -0.05, "right_hip_twist": 0.2}
    n = int(FPS)
    yaws = [0.0] * 45 + [0.5 * math.pi * (1 - math.cos(math.pi * k / n)) / 2 for k in range(n)]
    history = _walk(body_model, yaws + [0.5 * math.pi] * 45, **twist)
    mid = 45 + n // 2
    turn, share, _ = priors.path_turn(history[: mid + 1], history[mid])
    assert 0.1 < turn < 0.25 * math.pi and share < 0.5  # the path lags behind
    coupled, plain = _twist_rows(priors, body_model, history[: mid + 1])
    for name in TWISTS:
        assert coupled[name][2] < plain[name][2]  # mostly the joint value now
    turn, share, _ = priors.path_turn(history, history[-1])
    assert turn == pytest.approx(0.5 * math.pi, abs=1e-9) and share == pytest.approx(TWIST_SHARE)
    coupled, _ = _twist_rows(priors, body_model, history)
    for name, (value, target, _) in coupled.items():
        assert value == pytest.approx(target, abs=1e-9), name  # twists held, body turned


def test_a_yaw_gone_astray_is_not_held_by_the_twist_prior(body_model):
    """Walking straight while the tracked yaw drifts 30 degrees off the path, twists and all
    (the chest turned with it): the prior goes back to the joint values, which pull the
    twists home, rather than holding the drifted heading (it would keep a wrong yaw)."""
    priors = PosePriors(body_model, resolve(body_model, "full"), ON, fps=FPS)
    history = _walk(body_model, [0.0] * 40)
    for pose, k in zip(history[30:], range(10), strict=True):
        pose[body_model.model.jnt_qposadr[body_model.joint_id("root_yaw")]] = math.radians(3 * k)
    _, share, _ = priors.path_turn(history, history[-1])
    assert share < 0.05


@pytest.mark.parametrize(
    ("direction", "swing"), [(0.0, 0.3), (math.pi, 0.3), (0.0, -0.3), (math.pi / 2, 0.0)]
)
def test_the_start_pelvis_is_turned_to_face_along_its_path(body_model, direction, swing):
    """Walking forwards or backwards (direction 0 or pi from where the pelvis faces, less its
    swing), the joint values held are the start's with the pelvis turned by ``swing`` to face
    along the path, the chest and thighs keeping their headings, less the doubt in the
    path's direction (PATH_NOISE over its first second's 1.2 m). Stepping sideways (pi/2) is
    no swing: the start's values."""
    priors = PosePriors(body_model, resolve(body_model, "full"), ON, fps=FPS)
    start = {"waist_twist": 0.1, "left_hip_twist": -0.2, "right_hip_twist": 0.15}
    yaw = 0.4
    history = _walk(body_model, [yaw - swing + direction] * 40, **start)
    for pose in history:  # the body keeps the start's yaw; its path goes ``direction``
        pose[body_model.model.jnt_qposadr[body_model.joint_id("root_yaw")]] = yaw
    _, plain = _twist_rows(priors, body_model, history)
    turned = math.copysign(abs(swing) - math.atan2(PATH_NOISE, 1.2), swing) if swing else 0.0
    for name in TWISTS:
        sign = 1.0 if name != "right_hip_twist" else -1.0  # the right side's axes point down
        held = start[name] + sign * turned  # yaw - turned + sign * held: the start's heading
        assert plain[name][1] == pytest.approx(held, abs=1e-9), name


@pytest.mark.parametrize("profile", ["stairs", "corner"])
def test_no_coupled_rows_where_the_twists_or_the_yaw_are_not_estimated(body_model, profile):
    """The paper's stairs profile estimates neither the yaw nor the twists, its corner profile
    the yaw but not the twists: nothing to couple (a row on a twist held still would pull
    the yaw alone)."""
    priors = PosePriors(body_model, resolve(body_model, profile), ON, fps=FPS)
    assert _twist_rows(priors, body_model, _swinging_walk(body_model, n=40))[0] == {}


def test_no_coupled_rows_for_a_body_in_place(body_model):
    """Standing (a squat, a jump) has no path to take a heading from: the joint values hold
    the twists throughout, in the first PATH_TIME too, where the path has no turn yet."""
    priors = PosePriors(body_model, resolve(body_model, "full"), ON, fps=FPS)
    history = _walk(body_model, [0.0] * round(2 * PATH_TIME * FPS), speed=0.0)
    for t in range(len(history)):
        assert _twist_rows(priors, body_model, history[: t + 1])[0] == {}, t


def test_coupled_rows_once_the_body_is_seen_to_walk(body_model):
    """A walker gets the coupled rows from MOVE_TIME (2 frames) on. One that stands still
    first gets them once its mean speed since the start reaches IN_PLACE_SPEED."""
    priors = PosePriors(body_model, resolve(body_model, "full"), ON, fps=FPS)
    steps = max(2, round(MOVE_TIME * FPS))
    walker = _walk(body_model, [0.0] * 20)
    assert _twist_rows(priors, body_model, walker[:steps])[0] == {}
    assert set(_twist_rows(priors, body_model, walker[: steps + 1])[0]) == set(TWISTS)
    speed = 1.2
    history = _walk(body_model, [0.0] * 10, speed=0.0) + _walk(body_model, [0.0] * 20, speed)
    for t in range(2, len(history)):
        x = history[t][body_model.model.jnt_qposadr[body_model.joint_id("root_x")]]
        walks = x / (t / FPS) >= IN_PLACE_SPEED  # the mean speed since the start
        coupled = _twist_rows(priors, body_model, history[: t + 1])[0]
        assert set(coupled) == (set(TWISTS) if walks else set()), t
    assert coupled  # it did start walking


def _pitch_rows(priors, body_model, history) -> int:
    """How many prior rows hold the root's pitch at the last pose."""
    m = body_model.model
    L = priors.rows(history, None, history[-1], np.zeros(m.nbody))[0]
    return int(np.count_nonzero(L[:, m.jnt_dofadr[body_model.joint_id("root_pitch")]]))


@pytest.mark.parametrize("pitch_sigma", [0.1, 0.3])
def test_the_pitch_prior_has_its_own_sigma(body_model, pitch_sigma):
    """The root's pitch is held with pitch_sigma, the other weakly seen rotations with
    pose_sigma and the ankles with ankle_sigma."""
    opts = TrackOptions(pose_sigma=0.3, ankle_sigma=3.0, pitch_sigma=pitch_sigma)
    priors = PosePriors(body_model, resolve(body_model, "full"), opts, fps=FPS)
    walking = _walk(body_model, [0.0] * 20, speed=1.2)
    L, b, c, _, _ = priors.rows(walking, None, walking[-1], np.zeros(body_model.model.nbody))
    m = body_model.model

    def weight(name):
        dof = m.jnt_dofadr[body_model.joint_id(name)]
        plain = [
            w for row, w in zip(L, c, strict=True) if row[dof] == 1 and np.count_nonzero(row) == 1
        ]
        assert len(plain) == 1, name
        return plain[0]

    lam = opts.pose_prior
    assert weight("root_pitch") == pytest.approx((lam / pitch_sigma) ** 2)
    assert weight("root_roll") == pytest.approx((lam / 0.3) ** 2)
    assert weight("left_shoulder_abduct") == pytest.approx((lam / 0.3) ** 2)
    assert weight("right_ankle") == pytest.approx((lam / 3.0) ** 2)


def test_the_pitch_prior_lets_go_while_the_body_stays_in_place(body_model):
    """A squat leans at the pelvis: standing, the root's pitch has no prior row; walking, it
    has one (a walker's free pitch could run away), and so it has on the first frames, before
    the body is seen to stay."""
    priors = PosePriors(body_model, resolve(body_model, "full"), ON, fps=FPS)
    standing = _walk(body_model, [0.0] * 20, speed=0.0)
    walking = _walk(body_model, [0.0] * 20, speed=1.2)
    assert _pitch_rows(priors, body_model, standing[:1]) == 1
    assert _pitch_rows(priors, body_model, standing) == 0
    assert _pitch_rows(priors, body_model, walking) == 1
    assert _pitch_rows(priors, body_model, standing + walking) == 1  # it walked off
