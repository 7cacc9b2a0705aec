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
    k = basis.shape[1]
    out = np.empty((len(points), 3, k))
    jacp = np.empty((3, m.nv))
    jacr = np.empty((3, m.nv))
    for b in np.unique(bodies):
        mujoco.mj_jacBody(m, d, jacp, jacr, int(b))
        idx = np.flatnonzero(bodies == b)
        jt = jacp @ basis  # (3, k)
        jr = jacr @ basis
        r = points[idx] - d.xpos[b]  # (n, 3)
        # omega x r for every parameter column: (n, k, 3) -> (n, 3, k)
        cross = np.cross(jr.T[None, :, :], r[:, None, :]).transpose(0, 2, 1)
        out[idx] = jt[None] + cross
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


def projection_jacobian(camera: Camera, points: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """d (u, v) / d parameter (N, 2, k), pixels per unit parameter change (the paper's (2))."""
    pc = camera.to_camera(points)
    z = pc[:, 2]
    f = camera.focal
    jc = np.einsum("ij,njk->nik", camera.rotation, jac)
    du = f * (jc[:, 0] - (pc[:, 0] / z)[:, None] * jc[:, 2]) / z[:, None]
    dv = f * (jc[:, 1] - (pc[:, 1] / z)[:, None] * jc[:, 2]) / z[:, None]
    return np.stack([du, dv], axis=1)
