"""Procedural motions with ground truth: walking, stairs, standing up from a chair, a corner.

Each motion is smooth and periodic where the real one is: joint angles are sums of smooth
periodic bumps over the gait phase, the left side half a period behind the right, and the root
path follows from the feet: the stance foot does not slide and the lower foot stays on the
ground (or on the stairs). Angles are radians, lengths metres, time seconds.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .body import SIDES
from .errors import unknown_name
from .model import BodyModel

MOTIONS = ("walk", "stairs", "chair", "corner")

#: Default camera azimuth per motion, degrees from the person's right side toward their front:
#: enough to see both sides; the corner's camera sees the right side before and after the
#: 90 degree left turn, at 45 degrees from the front and then from the back.
CAMERA_AZIMUTH = {"walk": 25.0, "stairs": 25.0, "chair": 25.0, "corner": 45.0}

#: Staircase: riser and tread, m; and the number of steps.
STAIR_RISE, STAIR_TREAD, STAIR_STEPS = 0.15, 0.30, 20


@dataclasses.dataclass(frozen=True)
class Motion:
    """A generated motion.

    Attributes
    ----------
    name : str
    qpos : (T, nq) ndarray
        Pose per frame, rad and m.
    camera : str
        "follow" (the camera travels with the person, as a tracking shot) or "fixed".
    props : dict
        Scene props: ``stairs`` (x of the top step's edge, top height) or ``chair``
        (seat centre x, seat height).
    profile : str
        The paper's parameter profile for this motion.
    mirror : str
        How the two sides relate: "half-period" (gait) or "copy" (both alike).
    """

    name: str
    qpos: np.ndarray
    camera: str
    props: dict
    profile: str
    mirror: str = "half-period"
    root: np.ndarray | None = None  # (T, 3) pelvis path, m


def _bump(phase: np.ndarray, centre: float, kappa: float) -> np.ndarray:
    """A smooth periodic bump, 1 at ``centre``, width set by ``kappa``."""
    return np.exp(kappa * (np.cos(phase - centre) - 1.0))


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6 * x - 15) + 10)


def _walk_angles(phase: np.ndarray, *, stairs: bool = False, arm_swing: float = 1.0) -> dict:
    """Joint angles of one leg and the opposite arm over the gait phase (heel strike at pi/2)."""
    if stairs:
        return {
            "hip_flex": 0.22 + 0.22 * np.sin(phase),
            "knee": 0.20 + 0.85 * _bump(phase, 5.6, 2.0) + 0.45 * _bump(phase, 2.9, 2.0),
            "ankle": 0.12 * np.sin(phase + 1.0),
            "shoulder_flex": 0.10 - 0.15 * arm_swing * np.sin(phase),
            "elbow": 0.40 - 0.10 * np.sin(phase),
        }
    return {
        "hip_flex": 0.08 + 0.32 * np.sin(phase),
        "knee": 0.08 + 0.98 * _bump(phase, 5.75, 3.0) + 0.25 * _bump(phase, 2.2, 5.0),
        "ankle": 0.10 * _bump(phase, 2.6, 3.0) - 0.25 * _bump(phase, 4.6, 6.0),
        "shoulder_flex": 0.05 - 0.28 * arm_swing * np.sin(phase),
        "elbow": 0.35 - 0.15 * arm_swing * np.sin(phase),
    }


def _gait_joints(t: np.ndarray, period: float, **kw) -> dict:
    joints = {}
    for side, offset in (("right", 0.0), ("left", np.pi)):
        phase = 2 * np.pi * t / period + offset
        for name, value in _walk_angles(phase, **kw).items():
            joints[f"{side}_{name}"] = value
    return joints


def _sole_points(model: BodyModel, qpos: np.ndarray) -> np.ndarray:
    """Heel and toe positions (T, 4, 3): left heel, left toe, right heel, right toe."""
    ids = [model.site_names.index(f"{s}_{p}") for s in SIDES for p in ("heel", "toe")]
    out = np.empty((len(qpos), 4, 3))
    for i, q in enumerate(qpos):
        out[i] = model.kinematics(q).site_xpos[ids]
    return out


def _plant_feet(
    model: BodyModel,
    qpos: np.ndarray,
    yaw: np.ndarray,
    dt: float,
    ground=lambda x: np.zeros_like(x),
    smooth: float = 0.0,
    smooth_speed: float = 0.0,
) -> np.ndarray:
    """Set the root path so the stance foot does not slide and the lower foot is on the ground.

    The stance foot is the lower one (relative to the pelvis). The pelvis moves forward at the
    speed the stance foot moves backward (smoothed over ``smooth_speed`` s); its height puts
    the stance sole on ``ground(x)`` (smoothed over ``smooth`` s).
    """
    ix, iy, iz = (
        model.model.jnt_qposadr[model.joint_id(n)] for n in ("root_x", "root_y", "root_z")
    )
    q = qpos.copy()
    q[:, ix] = q[:, iy] = 0.0
    q[:, iz] = model.model.qpos0[iz]
    soles = _sole_points(model, q)  # relative to the root's xy
    T = len(q)
    foot_z = soles[:, :, 2].reshape(T, 2, 2).min(axis=2)  # (T, 2): left, right
    stance = np.argmin(foot_z, axis=1)
    # Forward position of each foot along the heading, relative to the pelvis.
    heading = np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
    mid = soles.reshape(T, 2, 2, 3).mean(axis=2)  # (T, 2, 3)
    fwd = np.einsum("tfi,ti->tf", mid[:, :, :2], heading)
    speed = np.zeros(T)
    i = np.arange(1, T)
    speed[1:] = -(fwd[i, stance[1:]] - fwd[i - 1, stance[1:]]) / dt
    speed[0] = speed[1] if T > 1 else 0.0
    # The no-slip speed stops at each change of stance foot; a walker's body does not. Smooth
    # it over about a third of a step (the feet slide a little at the change).
    speed = np.maximum(speed, 0.0)
    if smooth_speed > 0 and T > 1:
        speed = gaussian_smooth(speed, smooth_speed / dt)
    step = speed * dt
    xy = np.zeros((T, 2))
    xy[1:] = np.cumsum(step[1:, None] * heading[1:], axis=0)
    q[:, ix], q[:, iy] = xy[:, 0], xy[:, 1]
    # Height: the lowest sole point of the stance foot on the ground under it.
    sole_world_x = xy[:, 0] + mid[np.arange(T), stance, 0]
    z = q[:, iz] - foot_z[np.arange(T), stance] + ground(sole_world_x)
    if smooth > 0:
        z = gaussian_smooth(z, smooth / dt)
    q[:, iz] = z
    return q


def gaussian_smooth(x: np.ndarray, sigma: float) -> np.ndarray:
    """A series (T,) smoothed by a Gaussian of ``sigma`` samples, its ends held."""
    r = int(3 * sigma) + 1
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    padded = np.pad(x, r, mode="edge")
    return np.convolve(padded, k, mode="valid")


def stairs_height(x: np.ndarray, edge: float = 0.0, top: float = STAIR_RISE * STAIR_STEPS):
    """Height of the staircase's treads at x (descending along +x from ``edge``)."""
    n = np.clip(np.floor((np.asarray(x) - edge) / STAIR_TREAD) + 1, 0, STAIR_STEPS)
    return top - STAIR_RISE * n


def generate(model: BodyModel, name: str, *, frames: int, fps: float) -> Motion:
    """The motion ``name`` (one of :data:`MOTIONS`) as ``frames`` poses at ``fps``.

    Parameters
    ----------
    model : BodyModel
        The bundled body layout (its joint names are used).
    name : str
    frames : int
    fps : float
        Frames per second.
    """
    if name not in MOTIONS:
        raise unknown_name("motion", name, MOTIONS)
    t = np.arange(frames) / fps
    dt = 1.0 / fps
    yaw = np.zeros(frames)
    joints: dict[str, np.ndarray] = {}
    props: dict = {}
    camera = "follow"
    if name == "walk":
        joints = _gait_joints(t, 1.1)
        joints["waist_flex"] = np.full(frames, 0.05)
    elif name == "corner":
        joints = _gait_joints(t, 1.1, arm_swing=1.4)
        turn_start = 0.4 * t[-1] if frames > 1 else 0.0
        # A 90 degree turn to the left, away from a camera on the right (the paper's Fig. 11).
        yaw = 0.5 * np.pi * _smoothstep((t - turn_start) / 1.2)
        joints["waist_flex"] = np.full(frames, 0.05)
    elif name == "stairs":
        joints = _gait_joints(t + 0.2, 1.3, stairs=True)
        joints["waist_flex"] = np.full(frames, 0.12)
    elif name == "chair":
        camera = "fixed"
        cycle = 6.0
        c = np.mod(t + 0.2, cycle)
        h = _smoothstep((c - 0.7) / 1.8) - _smoothstep((c - 3.5) / 1.8)
        lean = np.sin(np.pi * np.clip(h, 0, 1) ** 0.7)
        for side in SIDES:
            joints[f"{side}_hip_flex"] = 1.50 * (1 - h)
            joints[f"{side}_knee"] = 1.75 * (1 - h)
            joints[f"{side}_ankle"] = 0.25 * (1 - h)
            joints[f"{side}_shoulder_flex"] = 0.15 + 0.55 * lean
            joints[f"{side}_elbow"] = 0.50 + 0.30 * lean
        joints["waist_flex"] = 0.05 + 0.55 * lean
    qpos = np.tile(model.model.qpos0, (frames, 1))
    for joint, values in joints.items():
        qpos[:, model.model.jnt_qposadr[model.joint_id(joint)]] = values
    qpos[:, model.model.jnt_qposadr[model.joint_id("root_yaw")]] = yaw
    if name == "stairs":
        # The person starts on the top tread, 0.6 m before its edge, and walks down.
        edge = 0.6
        top = STAIR_RISE * STAIR_STEPS
        props["stairs"] = (edge, top)
        qpos = _plant_feet(model, qpos, yaw, dt, lambda x: stairs_height(x, edge, top), 0.12, 0.18)
    elif name == "chair":
        qpos = _plant_chair(model, qpos)
        seated = qpos[np.argmax(joints["right_knee"])]
        d = model.kinematics(seated)
        hip = d.site_xpos[model.site_names.index("right_hip")]
        knee = d.site_xpos[model.site_names.index("right_knee")]
        radius = float(model.model.geom_size[model.model.geom("right_thigh").id, 0])
        props["chair"] = (
            float(hip[0] + 0.15 * (knee[0] - hip[0])) - 0.05,
            float(min(hip[2], knee[2]) - radius),
        )
    else:
        qpos = _plant_feet(model, qpos, yaw, dt, smooth_speed=0.18)
    mirror = "copy" if name == "chair" else "auto"
    adr = [model.model.jnt_qposadr[model.joint_id(n)] for n in ("root_x", "root_y", "root_z")]
    profile = "walk" if name == "walk" else name
    return Motion(name, qpos, camera, props, profile, mirror, qpos[:, adr].copy())


def _plant_chair(model: BodyModel, qpos: np.ndarray) -> np.ndarray:
    """Root path for standing up and sitting down with the feet planted on the floor."""
    ix, iz = (model.model.jnt_qposadr[model.joint_id(n)] for n in ("root_x", "root_z"))
    q = qpos.copy()
    q[:, ix] = 0.0
    q[:, iz] = model.model.qpos0[iz]
    soles = _sole_points(model, q)
    low = soles[:, :, 2].min(axis=1)
    ankle_x = soles[:, :, 0].mean(axis=1)
    q[:, iz] -= low
    q[:, ix] = -(ankle_x - ankle_x[0])
    return q
