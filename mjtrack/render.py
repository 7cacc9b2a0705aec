"""Offscreen OpenGL rendering: one context per renderer, made current before every call.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported; ``mjtrack``
sets it to ``egl`` (headless) unless the user chose another.
"""

from __future__ import annotations

import contextlib
import os

import mujoco
import numpy as np

from .camera import Camera, set_mujoco_camera
from .errors import MjtrackError


class GLContext:
    """An offscreen OpenGL context with a MuJoCo render context for model ``m``."""

    def __init__(self, m: mujoco.MjModel, width: int, height: int):
        if width > m.vis.global_.offwidth or height > m.vis.global_.offheight:
            m.vis.global_.offwidth = max(width, m.vis.global_.offwidth)
            m.vis.global_.offheight = max(height, m.vis.global_.offheight)
        try:
            self._gl = mujoco.GLContext(width, height)
            self._gl.make_current()
        except Exception as exc:
            backend = os.environ.get("MUJOCO_GL", "")
            msg = " ".join(str(exc).split())
            raise MjtrackError(
                f"OpenGL rendering is unavailable (MUJOCO_GL={backend or 'unset'}): {msg}"
            ) from None
        self.con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self.rect = mujoco.MjrRect(0, 0, width, height)

    @contextlib.contextmanager
    def current(self):
        """Make this context current (several may exist) for the duration of the block."""
        self._gl.make_current()
        yield

    def close(self) -> None:
        """Free the render context with its own OpenGL context current, then the context.

        Freeing it with another context current would delete that context's objects.
        """
        if getattr(self, "con", None) is not None:
            self._gl.make_current()
            self.con.free()
            self.con = None
            self._gl.free()

    def __del__(self):
        try:
            self.close()
        except Exception:  # at interpreter exit EGL may already be gone
            pass


class SceneRenderer:
    """Renders a model's scene in colour from a :class:`~mjtrack.camera.Camera`.

    Parameters
    ----------
    m : mujoco.MjModel
        A model with at least one camera; camera ``cam_id`` is moved to each view.
    width, height : int
        Image size, pixels.
    cam_id : int
        The camera to use (the last one by default).
    shadows : bool
        Render shadows of lights that cast them.
    """

    def __init__(
        self,
        m: mujoco.MjModel,
        width: int,
        height: int,
        *,
        cam_id: int = -1,
        shadows: bool = True,
        geomgroups=(0, 1, 2, 3),
    ):
        self.m = m
        self.width, self.height = width, height
        self.cam_id = cam_id if cam_id >= 0 else m.ncam - 1
        self._ctx = GLContext(m, width, height)
        self._scene = mujoco.MjvScene(m, maxgeom=max(1000, 2 * m.ngeom))
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = 0
        for g in geomgroups:
            self._option.geomgroup[g] = 1
        self._option.sitegroup[:] = 0
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = self.cam_id
        self._rgb = np.empty((height, width, 3), np.uint8)

    def render(self, data: mujoco.MjData, camera: Camera) -> np.ndarray:
        """An RGB image (H, W, 3) uint8, top row first, of the scene posed in ``data``."""
        set_mujoco_camera(self.m, data, self.cam_id, camera)
        mujoco.mjv_updateScene(
            self.m, data, self._option, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        with self._ctx.current():
            mujoco.mjr_render(self._ctx.rect, self._scene, self._ctx.con)
            mujoco.mjr_readPixels(self._rgb, None, self._ctx.rect, self._ctx.con)
        return np.ascontiguousarray(self._rgb[::-1])

    def close(self) -> None:
        self._ctx.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
