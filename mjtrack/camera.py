"""The pinhole camera: projection, back-projection and the conventions between them.

Camera coordinates are the paper's (and OpenCV's): x right, y down, z forward along the optical
axis, so a point in front of the camera has z > 0. Pixel coordinates are (u, v) = (column, row)
with the centre of pixel [row, col] at (col, row), so ``image[round(v), round(u)]`` is the
pixel a point lands in; row 0 is the top of the image. MuJoCo's cameras look down their -z axis
with y up; :meth:`Camera.mujoco_pose` converts.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from .errors import MjtrackError


@dataclasses.dataclass(frozen=True)
class Camera:
    """A pinhole camera with square pixels and the principal point at the image centre.

    Attributes
    ----------
    width, height : int
        Image size, pixels.
    focal : float
        Focal length, pixels.
    position : (3,) ndarray
        Optical centre in world coordinates, m.
    rotation : (3, 3) ndarray
        Rows are the camera's x (right), y (down) and z (forward) axes in world coordinates, so
        ``p_cam = rotation @ (p_world - position)``.
    """

    width: int
    height: int
    focal: float
    position: np.ndarray
    rotation: np.ndarray

    @classmethod
    def look_at(
        cls,
        position,
        target,
        *,
        width: int,
        height: int,
        fovy: float | None = None,
        focal: float | None = None,
        up=(0.0, 0.0, 1.0),
    ) -> Camera:
        """A camera at ``position`` looking at ``target``.

        Parameters
        ----------
        position, target : (3,) array_like
            World coordinates, m.
        width, height : int
            Image size, pixels.
        fovy : float, optional
            Vertical field of view, degrees. Give this or ``focal``.
        focal : float, optional
            Focal length, pixels.
        up : (3,) array_like
            The world direction that appears up in the image.
        """
        if (fovy is None) == (focal is None):
            raise MjtrackError("camera: give exactly one of fovy (degrees) and focal (pixels)")
        if focal is None:
            if not 1.0 <= fovy <= 170.0:
                raise MjtrackError(f"camera: fovy {fovy} degrees is not in [1, 170]")
            focal = 0.5 * height / math.tan(math.radians(fovy) / 2)
        position = np.asarray(position, float)
        forward = np.asarray(target, float) - position
        norm = np.linalg.norm(forward)
        if norm < 1e-9:
            raise MjtrackError("camera: position and look_at are the same point")
        forward /= norm
        right = np.cross(forward, np.asarray(up, float))
        if np.linalg.norm(right) < 1e-6:
            raise MjtrackError("camera: the up direction is parallel to the viewing direction")
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        return cls(width, height, float(focal), position, np.stack([right, down, forward]))

    @property
    def fovy(self) -> float:
        """Vertical field of view, degrees."""
        return math.degrees(2 * math.atan(0.5 * self.height / self.focal))

    @property
    def centre(self) -> tuple[float, float]:
        """Principal point (cx, cy), pixels."""
        return (self.width - 1) / 2, (self.height - 1) / 2

    def resized(self, width: int, height: int) -> Camera:
        """The same camera for the image resized to ``width`` x ``height`` (pixel centres
        scale about the image centre, as ``cv2.resize`` maps them)."""
        return Camera(width, height, self.focal * width / self.width, self.position, self.rotation)

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3), m, to camera coordinates (N, 3), m."""
        return (np.asarray(points) - self.position) @ self.rotation.T

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3), m, to pixel coordinates (N, 2); NaN behind the camera."""
        return self.image_of(self.to_camera(points))

    def image_of(self, pc: np.ndarray) -> np.ndarray:
        """Camera coordinates (N, 3), m, to pixel coordinates (N, 2); NaN behind the camera."""
        z = pc[:, 2:3]
        behind = z[:, 0] <= 1e-9
        if behind.any():  # a division by NaN gives NaN, quietly
            z = np.where(behind[:, None], np.nan, z)
        uv = self.focal * pc[:, :2]  # in place from here: the tracker projects a lot
        uv /= z
        uv += np.asarray(self.centre)
        return uv

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """World directions (N, 3) through pixels ``uv`` (N, 2), scaled to unit camera z.

        A point at camera depth z on the ray through ``uv`` is ``position + z * ray``.
        """
        cx, cy = self.centre
        d = np.empty((len(uv), 3))
        d[:, 0] = (uv[:, 0] - cx) / self.focal
        d[:, 1] = (uv[:, 1] - cy) / self.focal
        d[:, 2] = 1.0
        return d @ self.rotation

    def back_project(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) with camera depths (N,), m, to world points (N, 3), m."""
        return self.position + depth[:, None] * self.rays(uv)

    def mujoco_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and quaternion (4,) of the equivalent MuJoCo camera (looks down -z)."""
        xmat = np.stack([self.rotation[0], -self.rotation[1], -self.rotation[2]], axis=1)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, xmat.ravel())
        return self.position.copy(), quat


def set_mujoco_camera(m: mujoco.MjModel, data: mujoco.MjData, cam_id: int, camera: Camera) -> None:
    """Place world camera ``cam_id`` at ``camera``'s pose and field of view, in model and data."""
    pos, quat = camera.mujoco_pose()
    m.cam_pos[cam_id] = pos
    m.cam_quat[cam_id] = quat
    m.cam_fovy[cam_id] = camera.fovy
    mujoco.mj_camlight(m, data)  # mj_kinematics does not update cameras
