"""Region and depth maps of the posed model (the paper's Z-buffer render, Section 3).

The region map says which body each pixel shows (occlusion included, -1 for background); the
depth map gives the camera z of the visible surface. Two ways give the same maps:

- :class:`RaycastMaps` casts one ray per pixel of the model's bounding box with
  ``mj_multiRay``: no OpenGL, and the faster at the image sizes used here;
- :class:`RenderMaps` renders one offscreen pass with MuJoCo's segmentation and ID-colour flags
  and reads colour and depth back together with ``mjr_readPixels``.
"""

from __future__ import annotations

import dataclasses

import cv2
import mujoco
import numpy as np

from .camera import Camera, set_mujoco_camera
from .model import BODY_GROUP, BodyModel


@dataclasses.dataclass(frozen=True)
class Maps:
    """Region and depth maps, on the pixel grid or on every ``stride``-th pixel.

    Attributes
    ----------
    body : (h, w) ndarray of int16
        Body id per grid point, -1 where the model is not seen.
    depth : (h, w) ndarray of float32
        Camera z of the visible model surface, m; ``inf`` on background.
    u0, v0, stride : int
        Grid point [i, j] is pixel (u0 + j * stride, v0 + i * stride); with stride 1 and
        origin 0 the maps are whole images (H, W).
    """

    body: np.ndarray
    depth: np.ndarray
    u0: int = 0
    v0: int = 0
    stride: int = 1

    def pixels(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Pixel positions (N, 2) = (u, v) of grid points [i, j]."""
        return np.stack([self.u0 + j * self.stride, self.v0 + i * self.stride], axis=1).astype(
            float
        )

    def lookup(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body ids and depths (N,) at the grid points nearest to pixels ``uv`` (N, 2)."""
        h, w = self.body.shape
        if h == 0 or w == 0:  # the model is out of view
            return np.full(len(uv), -1, self.body.dtype), np.full(len(uv), np.inf, np.float32)
        j = np.round((np.nan_to_num(uv[:, 0], nan=-1e9) - self.u0) / self.stride)
        i = np.round((np.nan_to_num(uv[:, 1], nan=-1e9) - self.v0) / self.stride)
        inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
        ii = np.clip(i, 0, h - 1).astype(int)
        jj = np.clip(j, 0, w - 1).astype(int)
        return np.where(inside, self.body[ii, jj], -1), np.where(inside, self.depth[ii, jj], np.inf)


def _bounding_box(model: BodyModel, data: mujoco.MjData, camera: Camera, pad: int = 2,
                  geoms: np.ndarray | None = None, xpos: np.ndarray | None = None):  # fmt: skip
    """Pixel rectangle (u0, v0, u1, v1), exclusive ends, that holds the model's projection
    (or that of ``geoms``, ids; with the geoms at ``xpos`` (ngeom, 3) instead of ``data``'s)."""
    g = np.flatnonzero(model.body_geom_mask) if geoms is None else geoms
    centres = (data.geom_xpos if xpos is None else xpos)[g]
    return tuple(int(x) for x in _boxes(centres[None], model.model.geom_rbound[g], camera, pad)[0])


def _boxes(centres: np.ndarray, radii: np.ndarray, camera: Camera, pad: int = 2) -> np.ndarray:
    """Pixel rectangles (C, 4) = (u0, v0, u1, v1), exclusive ends, each holding the spheres of
    ``radii`` (G,), m, at ``centres`` (C, G, 3), m: one per pose of the geoms."""
    pc = camera.to_camera(centres.reshape(-1, 3)).reshape(centres.shape)
    z = pc[:, None, :, 2]  # (C, 1, G)
    xy = np.swapaxes(pc[..., :2], 1, 2)  # (C, 2, G)
    # The extreme x/z over a sphere is the tangent from the camera in the x-z plane (y alike).
    with np.errstate(divide="ignore", invalid="ignore"):  # (a box behind the camera: below)
        theta = np.arctan2(xy, z)
        alpha = np.arcsin(np.minimum(radii / np.hypot(xy, z), 1.0))
    lo = np.tan(np.clip(theta - alpha, -1.5, 1.5)).min(axis=2)  # (C, 2)
    hi = np.tan(np.clip(theta + alpha, -1.5, 1.5)).max(axis=2)
    centre, size = np.asarray(camera.centre), np.array([camera.width, camera.height])
    boxes = np.concatenate([
        np.clip(np.floor(centre + camera.focal * lo) - pad, 0, size),
        np.clip(np.ceil(centre + camera.focal * hi) + pad + 1, 0, size),
    ], axis=1).astype(int)  # fmt: skip
    # Where the model reaches behind the camera: the whole image.
    boxes[np.any(z[:, 0] - radii <= 1e-3, axis=1)] = (0, 0, camera.width, camera.height)
    return boxes


def _body_group(model: BodyModel) -> np.ndarray | None:
    """The geom-group filter that rays see the body's geoms through (None: every group, for a
    model that does not put its body in BODY_GROUP)."""
    if not (model.model.geom_group == BODY_GROUP).any():
        return None
    group = np.zeros(6, np.uint8)
    group[BODY_GROUP] = 1
    return group


class RaycastMaps:
    """Region and depth maps by ray casting (``mj_multiRay``) over the model's bounding box."""

    def __init__(self, model: BodyModel):
        self.model = model
        self._group = _body_group(model)
        self._geom_body = model.model.geom_bodyid.astype(np.int16)
        self._data = mujoco.MjData(model.model)  # lookup_poses' own

    def lookup(
        self, data: mujoco.MjData, camera: Camera, uv: np.ndarray, stride: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """``self(data, camera, stride).lookup(uv)``, casting rays through only the grid points
        that ``uv`` (N, 2) falls nearest to: body ids (N,) and depths (N,), m."""
        box = np.array([_bounding_box(self.model, data, camera)])
        body, depth = self._look_up(box, camera, uv[None], stride, lambda c: data)
        return body[0], depth[0]

    def lookup_poses(
        self, qs: np.ndarray, camera: Camera, uv: np.ndarray, stride: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`lookup` for each pose of ``qs`` (C, nq) at its pixels ``uv`` (C, N, 2): body
        ids (C, N) and depths (C, N), m. The grid cells of all poses are worked out at once,
        and one ``mj_multiRay`` a pose casts their rays (a search scores dozens of poses)."""
        model, d = self.model, self._data
        g = np.flatnonzero(model.body_geom_mask)
        centres = np.empty((len(qs), len(g), 3))
        for c, q in enumerate(qs):
            centres[c] = model.kinematics(q, d).geom_xpos[g]
        boxes = _boxes(centres, model.model.geom_rbound[g], camera)
        return self._look_up(boxes, camera, uv, stride, lambda c: model.kinematics(qs[c], d))

    def _look_up(self, boxes: np.ndarray, camera: Camera, uv: np.ndarray, stride: int, posed):
        """Body ids (C, N) and depths (C, N), m, at the grid points nearest to pixels ``uv``
        (C, N, 2), pose c's grid on its box ``boxes[c]`` (every ``stride``-th pixel from the
        corner): a ray through each grid point looked up, one ``mj_multiRay`` a pose
        (``posed(c)``: the MjData posed as pose c, kinematics done)."""
        C, N = uv.shape[:2]
        u0, v0, u1, v1 = boxes.T
        h, w = -(-np.maximum(v1 - v0, 0) // stride), -(-np.maximum(u1 - u0, 0) // stride)
        j = np.round((uv[..., 0] - u0[:, None]) / stride)
        i = np.round((uv[..., 1] - v0[:, None]) / stride)
        # (A comparison with NaN is false: a point behind the camera is not inside.)
        inside = (i >= 0) & (i < h[:, None]) & (j >= 0) & (j < w[:, None])
        pose, point = np.nonzero(inside)
        pu = u0[pose] + j[pose, point].astype(np.int64) * stride
        pv = v0[pose] + i[pose, point].astype(np.int64) * stride
        W, H = camera.width, camera.height
        cells, back = np.unique((pose * H + pv) * W + pu, return_inverse=True)
        cell_pose, pixel = np.divmod(cells, H * W)
        rays = camera.rays(np.stack([pixel % W, pixel // W], axis=1).astype(float))
        geomid, dist = np.empty(len(cells), np.int32), np.empty(len(cells))
        ends = np.searchsorted(cell_pose, np.arange(C + 1))
        for c in np.flatnonzero(ends[1:] > ends[:-1]):
            mine = slice(ends[c], ends[c + 1])
            self._multi_ray(posed(c), camera, rays[mine], geomid[mine], dist[mine])
        cell_body, cell_depth = self._seen(geomid, dist)
        body = np.full((C, N), -1, np.int16)
        depth = np.full((C, N), np.inf, np.float32)
        body[pose, point], depth[pose, point] = cell_body[back], cell_depth[back]
        return body, depth

    def _cast(self, data: mujoco.MjData, camera: Camera, uv: np.ndarray):
        """Body ids (N,) int16 (-1: none) and camera depths (N,) float32 seen through pixels
        ``uv`` (N, 2)."""
        geomid, dist = np.empty(len(uv), np.int32), np.empty(len(uv))
        self._multi_ray(data, camera, camera.rays(uv), geomid, dist)
        return self._seen(geomid, dist)

    def _multi_ray(self, data, camera: Camera, rays: np.ndarray, geomid, dist) -> None:
        """``mj_multiRay`` from the camera along ``rays`` (N, 3) into ``geomid`` and ``dist``."""
        mujoco.mj_multiRay(
            self.model.model, data, camera.position, np.ascontiguousarray(rays).ravel(),
            self._group, 1, -1, geomid, dist, None, len(rays), 1e6,
        )  # fmt: skip

    def _seen(self, geomid: np.ndarray, dist: np.ndarray):
        """Body ids int16 (-1: none) and camera depths float32 of rays' hits (geoms, distances)."""
        hit = geomid >= 0
        body = np.full(len(geomid), -1, np.int16)
        body[hit] = self._geom_body[geomid[hit]]
        # The rays have unit camera z, so the distance along them is the camera depth.
        return body, np.where(hit, dist, np.inf).astype(np.float32)

    def __call__(self, data: mujoco.MjData, camera: Camera, stride: int = 1) -> Maps:
        """Maps of the model posed in ``data`` (kinematics done) seen by ``camera``.

        With ``stride`` > 1 a ray is cast through every ``stride``-th pixel of the model's
        bounding box only (a grid with its origin at the box's corner).
        """
        W, H = camera.width, camera.height
        u0, v0, u1, v1 = _bounding_box(self.model, data, camera)
        if stride == 1:
            body = np.full((H, W), -1, np.int16)
            depth = np.full((H, W), np.inf, np.float32)
        if u1 <= u0 or v1 <= v0:
            if stride == 1:
                return Maps(body, depth)
            return Maps(
                np.full((0, 0), -1, np.int16), np.full((0, 0), np.inf, np.float32), u0, v0, stride
            )
        vv, uu = np.mgrid[v0:v1:stride, u0:u1:stride]
        shape = vv.shape
        uv = np.stack([uu.ravel(), vv.ravel()], axis=1).astype(float)
        sub_body, sub_depth = self._cast(data, camera, uv)
        if stride > 1:
            return Maps(sub_body.reshape(shape), sub_depth.reshape(shape), u0, v0, stride)
        body[v0:v1, u0:u1] = sub_body.reshape(shape)
        depth[v0:v1, u0:u1] = sub_depth.reshape(shape)
        return Maps(body, depth)


class MovedMaps:
    """The maps of poses that differ from a base pose in a few bodies, as
    ``RaycastMaps(model)(data, camera, stride)`` gives them, with rays cast only where the
    moved bodies' projections fall (in the base pose or in the new one): elsewhere the base
    pose's rays are reused. For a search that moves one joint at a time.

    Parameters
    ----------
    rays : RaycastMaps
    data : mujoco.MjData
        The base pose (kinematics done); its geom positions are copied.
    camera : Camera
    stride : int
    """

    def __init__(self, rays: RaycastMaps, data: mujoco.MjData, camera: Camera, stride: int):
        self.rays, self.camera, self.stride = rays, camera, stride
        self._xpos = data.geom_xpos.copy()  # the base pose's geoms
        self._body = np.full((camera.height, camera.width), -1, np.int16)
        self._depth = np.full((camera.height, camera.width), np.inf, np.float32)
        self._known = np.zeros((camera.height, camera.width), bool)
        self._base_boxes: dict = {}  # geoms' ids (bytes) -> their box in the base pose
        self._last = None

    def _region(self, data: mujoco.MjData, geoms: np.ndarray) -> tuple[int, int, int, int]:
        """Where ``geoms`` project in the base pose or in ``data``'s (u0, v0, u1, v1)."""
        model = self.rays.model
        now = _bounding_box(model, data, self.camera, geoms=geoms)
        # Keyed by the ids themselves: a key of id(geoms) went stale once the array was freed
        # and another took its address (a flaky test: a box of other geoms, and more rays).
        key = np.asarray(geoms, np.int64).tobytes()
        if key not in self._base_boxes:
            self._base_boxes[key] = _bounding_box(model, data, self.camera, geoms=geoms,
                                                  xpos=self._xpos)  # fmt: skip
        base = self._base_boxes[key]
        return (
            min(now[0], base[0]),
            min(now[1], base[1]),
            max(now[2], base[2]),
            max(now[3], base[3]),
        )

    def __call__(self, data: mujoco.MjData, geoms: np.ndarray) -> Maps:
        """The maps of the pose in ``data`` (kinematics done), which moves only ``geoms`` (ids,
        whose box in the base pose is kept for the next call with the same ids) from the base
        pose."""
        model, s = self.rays.model, self.stride
        u0, v0, u1, v1 = _bounding_box(model, data, self.camera)
        if u1 <= u0 or v1 <= v0:
            return self.rays(data, self.camera, s)
        vv, uu = np.mgrid[v0:v1:s, u0:u1:s]
        ru0, rv0, ru1, rv1 = self._region(data, geoms)
        moved = (uu >= ru0) & (uu < ru1) & (vv >= rv0) & (vv < rv1)
        cast = moved | ~self._known[vv, uu]
        body, depth = self._body[vv, uu], self._depth[vv, uu]
        uv = np.stack([uu[cast], vv[cast]], axis=1).astype(float)
        body[cast], depth[cast] = self.rays._cast(data, self.camera, uv)
        # Rays outside the moved region see the base pose: remember them for the next pose.
        keep = cast & ~moved
        self._body[vv[keep], uu[keep]] = body[keep]
        self._depth[vv[keep], uu[keep]] = depth[keep]
        self._known[vv[keep], uu[keep]] = True
        self._last = (data.geom_xpos.copy(), (ru0, rv0, ru1, rv1))
        return Maps(body, depth, u0, v0, s)

    def accept(self) -> None:
        """The pose of the last call becomes the base."""
        xpos, (ru0, rv0, ru1, rv1) = self._last
        self._known[rv0:rv1, ru0:ru1] = False
        self._xpos = xpos
        self._base_boxes.clear()


def surface_normals(model: BodyModel, data: mujoco.MjData, camera: Camera,
                    points: np.ndarray) -> np.ndarray:  # fmt: skip
    """Unit normals (N, 3) of the model's surface where the camera sees world ``points``
    (N, 3), m: one ``mj_multiRay`` from the camera toward them; NaN where a ray misses."""
    n = len(points)
    vec = np.ascontiguousarray(np.asarray(points, float) - camera.position).ravel()
    geomid = np.empty(n, np.int32)
    dist = np.empty(n)
    normal = np.empty(3 * n)
    mujoco.mj_multiRay(
        model.model, data, camera.position, vec, _body_group(model), 1, -1, geomid, dist, normal,
        n, 1e6,
    )  # fmt: skip
    out = normal.reshape(n, 3)
    out[geomid < 0] = np.nan
    return out


class RenderMaps:
    """Region and depth maps from one offscreen render pass (needs OpenGL, e.g. MUJOCO_GL=egl).

    Parameters
    ----------
    model : BodyModel
    width, height : int
        Image size, pixels.
    """

    def __init__(self, model: BodyModel, width: int, height: int):
        from .render import GLContext  # imported here: OpenGL only when this class is used

        self.model = model
        m = model.model
        self.width, self.height = width, height
        self._ctx = GLContext(m, width, height)
        self._scene = mujoco.MjvScene(m, maxgeom=max(1000, 2 * m.ngeom))
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = 0
        self._option.geomgroup[BODY_GROUP] = 1
        self._option.sitegroup[:] = 0
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = model.cam_id
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False
        self._rgb = np.empty((height, width, 3), np.uint8)
        self._depth = np.empty((height, width), np.float32)

    def __call__(self, data: mujoco.MjData, camera: Camera) -> Maps:
        m = self.model.model
        set_mujoco_camera(m, data, self.model.cam_id, camera)
        mujoco.mjv_updateScene(
            m, data, self._option, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        with self._ctx.current():
            mujoco.mjr_render(self._ctx.rect, self._scene, self._ctx.con)
            mujoco.mjr_readPixels(self._rgb, self._depth, self._ctx.rect, self._ctx.con)
        seg = (
            self._rgb[..., 0].astype(np.int32)
            | (self._rgb[..., 1].astype(np.int32) << 8)
            | (self._rgb[..., 2].astype(np.int32) << 16)
        )
        seg_to_body = np.full(self._scene.ngeom + 1, -1, np.int16)
        for i in range(self._scene.ngeom):
            g = self._scene.geoms[i]
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                seg_to_body[g.segid + 1] = m.geom_bodyid[g.objid]
        body = seg_to_body[np.clip(seg, 0, self._scene.ngeom)][::-1]
        depth = linear_depth(m, self._depth)[::-1]
        depth = np.where(body >= 0, depth, np.inf).astype(np.float32)
        return Maps(np.ascontiguousarray(body), np.ascontiguousarray(depth))

    def close(self) -> None:
        self._ctx.close()


def linear_depth(m: mujoco.MjModel, buffer: np.ndarray) -> np.ndarray:
    """Camera z, m, from an OpenGL depth buffer read with MuJoCo's zero-far depth map."""
    extent = m.stat.extent
    near = np.float64(m.vis.map.znear * extent)
    far = np.float64(m.vis.map.zfar * extent)
    c = -0.5 * (-(far + near) / (far - near)) - 0.5
    d = -0.5 * (-(2 * far * near) / (far - near))
    return (d / (buffer.astype(np.float64) + c)).astype(np.float32)


_ROUND = tuple(int(g) for g in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER,
                                 mujoco.mjtGeom.mjGEOM_SPHERE))  # fmt: skip


def projected_areas(model: BodyModel, data: mujoco.MjData, camera: Camera) -> np.ndarray:
    """(nbody,) pixels each body would cover if nothing hid it (an estimate from its geoms).

    Capsules and spheres by their projected outline at their mean depth; boxes by the convex
    hull of their projected corners. Visible pixels over this say how hidden a part is.
    """
    import cv2

    m = model.model
    areas = np.zeros(m.nbody)
    f = camera.focal
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    for g in np.flatnonzero(model.body_geom_mask):
        t = int(m.geom_type[g])
        size = m.geom_size[g]
        pos = data.geom_xpos[g]
        mat = data.geom_xmat[g].reshape(3, 3)
        z = camera.to_camera(pos[None])[0, 2]
        if z <= 1e-3:
            continue
        if t in _ROUND:
            half = size[1] if t != int(mujoco.mjtGeom.mjGEOM_SPHERE) else 0.0
            ends = camera.project(np.stack([pos + half * mat[:, 2], pos - half * mat[:, 2]]))
            rho = f * size[0] / z
            length = float(np.linalg.norm(ends[0] - ends[1])) if np.isfinite(ends).all() else 0.0
            areas[m.geom_bodyid[g]] += 2 * rho * length + np.pi * rho * rho
        else:  # boxes, and anything else by its bounding box
            pts = camera.project(pos + (corners * size[:3]) @ mat.T)
            if np.isfinite(pts).all():
                hull = cv2.convexHull(pts.astype(np.float32))
                areas[m.geom_bodyid[g]] += float(cv2.contourArea(hull))
    return areas


def near_occluder(maps: Maps, margin: int, tol: float = 0.03) -> np.ndarray:
    """Grid points within ``margin`` grid steps of another body that lies in front.

    Parameters
    ----------
    maps : Maps
    margin : int
        Grid steps (a square neighbourhood of side ``2 * margin + 1``).
    tol : float
        How much nearer the other body must be, m (a limb's own curvature and the joint
        between two parts stay below it).

    Returns
    -------
    (h, w) ndarray of bool
    """
    body = maps.body.astype(np.int16)
    kernel = np.ones((2 * margin + 1, 2 * margin + 1), np.uint8)
    seen = body >= 0
    highest = cv2.dilate(np.where(seen, body, -1).astype(np.int16), kernel)
    lowest = cv2.erode(np.where(seen, body, np.iinfo(np.int16).max).astype(np.int16), kernel)
    other = seen & ((highest != body) | (lowest != body))
    depth = np.where(np.isfinite(maps.depth), maps.depth, 1e3).astype(np.float32)
    nearer = cv2.erode(depth, kernel) < depth - tol
    return other & nearer
