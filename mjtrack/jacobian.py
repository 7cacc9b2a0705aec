"""Point Jacobians of the posed model and the paper's image rows G J (equations 7 to 11).

For a point p on body k, ``J_p = J_t(k) + J_r(k) x (p - x_k)``: one ``mj_jacBody`` per body
serves every pixel of that body.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .camera import Camera


def point_jacobians(
    m: mujoco.MjModel, d: mujoco.MjData, bodies: np.ndarray, points: np.ndarray, basis: np.ndarray
) -> np.ndarray:
    """Jacobians of world points with respect to the parameter velocities.

    Parameters
    ----------
    m, d : mujoco.MjModel, mujoco.MjData
        The model, posed (kinematics done).
    bodies : (N,) ndarray of int
        The body each point is attached to.
    points : (N, 3) ndarray
        World positions, m.
    basis : (nv, k) ndarray
        Parameter directions in dof space (see :meth:`mjtrack.params.ParamSet.basis`).

    Returns
    -------
    (N, 3, k) ndarray
        d point / d parameter: m per rad for rotations, m per m for translations.
    """
    ids, inverse = np.unique(bodies, return_inverse=True)
    jt, jr = body_jacobians(m, d, ids, basis)
    w = jr[inverse]  # (N, 3, k): angular velocity of each point's body per parameter
    r = (points - d.xpos[bodies])[:, :, None]  # (N, 3, 1): lever arm from the body origin
    out = jt[inverse]
    # out += omega x r, component by component
    out[:, 0] += w[:, 1] * r[:, 2] - w[:, 2] * r[:, 1]
    out[:, 1] += w[:, 2] * r[:, 0] - w[:, 0] * r[:, 2]
    out[:, 2] += w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]
    return out


def image_rows(camera: Camera, points: np.ndarray, jac: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """The rows G J of the brightness constraint, one per point.

    With camera coordinates (x, y, z), image offsets (X, Y) from the principal point in pixels and
    the brightness gradient (E_X, E_Y) in grey levels per pixel, ``G = (f E_X / z, f E_Y / z,
    -(X E_X + Y E_Y) / z)`` (the paper's (8), with X, Y in the units of f) applied to the
    camera-frame point velocity ``R J``.

    Parameters
    ----------
    camera : Camera
    points : (N, 3) ndarray
        World positions, m.
    jac : (N, 3, k) ndarray
        Point Jacobians in world coordinates.
    grad : (N, 2) ndarray
        Brightness gradient (E_X, E_Y) at each point's image position.

    Returns
    -------
    (N, k) ndarray
        Grey levels per unit parameter change.
    """
    pc = camera.to_camera(points)
    z = pc[:, 2]
    f = camera.focal
    X = f * pc[:, 0] / z
    Y = f * pc[:, 1] / z
    ex, ey = grad[:, 0], grad[:, 1]
    G = np.stack([f * ex / z, f * ey / z, -(X * ex + Y * ey) / z], axis=1)
    Gw = G @ camera.rotation  # row vector in world coordinates
    return np.einsum("ni,nik->nk", Gw, jac)


def body_jacobians(m: mujoco.MjModel, d: mujoco.MjData, ids: np.ndarray, basis: np.ndarray):
    """Translational and rotational Jacobians (B, 3, k) of the bodies ``ids`` per parameter."""
    k = basis.shape[1]
    jt = np.empty((len(ids), 3, k))
    jr = np.empty((len(ids), 3, k))
    jacp = np.empty((3, m.nv))
    jacr = np.empty((3, m.nv))
    for i, b in enumerate(ids):
        mujoco.mj_jacBody(m, d, jacp, jacr, int(b))
        jt[i] = jacp @ basis
        jr[i] = jacr @ basis
    return jt, jr


def group_rows(bodies: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """(body ids, row order, bounds): rows ``order[bounds[i]:bounds[i+1]]`` lie on ``ids[i]``.

    ``order`` is None where the rows are sorted by body already: then the rows
    ``bounds[i]:bounds[i+1]`` do, a slice (no gather; the tracker sorts its rows so).
    """
    ids, inverse = np.unique(bodies, return_inverse=True)
    order = None
    if np.any(inverse[1:] < inverse[:-1]):
        order = np.argsort(inverse, kind="stable")
        inverse = inverse[order]
    bounds = np.searchsorted(inverse, np.arange(len(ids) + 1))
    return ids, order, bounds


def group_slices(groups: tuple) -> list:
    """The rows of each body of :func:`group_rows`' ``groups``: a slice or an index array."""
    _, order, bounds = groups
    if order is None:
        return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    return [order[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def brightness_rows(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    bodies: np.ndarray,
    points: np.ndarray,
    basis: np.ndarray,
    camera: Camera,
    grad: np.ndarray,
    groups: tuple | None = None,
) -> np.ndarray:
    """The rows G J of :func:`image_rows` without forming the point Jacobians.

    ``G . (J_t + omega x r) = G . J_t + (r x G) . omega``: per body, one (n, 6) @ (6, k)
    product. Same arguments as :func:`point_jacobians` and :func:`image_rows`; ``groups``
    is :func:`group_rows` of ``bodies``, when the caller keeps it.
    """
    pc = camera.to_camera(points)
    z = pc[:, 2]
    f = camera.focal
    ex, ey = grad[:, 0], grad[:, 1]
    G = np.stack(
        [f * ex / z, f * ey / z, -(f * pc[:, 0] * ex + f * pc[:, 1] * ey) / (z * z)], axis=1
    )
    groups = groups if groups is not None else group_rows(bodies)
    jt, jr = body_jacobians(m, d, groups[0], basis)
    J6 = np.concatenate([jt, jr], axis=1)  # (B, 6, k)
    GG = np.empty((len(points), 6))
    GG[:, :3] = G @ camera.rotation  # the row vector G in world coordinates
    r = points - d.xpos[bodies]
    GG[:, 3] = r[:, 1] * GG[:, 2] - r[:, 2] * GG[:, 1]  # r x G (np.cross is slower here)
    GG[:, 4] = r[:, 2] * GG[:, 0] - r[:, 0] * GG[:, 2]
    GG[:, 5] = r[:, 0] * GG[:, 1] - r[:, 1] * GG[:, 0]
    A = np.empty((len(points), basis.shape[1]))
    for i, rows in enumerate(group_slices(groups)):
        A[rows] = GG[rows] @ J6[i]
    return A


def projection_jacobian(camera: Camera, points: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """d (u, v) / d parameter (N, 2, k), pixels per unit parameter change (the paper's (2))."""
    pc = camera.to_camera(points)
    z = pc[:, 2]
    f = camera.focal
    jc = np.einsum("ij,njk->nik", camera.rotation, jac)
    du = f * (jc[:, 0] - (pc[:, 0] / z)[:, None] * jc[:, 2]) / z[:, None]
    dv = f * (jc[:, 1] - (pc[:, 1] / z)[:, None] * jc[:, 2]) / z[:, None]
    return np.stack([du, dv], axis=1)
