"""Point Jacobians and the paper's image rows against central finite differences.

Finite differences step the pose with mj_integratePos, as mink's tests do.
"""

import mujoco
import numpy as np
import pytest

from mjtrack.camera import Camera
from mjtrack.images import bilinear
from mjtrack.jacobian import brightness_rows, image_rows, point_jacobians, projection_jacobian
from mjtrack.params import resolve

EPS = 1e-6


def random_pose(model, rng):
    m = model.model
    q = m.qpos0.copy()
    for j in range(m.njnt):
        a = m.jnt_qposadr[j]
        if m.jnt_limited[j]:
            lo, hi = m.jnt_range[j]
            q[a] = rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo))
        elif m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            q[a] = rng.uniform(-0.5, 0.5)
        else:
            q[a] += rng.uniform(-0.2, 0.2)
    return q


def attached_points(model, d, rng, n=40):
    """Random points on random bodies, in world and body coordinates."""
    bodies = rng.choice(model.body_ids, n)
    local = rng.uniform(-0.1, 0.1, (n, 3))
    world = d.xpos[bodies] + np.einsum("nij,nj->ni", d.xmat[bodies].reshape(-1, 3, 3), local)
    return bodies, local, world


def moved(model, q, dq, bodies, local):
    q2 = q.copy()
    mujoco.mj_integratePos(model.model, q2, dq, 1.0)
    d = model.kinematics(q2, mujoco.MjData(model.model))
    return d.xpos[bodies] + np.einsum("nij,nj->ni", d.xmat[bodies].reshape(-1, 3, 3), local)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_point_jacobians_match_finite_differences(body_model, seed):
    rng = np.random.default_rng(seed)
    q = random_pose(body_model, rng)
    d = body_model.kinematics(q, mujoco.MjData(body_model.model))
    bodies, local, world = attached_points(body_model, d, rng)
    nv = body_model.nv
    J = point_jacobians(body_model.model, d, bodies, world, np.eye(nv))
    for i in range(nv):
        dq = np.zeros(nv)
        dq[i] = EPS
        fd = (
            moved(body_model, q, dq, bodies, local) - moved(body_model, q, -dq, bodies, local)
        ) / (2 * EPS)
        np.testing.assert_allclose(J[:, :, i], fd, atol=1e-6, err_msg=body_model.dof_names[i])


def test_root_forward_follows_the_heading(body_model):
    q = body_model.qpos_from_named({"root_yaw": 30.0}, degrees=True)
    pset = resolve(body_model, "walk", side="right")
    P = pset.basis(body_model, q)
    i = pset.names.index("root_forward")
    d = body_model.kinematics(q, mujoco.MjData(body_model.model))
    J = point_jacobians(body_model.model, d, np.array([1]), d.xpos[[1]], P)
    np.testing.assert_allclose(
        J[0, :, i], [np.cos(np.radians(30)), np.sin(np.radians(30)), 0], atol=1e-12
    )


def test_a_turning_walkers_steps_stay_on_its_arc(body_model):
    """root_forward steps along the mid-step heading: at a constant speed and turning rate the
    root stays on its circle, where stepping along the start heading slips off it sideways."""
    pset = resolve(body_model, "corner", side="right")
    vel = np.zeros(len(pset))
    speed, rate = 0.04, np.radians(4.0)  # m and rad per frame: 1.2 m/s, 120 deg/s at 30 fps
    vel[pset.names.index("root_forward")] = speed
    vel[pset.names.index("root_yaw")] = rate
    adr = [body_model.model.jnt_qposadr[body_model.joint_id(n)] for n in ("root_x", "root_y")]
    radius = speed / (2 * np.sin(rate / 2))  # the circle through the chord ends
    ends = {}
    for how in ("step", "start"):
        q = body_model.qpos_from_named({})
        for _ in range(22):  # a quarter turn
            dq = pset.step(body_model, q, vel) if how == "step" else pset.basis(body_model, q) @ vel
            if how == "step":  # and back: the velocity of a step
                np.testing.assert_allclose(pset.velocity(body_model, q, dq), vel, atol=1e-12)
            mujoco.mj_integratePos(body_model.model, q, dq, 1.0)
        ends[how] = q[adr]
    # The circle's centre lies square off the middle of the first step's chord.
    along = np.array([np.cos(rate / 2), np.sin(rate / 2)])
    centre = speed / 2 * along + radius * np.cos(rate / 2) * np.array([-along[1], along[0]])
    off = {how: abs(np.linalg.norm(e - centre) - radius) for how, e in ends.items()}
    assert off["step"] < 1e-9
    assert off["start"] > 0.01  # m: half a turning step's sideways slip, every step


def test_projection_and_image_rows_match_finite_differences(body_model):
    """G J (the paper's (8) and (11)) is the derivative of the brightness seen by a moving point."""
    rng = np.random.default_rng(3)
    q = random_pose(body_model, rng)
    q[body_model.model.jnt_qposadr[body_model.joint_id("root_z")]] = 0.9
    d = body_model.kinematics(q, mujoco.MjData(body_model.model))
    c = Camera.look_at([0.5, -3, 1.2], [0, 0, 0.9], width=320, height=240, fovy=45)
    bodies, local, world = attached_points(body_model, d, rng)
    nv = body_model.nv
    J = point_jacobians(body_model.model, d, bodies, world, np.eye(nv))
    PJ = projection_jacobian(c, world, J)
    # A smooth synthetic image and its exact gradient.
    vv, uu = np.mgrid[0:240, 0:320].astype(float)

    def brightness(u, v):
        return 100 + 40 * np.sin(u / 9.0) * np.cos(v / 7.0) + 0.2 * u

    img = brightness(uu, vv).astype(np.float32)
    uv = c.project(world)
    gu = 40 * np.cos(uv[:, 0] / 9.0) / 9.0 * np.cos(uv[:, 1] / 7.0) + 0.2
    gv = -40 * np.sin(uv[:, 0] / 9.0) * np.sin(uv[:, 1] / 7.0) / 7.0
    A = image_rows(c, world, J, np.stack([gu, gv], axis=1))
    np.testing.assert_allclose(
        brightness_rows(body_model.model, d, bodies, world, np.eye(nv), c, np.stack([gu, gv], 1)),
        A,
        atol=1e-9,
    )
    for i in range(nv):
        dq = np.zeros(nv)
        dq[i] = EPS
        up, um = (
            c.project(moved(body_model, q, dq, bodies, local)),
            c.project(moved(body_model, q, -dq, bodies, local)),
        )
        np.testing.assert_allclose(PJ[:, :, i], (up - um) / (2 * EPS), atol=1e-3)
        fd = (brightness(up[:, 0], up[:, 1]) - brightness(um[:, 0], um[:, 1])) / (2 * EPS)
        np.testing.assert_allclose(A[:, i], fd, atol=1e-3, rtol=1e-5)
    # The sampler agrees with the analytic image within bilinear interpolation's error
    # (h^2 / 8 times the second derivative: 40 / 49 / 8 ~ 0.1 grey levels here).
    val, ok = bilinear(np.dstack([img, img, img]), uv)
    np.testing.assert_allclose(val[ok, 0], brightness(uv[ok, 0], uv[ok, 1]), atol=0.15)
