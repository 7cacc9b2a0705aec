"""The procedural motions that ``mjtrack synth`` renders: their feet, their joints, their pace."""

import numpy as np
import pytest

from mjtrack import motions
from mjtrack.motions import _Leg, _leg_angles, _sole_points, generate, stairs_height

FPS = 30.0


@pytest.fixture(scope="module", params=["walk", "corner", "stairs"])
def walker(request, body_model):
    motion = generate(body_model, request.param, frames=150, fps=FPS)
    soles = _sole_points(body_model, motion.qpos)  # (T, 4, 3): heel, toe of left, right
    ground = np.zeros(soles.shape[:2])
    if motion.name == "stairs":
        ground = stairs_height(soles[:, :, 0], *motion.props["stairs"])
    return motion, soles, soles[:, :, 2] - ground


def test_the_foot_on_the_ground_does_not_slide(walker, body_model):
    # The sole point lowest above the ground in a frame is where the body stands: it stays
    # put from the frame before (the old gait slid it a median 20 mm a frame) ...
    motion, soles, height = walker
    low = np.argmin(height, axis=1)
    i = np.arange(1, len(soles))
    slip = np.linalg.norm(soles[i, low[1:], :2] - soles[i - 1, low[1:], :2], axis=1)
    yaw = motion.qpos[:, body_model.model.jnt_qposadr[body_model.joint_id("root_yaw")]]
    turning = np.abs(np.diff(yaw)) > 1e-6
    assert np.median(slip[~turning]) < 1e-4
    assert np.percentile(slip[~turning], 95) < 0.002
    # ... but for a few millimetres a frame while the body turns (the corner).
    if turning.any():
        assert np.median(slip[turning]) < 0.005
    # ... while the body walks on at its pace.
    root_speed = np.linalg.norm(np.diff(motion.root[:, :2], axis=0), axis=1) * FPS
    assert np.median(root_speed) > 0.4


def test_the_feet_stand_on_the_ground_and_never_go_through_it(walker):
    _, _, height = walker
    lowest = height.min(axis=1)
    assert np.abs(lowest).max() < 0.005  # a foot is on the ground in every frame
    assert height.min() > -0.005


def test_the_swinging_foot_clears_the_ground(walker):
    # A foot moving faster than the body (swinging) is off the ground by a centimetre or so.
    motion, soles, height = walker
    root_speed = np.linalg.norm(np.diff(motion.root[:, :2], axis=0), axis=1) * FPS
    for f in (0, 1):
        foot = soles[:, 2 * f : 2 * f + 2]
        speed = np.linalg.norm(np.diff(foot[:, :, :2].mean(axis=1), axis=0), axis=1) * FPS
        swinging = speed > 1.5 * root_speed
        assert swinging.sum() > 10
        assert height[1:, 2 * f : 2 * f + 2][swinging].min() > 0.004


def test_the_joints_stay_in_their_ranges_and_move_smoothly(walker, body_model):
    motion, _, _ = walker
    assert not any(body_model.out_of_range(q) for q in motion.qpos)
    hinges = body_model.is_angle_dof()
    step = np.abs(np.diff(motion.qpos[:, hinges], axis=0))
    # A knee swings at up to about 400 degrees a second (Perry and Burnfield): at 30 fps,
    # 13 degrees a frame; a joint that jumps (a leg out of reach) moves 20 and more.
    assert step.max() < np.radians(15.0)
    accel = np.abs(np.diff(motion.qpos[:, hinges], n=2, axis=0))
    assert accel.max() < np.radians(14.0)


def test_the_walk_bends_its_joints_as_people_do(body_model):
    # Ranges of a level walk over the cycle (Perry and Burnfield, Gait Analysis, 2010):
    # hip about -10 to 30 degrees, knee about 5 to 65, ankle about -15 to 10.
    motion = generate(body_model, "walk", frames=90, fps=FPS)
    angle = {n: np.degrees(motion.qpos[:, body_model.model.jnt_qposadr[body_model.joint_id(n)]])
             for n in ("right_hip_flex", "right_knee", "right_ankle")}  # fmt: skip
    assert -20 < angle["right_hip_flex"].min() < -5 and 25 < angle["right_hip_flex"].max() < 40
    assert angle["right_knee"].min() < 12 and 55 < angle["right_knee"].max() < 75
    assert angle["right_ankle"].min() > -20 and angle["right_ankle"].max() < 25


def test_the_legs_inverse_kinematics_puts_the_ankle_where_asked(body_model):
    leg = _Leg.of(body_model)
    rng = np.random.default_rng(0)
    hip = np.zeros((20, 2))
    reach = rng.uniform(0.5, 0.82, 20)
    angle = rng.uniform(-0.6, 0.6, 20)  # of the hip-ankle line from straight down
    ankle = np.stack([reach * np.sin(angle), -reach * np.cos(angle)], axis=1)
    hip_flex, knee = _leg_angles(leg, hip, ankle)
    q = np.tile(body_model.model.qpos0, (20, 1))
    adr = body_model.model.jnt_qposadr
    q[:, adr[body_model.joint_id("right_hip_flex")]] = hip_flex
    q[:, adr[body_model.joint_id("right_knee")]] = knee
    site = body_model.site_names.index("right_ankle")
    for i in range(20):
        d = body_model.kinematics(q[i])
        hip_site = d.site_xpos[body_model.site_names.index("right_hip")]
        got = (d.site_xpos[site] - hip_site)[[0, 2]]
        np.testing.assert_allclose(got, ankle[i], atol=1e-6)
    assert (knee >= 0).all()  # the knee bends backwards


def test_gait_phases_are_in_order():
    for gait in (motions.WALK, motions.STAIRS):
        assert 0 < gait.flat < gait.heel_rise < gait.toe_off < 1
