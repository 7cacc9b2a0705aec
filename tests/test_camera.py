"""Projection conventions, and that MuJoCo's rendered images follow them."""

import mujoco
import numpy as np
import pytest

from mjtrack.camera import Camera
from mjtrack.errors import MjtrackError


def cam(**kw):
    kw.setdefault("width", 320)
    kw.setdefault("height", 240)
    kw.setdefault("fovy", 45.0)
    return Camera.look_at([0, -3, 1], [0, 0, 1], **kw)


def test_axes_and_centre():
    c = cam()
    # Looking along +y from -y: image right is world +x, image down is world -z.
    np.testing.assert_allclose(c.rotation, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)
    uv = c.project(np.array([[0, 0, 1.0], [0.1, 0, 1.0], [0, 0, 1.1]]))
    np.testing.assert_allclose(uv[0], [159.5, 119.5])  # the principal point, pixel centres
    assert uv[1, 0] > uv[0, 0] and uv[1, 1] == pytest.approx(uv[0, 1])  # right
    assert uv[2, 1] < uv[0, 1]  # up in the world is up in the image (smaller row)
    assert c.focal == pytest.approx(120 / np.tan(np.radians(22.5)))
    assert c.fovy == pytest.approx(45.0)


def test_back_projection_inverts_projection():
    c = cam()
    rng = np.random.default_rng(0)
    p = rng.uniform([-0.5, -0.5, 0.2], [0.5, 0.5, 1.8], (50, 3))
    uv = c.project(p)
    z = c.to_camera(p)[:, 2]
    np.testing.assert_allclose(c.back_project(uv, z), p, atol=1e-12)


def test_behind_the_camera_is_nan():
    assert np.isnan(cam().project(np.array([[0, -4, 1.0]]))).all()
    # Among points in front, those behind are NaN and the others project as alone.
    c = cam()
    front = np.array([[0.1, 0.2, 1.0], [-0.3, 0.0, 1.5]])
    both = c.project(np.concatenate([front, [[0, -4, 1.0]]]))
    np.testing.assert_array_equal(both[:2], c.project(front))
    assert np.isfinite(both[:2]).all() and np.isnan(both[2]).all()


def test_bilinear_samples_inside_the_image_and_zeroes_the_rest():
    """A linear ramp is sampled exactly (to OpenCV's 1/32-pixel weights); points outside the
    image, NaN or infinite are not valid and read as zero."""
    from mjtrack.images import bilinear

    h, w = 20, 30
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float32)
    stack = np.dstack([uu, vv, uu + 2 * vv])
    inside = np.array([[0.0, 0.0], [3.25, 7.5], [w - 1.0, h - 1.0], [12.5, 0.75]])
    val, ok = bilinear(stack, inside)
    assert ok.all()
    np.testing.assert_allclose(val, np.c_[inside, inside[:, 0] + 2 * inside[:, 1]], atol=1 / 16)
    bad = np.array([[np.nan, 3.0], [3.0, np.nan], [np.inf, 3.0], [-np.inf, 3.0], [-0.5, 3.0],
                    [w - 0.5, 3.0], [3.0, h - 0.5]])  # fmt: skip
    val, ok = bilinear(stack, np.concatenate([inside, bad]))
    assert ok[: len(inside)].all() and not ok[len(inside) :].any()
    assert (val[len(inside) :] == 0).all()
    np.testing.assert_allclose(val[: len(inside)], bilinear(stack, inside)[0])


def test_bilinear_samples_more_points_than_remap_takes_rows_in_the_same_way():
    """OpenCV's remap takes maps of fewer than 2**15 rows: more points (a search's poses at
    once) are sampled as they are alone, invalid ones included."""
    from mjtrack.images import bilinear

    rng = np.random.default_rng(0)
    stack = rng.uniform(0, 255, (48, 64, 3)).astype(np.float32)
    uv = rng.uniform([-2, -2], [66, 50], (2**15 + 77, 2))
    uv[5] = np.nan
    val, ok = bilinear(stack, uv)
    assert val.shape == (len(uv), 3) and 0 < ok.sum() < len(uv)
    parts = [bilinear(stack, uv[i : i + 5000]) for i in range(0, len(uv), 5000)]
    np.testing.assert_array_equal(val, np.concatenate([p[0] for p in parts]))
    np.testing.assert_array_equal(ok, np.concatenate([p[1] for p in parts]))


def test_bad_cameras_are_reported():
    with pytest.raises(MjtrackError, match="fovy"):
        Camera.look_at([0, 0, 0], [0, 1, 0], width=10, height=10, fovy=200)
    with pytest.raises(MjtrackError, match="same point"):
        Camera.look_at([0, 0, 0], [0, 0, 0], width=10, height=10, fovy=45)
    with pytest.raises(MjtrackError, match="exactly one"):
        Camera.look_at([0, 0, 0], [0, 1, 0], width=10, height=10)


def test_rendered_image_follows_the_projection():
    """A small sphere rendered by MuJoCo lands on the pixel that Camera.project gives."""
    from mjtrack.render import SceneRenderer

    xml = """<mujoco><visual><headlight ambient="1 1 1" diffuse="0 0 0"/></visual><worldbody>
      <geom type="sphere" size="0.02" pos="0.35 0 1.25" rgba="1 0 0 1"/>
      <geom type="sphere" size="0.02" pos="-0.2 0 0.8" rgba="0 1 0 1"/>
      <camera name="c"/></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    c = cam()
    with SceneRenderer(m, c.width, c.height) as r:
        img = r.render(d, c).astype(int)
    for pos, channel in (([0.35, 0, 1.25], 0), ([-0.2, 0, 0.8], 1)):
        mask = (img[..., channel] > 150) & (img.sum(axis=2) - img[..., channel] < 100)
        v, u = np.nonzero(mask)
        assert len(u) > 5
        expected = c.project(np.array([pos]))[0]
        np.testing.assert_allclose([u.mean(), v.mean()], expected, atol=0.5)
