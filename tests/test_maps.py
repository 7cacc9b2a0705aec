"""Region and depth maps: ray casting, the one-pass render, and separate renders agree."""

import mujoco
import numpy as np
import pytest

from mjtrack.camera import Camera
from mjtrack.maps import Maps, MovedMaps, RaycastMaps, RenderMaps, near_occluder, surface_normals


@pytest.fixture(scope="module")
def posed(body_model):
    q = body_model.qpos_from_named(
        {
            "right_hip_flex": 30,
            "right_knee": 50,
            "left_shoulder_flex": -25,
            "right_elbow": 70,
            "root_yaw": 20,
            "waist_twist": 10,
        },
        degrees=True,
    )
    d = body_model.kinematics(q, mujoco.MjData(body_model.model))
    c = Camera.look_at([0.6, -2.8, 1.1], [0, 0, 0.9], width=320, height=240, fovy=45)
    return d, c


def test_raycast_maps_agree_with_the_one_pass_render(body_model, posed):
    d, c = posed
    a = RaycastMaps(body_model)(d, c)
    r = RenderMaps(body_model, c.width, c.height)
    b = r(d, c)
    r.close()
    assert (a.body >= 0).sum() > 2000
    assert np.mean(a.body == b.body) > 0.999  # pixels on part borders may differ
    same = (a.body == b.body) & (a.body >= 0)
    # OpenGL draws capsules as facetted meshes; rays meet the exact surface: mm apart.
    diff = np.abs(a.depth[same] - b.depth[same])
    assert np.median(diff) < 2e-3 and diff.max() < 1.5e-2  # m
    assert np.isinf(a.depth[a.body < 0]).all() and np.isinf(b.depth[b.body < 0]).all()


def test_one_pass_maps_equal_separate_segmentation_and_depth_renders(body_model, posed):
    """MuJoCo's own Renderer, one pass for segmentation and one for depth, gives the same maps."""
    from mjtrack.camera import set_mujoco_camera

    d, c = posed
    m = body_model.model
    ours = RenderMaps(body_model, c.width, c.height)(d, c)
    set_mujoco_camera(m, d, body_model.cam_id, c)
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 0
    opt.geomgroup[1] = 1
    with mujoco.Renderer(m, c.height, c.width) as r:
        r.enable_segmentation_rendering()
        r.update_scene(d, camera=body_model.cam_id, scene_option=opt)
        seg = r.render()
        r.disable_segmentation_rendering()
        r.enable_depth_rendering()
        r.update_scene(d, camera=body_model.cam_id, scene_option=opt)
        depth = r.render()
    body = np.where(
        seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM, m.geom_bodyid[np.maximum(seg[..., 0], 0)], -1
    )
    assert np.mean(body == ours.body) > 0.9999
    fg = ours.body >= 0
    np.testing.assert_allclose(depth[fg], ours.depth[fg], rtol=1e-4)


def test_depth_back_projects_onto_the_surface(body_model, posed):
    d, c = posed
    maps = RaycastMaps(body_model)(d, c)
    v, u = np.nonzero(maps.body >= 0)
    pts = c.back_project(np.stack([u, v], 1).astype(float), maps.depth[v, u].astype(float))
    # Each point lies on (within numerical noise of) a geom of its body: check with mj_geomDistance
    # cheaply by re-casting a ray from slightly in front of the point.
    m = body_model.model
    for i in range(0, len(u), 97):
        direction = pts[i] - c.position
        direction /= np.linalg.norm(direction)
        geomid = np.zeros(1, np.int32)
        start = pts[i] - 0.01 * direction
        dist = mujoco.mj_ray(m, d, start, direction, None, 1, -1, geomid)
        assert dist == pytest.approx(0.01, abs=1e-4)
        assert m.geom_bodyid[geomid[0]] == maps.body[v[i], u[i]]


def test_surface_normals_are_those_of_the_capsules_and_boxes(body_model, posed):
    d, c = posed
    m = body_model.model
    maps = RaycastMaps(body_model)(d, c)
    for name in ("right_thigh", "pelvis"):  # a capsule along its body's -z, a box
        g = m.geom(name)
        v, u = np.nonzero(maps.body == g.bodyid[0])
        pts = c.back_project(np.stack([u, v], 1).astype(float), maps.depth[v, u].astype(float))
        normals = surface_normals(body_model, d, c, pts)
        R = d.xmat[g.bodyid[0]].reshape(3, 3)
        local = (pts - d.xpos[g.bodyid[0]]) @ R  # in the body frame
        if name == "pelvis":  # the box is not turned in its body
            local = local - m.geom_pos[g.id]
            face = np.argmax(np.abs(local) / m.geom_size[g.id], axis=1)
            want = np.zeros_like(local)
            want[np.arange(len(local)), face] = np.sign(local[np.arange(len(local)), face])
        else:
            axis = np.zeros_like(local)
            axis[:, 2] = np.clip(local[:, 2], -0.4165, 0.0)
            want = (local - axis) / np.linalg.norm(local - axis, axis=1, keepdims=True)
        cos = np.sum(normals * (want @ R.T), axis=1)
        assert len(pts) > 200 and np.quantile(cos, 0.05) > 0.999, name
    assert np.isnan(surface_normals(body_model, d, c, c.position + [[0.0, 0.0, 5.0]])).all()


def test_strided_ray_casting_samples_the_full_maps(body_model, posed):
    d, c = posed
    rc = RaycastMaps(body_model)
    full = rc(d, c)
    grid = rc(d, c, stride=3)
    assert grid.stride == 3 and grid.body.size < full.body.size / 8
    i, j = np.nonzero(np.ones(grid.body.shape, bool))
    uv = grid.pixels(i, j).astype(int)
    np.testing.assert_array_equal(grid.body[i, j], full.body[uv[:, 1], uv[:, 0]])
    body, depth = grid.lookup(uv + 0.4)  # the nearest grid point
    np.testing.assert_array_equal(body, grid.body[i, j])
    assert (grid.lookup(np.array([[-50.0, -50.0]]))[0] == -1).all()


@pytest.mark.parametrize("stride", [1, 3])
def test_looking_up_points_casts_the_rays_the_maps_would(body_model, posed, stride):
    """RaycastMaps.lookup gives what the whole maps' lookup gives, on the model, round it,
    off the image and at NaN, while it casts a ray only through the grid points looked up."""
    d, c = posed
    rc = RaycastMaps(body_model)
    rng = np.random.default_rng(0)
    v, u = np.nonzero(rc(d, c).body >= 0)  # half the points about the model
    near = rng.uniform([u.min() - 5, v.min() - 5], [u.max() + 5, v.max() + 5], (400, 2))
    uv = np.vstack([near, rng.uniform([-20, -20], [340, 260], (400, 2))])
    uv[:3] = np.nan
    expect_body, expect_depth = rc(d, c, stride).lookup(uv)
    body, depth = rc.lookup(d, c, uv, stride)
    assert (expect_body >= 0).sum() > 50 and (expect_body < 0).sum() > 50
    np.testing.assert_array_equal(body, expect_body)
    np.testing.assert_array_equal(depth, expect_depth)


@pytest.mark.parametrize("stride", [1, 2])
def test_looking_up_many_poses_at_once_gives_each_pose_s_own_lookup(body_model, posed, stride):
    """RaycastMaps.lookup_poses (one pose per row of a search) equals RaycastMaps.lookup made
    pose by pose, bit for bit: on the model, off the image, at NaN, and for a pose that
    reaches behind the camera."""
    d, c = posed
    m = body_model.model
    rc = RaycastMaps(body_model)
    rng = np.random.default_rng(1)
    knee, hip = (m.jnt_qposadr[body_model.joint_id(n)] for n in ("right_knee", "right_hip_flex"))
    qs = np.repeat(d.qpos[None], 7, axis=0)
    qs[:, knee] += np.linspace(-0.6, 0.6, 7)
    qs[:, hip] -= np.linspace(0.0, 0.9, 7)
    qs[-1, :2] = c.position[:2] + [0.0, 0.3]  # the body round the camera: the whole image
    v, u = np.nonzero(rc(d, c).body >= 0)
    uv = rng.uniform([u.min() - 8, v.min() - 8], [u.max() + 8, v.max() + 8], (7, 300, 2))
    uv[:, :5] = rng.uniform([-30, -30], [350, 270], (7, 5, 2))
    uv[2, 5:8] = np.nan
    body, depth = rc.lookup_poses(qs, c, uv, stride)
    assert body.shape == depth.shape == (7, 300)
    work = mujoco.MjData(m)
    for q, uv_q, body_q, depth_q in zip(qs, uv, body, depth, strict=True):
        expect_body, expect_depth = rc.lookup(body_model.kinematics(q, work), c, uv_q, stride)
        np.testing.assert_array_equal(body_q, expect_body)
        np.testing.assert_array_equal(depth_q, expect_depth)
    assert (body >= 0).sum() > 500 and (body < 0).sum() > 100
    assert len(np.unique(body[:6], axis=0)) == 6  # the poses differ where the leg moved


def test_maps_of_a_moved_joint_equal_those_cast_afresh(body_model, posed):
    """MovedMaps recasts only where the moved links project, before or after; a search that
    moves one joint at a time (kept or not) sees the maps RaycastMaps gives."""
    d, c = posed
    m = body_model.model
    rc = RaycastMaps(body_model)
    rays = []
    cast = rc._cast
    counted = RaycastMaps(body_model)
    counted._cast = lambda data, cam, uv: rays.append(len(uv)) or cast(data, cam, uv)
    work = mujoco.MjData(m)
    work.qpos[:] = d.qpos
    mujoco.mj_kinematics(m, work)
    moved = MovedMaps(counted, work, c, 3)
    q = d.qpos.copy()
    rng = np.random.default_rng(0)
    names = ["right_knee", "right_elbow", "left_hip_flex", "waist_flex", "root_yaw", "root_x"]
    recast = []
    for k in range(24):
        joint = body_model.joint_id(names[k % len(names)])
        below = [b for b in range(m.nbody) if b == m.jnt_bodyid[joint] or any(
            p == m.jnt_bodyid[joint] for p in _ancestors(m, b))]  # fmt: skip
        geoms = np.flatnonzero(body_model.body_geom_mask & np.isin(m.geom_bodyid, below))
        trial = q.copy()
        trial[m.jnt_qposadr[joint]] += rng.choice([-1, 1]) * (0.05 if joint else 0.01)
        work.qpos[:] = trial
        mujoco.mj_kinematics(m, work)
        rays.clear()
        got, expect = moved(work, geoms), rc(work, c, 3)
        np.testing.assert_array_equal(got.body, expect.body)
        np.testing.assert_array_equal(got.depth, expect.depth)
        assert (got.u0, got.v0, got.stride) == (expect.u0, expect.v0, 3)
        if k % len(names) < 3:  # a limb's joint
            recast.append(sum(rays) / expect.body.size)
        if k % 5 == 0:  # keep this trial: it becomes the base
            moved.accept()
            q = trial
    assert recast[0] == 1.0  # nothing to reuse yet
    assert np.median(recast[1:]) < 0.7  # then a limb's trials reuse most rays


def test_moved_maps_keep_a_box_per_set_of_geoms_not_per_array(body_model, posed):
    """The base pose's box is kept by the geoms' ids: an array given again with other geoms
    in it (or a new array at a freed one's address) is not taken for the geoms it held."""
    d, c = posed
    m = body_model.model
    rc = RaycastMaps(body_model)
    work = mujoco.MjData(m)
    work.qpos[:] = d.qpos
    mujoco.mj_kinematics(m, work)
    moved = MovedMaps(rc, work, c, 3)

    def geoms_of(*bodies):
        ids = [m.body(b).id for b in bodies]
        return np.flatnonzero(body_model.body_geom_mask & np.isin(m.geom_bodyid, ids))

    # One array: the geoms the elbow moves (the forearm and hand), then those the knee moves.
    moves = (("right_elbow", ("right_forearm",)), ("right_knee", ("right_shin", "right_foot")))
    geoms = geoms_of(*moves[0][1])
    assert len(geoms) == len(geoms_of(*moves[1][1]))
    for joint, bodies in moves:
        geoms[:] = geoms_of(*bodies)
        trial = d.qpos.copy()
        trial[m.jnt_qposadr[body_model.joint_id(joint)]] -= 0.8
        work.qpos[:] = trial
        mujoco.mj_kinematics(m, work)
        got, expect = moved(work, geoms), rc(work, c, 3)
        np.testing.assert_array_equal(got.body, expect.body)
        np.testing.assert_array_equal(got.depth, expect.depth)
        # Where it recasts: as a MovedMaps that never saw the array's other contents would.
        base = mujoco.MjData(m)
        base.qpos[:] = d.qpos
        mujoco.mj_kinematics(m, base)
        assert moved._region(work, geoms) == MovedMaps(rc, base, c, 3)._region(work, geoms)


def _ancestors(m, b):
    while b > 0:
        b = int(m.body_parentid[b])
        yield b


def test_near_occluder_marks_the_part_behind_next_to_the_part_in_front():
    # Body 1 (2 m away) is crossed by body 2 in front (1.5 m) and joins body 3 at its own
    # depth (a joint); the rest is background.
    body = np.full((20, 30), -1, np.int16)
    depth = np.full((20, 30), np.inf, np.float32)
    body[5:15, 2:20], depth[5:15, 2:20] = 1, 2.0
    body[:, 10:13], depth[:, 10:13] = 2, 1.5
    body[5:15, 20:28], depth[5:15, 20:28] = 3, 2.0
    near = near_occluder(Maps(body, depth), 2)
    cols = np.flatnonzero(near[10])
    np.testing.assert_array_equal(cols, [8, 9, 13, 14])  # body 1 beside body 2 only
    assert not near[body == 2].any()  # the part in front keeps its pixels
    assert not near[:, 17:23].any()  # the joint between 1 and 3 and the outline are kept
    np.testing.assert_array_equal(np.flatnonzero(near_occluder(Maps(body, depth), 1)[10]), [9, 13])
