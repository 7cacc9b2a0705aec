"""Re-animation (the paper's Section 6.4, Fig. 17): the tracked series replayed on the model.

The untracked limbs of the far side replay the tracked ones, half a gait period later for
walking or alike for standing up; a camera follows the root, over a floor, with shadows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from .body import scene_xml
from .camera import Camera
from .errors import MjtrackError, unknown_name
from .model import BodyModel
from .motions import gaussian_smooth
from .result import estimated_joints
from .symmetry import complete_sides
from .video import write_video

VIEWS = ("side", "front", "orbit")


def tracked_side(result: dict) -> str:
    """The camera side the result tracked ("left" or "right"), from its settings."""
    from .settings import tomllib

    side = tomllib.loads(str(result["settings"])).get("track", {}).get("side", "right")
    return side if side in ("left", "right") else "right"


def completed_series(
    model: BodyModel, result: dict, mirror: str
) -> tuple[np.ndarray, str, float | None]:
    """The result's qpos with the far side completed by ``mirror`` (see complete_sides)."""
    estimated = estimated_joints(result)
    side = tracked_side(result)
    qadr = {n: int(model.model.jnt_qposadr[j]) for j, n in enumerate(model.joint_names)}
    return complete_sides(model.joint_names, qadr, result["qpos"], estimated, side, mirror,
                          float(result["fps"]))  # fmt: skip


def follow_cameras(model: BodyModel, qpos: np.ndarray, fps: float, *, view: str, width: int,
                   height: int, distance: float = 3.6) -> list[Camera]:  # fmt: skip
    """Cameras that follow the (smoothed) root: from the right side, the front, or orbiting."""
    if view not in VIEWS:
        raise unknown_name("view", view, VIEWS, where="--view")
    m = model.model
    adr = [m.jnt_qposadr[model.joint_id(n)] for n in ("root_x", "root_y", "root_z")]
    root = qpos[:, adr].astype(float)
    smooth = np.stack([gaussian_smooth(root[:, i], max(1.0, 0.5 * fps)) for i in range(3)], axis=1)
    yaw = float(np.mean(qpos[:, m.jnt_qposadr[model.joint_id("root_yaw")]]))
    cams = []
    for i, c in enumerate(smooth):
        if view == "side":
            az = yaw - math.pi / 2  # the body's right
        elif view == "front":
            az = yaw
        else:
            az = yaw - math.pi / 2 + 2 * math.pi * i / max(len(smooth), 1)
        target = np.array([c[0], c[1], 0.9 * c[2] + 0.05])
        pos = target + np.array([distance * math.cos(az), distance * math.sin(az), 0.45])
        cams.append(Camera.look_at(pos, target, width=width, height=height, fovy=40.0))
    return cams


def animate(
    result: dict,
    out: str | Path,
    *,
    mirror: str = "auto",
    view: str = "side",
    width: int = 480,
    height: int = 360,
    progress: Callable[[int], None] | None = None,
) -> tuple[int, str]:
    """Render the result as an animation (.mp4 or .gif); returns (frames, mirror mode used).

    Parameters
    ----------
    result : dict
        A result file's arrays (:func:`mjtrack.result.load_npz`).
    out : path
        The animation file, .mp4 or .gif.
    mirror : {"auto", "half-period", "copy", "none"}
    view : {"side", "front", "orbit"}
    width, height : int
        Frame size, pixels.
    progress : callable, optional
        Called with the number of frames rendered.
    """
    from .render import SceneRenderer

    body = BodyModel(str(result["model_xml"]), source="model_xml of the result")
    qpos, used, period = completed_series(body, result, mirror)
    fps = float(result["fps"])
    cams = follow_cameras(body, qpos, fps, view=view, width=width, height=height)
    xml = scene_xml("human.xml", extra_worldbody=_SHADOW_LIGHT)
    try:
        scene = mujoco.MjModel.from_xml_string(xml, assets={"human.xml": body.xml.encode()})
    except ValueError as exc:
        raise MjtrackError(f"the result's model does not compile in a scene: {exc}") from None
    data = mujoco.MjData(scene)

    def frames():
        with SceneRenderer(scene, width, height, shadows=True) as renderer:
            for i, (q, cam) in enumerate(zip(qpos, cams, strict=True)):
                data.qpos[:] = q
                mujoco.mj_kinematics(scene, data)
                yield renderer.render(data, cam)
                if progress is not None:
                    progress(i + 1)

    n = write_video(out, frames(), fps)
    label = used if used != "half-period" else f"half-period ({period:.2f} s gait period)"
    return n, label


_SHADOW_LIGHT = (
    '    <light name="key" pos="2 -3 5" dir="-0.3 0.5 -1" directional="true" castshadow="true"'
    ' diffuse="0.5 0.5 0.5"/>\n'
)
