"""Procedural motions with ground truth: walking, stairs, standing up from a chair, a corner.

Each motion is smooth and periodic where the real one is, the left side half a period behind
the right. A walker's legs follow from where its feet are put down (see :class:`Gait`): a foot
on the ground stays where it was put, rolling from heel to toe, the other swings clear of the
ground to its next place, and the hips and knees are the legs' inverse kinematics from a pelvis
that moves smoothly over the feet; the arms are smooth periodic curves over the gait phase.
Angles are radians, lengths metres, time seconds.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .body import SIDES
from .errors import unknown_name
from .model import BodyModel

MOTIONS = ("walk", "stairs", "chair", "corner")
ROOT = ("root_x", "root_y", "root_z", "root_yaw")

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


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6 * x - 15) + 10)


def _arm_angles(phase: np.ndarray, *, stairs: bool = False, arm_swing: float = 1.0) -> dict:
    """Shoulder and elbow angles of the arm opposite a leg, over that leg's gait phase (its
    heel strike at pi/2): the arm swings back as the leg swings forward."""
    if stairs:
        return {
            "shoulder_flex": 0.10 - 0.15 * arm_swing * np.sin(phase),
            "elbow": 0.40 - 0.10 * arm_swing * np.sin(phase),
        }
    return {
        "shoulder_flex": 0.05 - 0.28 * arm_swing * np.sin(phase),
        "elbow": 0.35 - 0.15 * arm_swing * np.sin(phase),
    }


def _arm_joints(t: np.ndarray, period: float, **kw) -> dict:
    joints = {}
    for side, offset in (("right", 0.0), ("left", np.pi)):
        phase = 2 * np.pi * t / period + offset
        for name, value in _arm_angles(phase, **kw).items():
            joints[f"{side}_{name}"] = value
    return joints


# The legs of a walker come from where its feet are put down. Each foot is put down at a
# place on the ground and stays there (it strikes the ground, rolls onto its sole, stays
# flat, then rolls over its toe as the heel rises) until its toe leaves the ground; it then
# swings to its next place, clearing the ground. The pelvis moves smoothly over the feet, as
# high as the legs on the ground reach, and the hip and knee angles are the leg's inverse
# kinematics from the hip to the ankle (the ankle's angle sets the foot's pitch).


@dataclasses.dataclass(frozen=True)
class Gait:
    """How a walker moves its feet. Phases are fractions of the gait cycle from the foot's
    strike, as in gait analysis (Perry and Burnfield, "Gait Analysis", 2010).

    Attributes
    ----------
    period : float
        The gait cycle, s.
    flat, heel_rise, toe_off : float
        The foot has rolled onto its sole by ``flat``, its heel rises from ``heel_rise``, its
        toe leaves the ground at ``toe_off``.
    strike, toe_off_pitch : float
        The foot's pitch (rad, toe up) as it strikes (heel first where positive, toe first
        where negative) and as its toe leaves the ground.
    lift : float
        How much higher (m) the ankle swings in mid swing than a smooth path from toe off
        to the next strike would take it.
    over_ankle : float
        The hip passes over the ankle of the flat foot this far into the cycle.
    knee_min : float
        The knees of the legs on the ground bend at least this much (rad): the pelvis is as
        high as that lets it be ...
    smooth : float
        ... kept below that by taking the least over twice this time (s) either side, then
        smoothed over this time.
    """

    period: float
    flat: float = 0.10
    heel_rise: float = 0.30
    toe_off: float = 0.62
    strike: float = 0.25
    toe_off_pitch: float = -0.90
    lift: float = 0.03
    over_ankle: float = 0.18
    knee_min: float = 0.15
    smooth: float = 0.05


#: Walking on the level at WALK_SPEED (m/s): a stride of 1.1 m.
WALK = Gait(period=1.1)
WALK_SPEED = 1.0
#: Going down stairs a tread a step: the foot lands toe first, the heel of the foot behind
#: rises early as the body goes down over it, and the swing clears the treads' edges.
STAIRS = Gait(period=1.3, heel_rise=0.20, strike=-0.25, toe_off_pitch=-1.2, lift=0.14, smooth=0.08)


@dataclasses.dataclass(frozen=True)
class _Leg:
    """A leg in its sagittal plane: segment lengths (m) and the sole's heel and toe points
    (x forward, z up) from the ankle, with the foot flat."""

    thigh: float
    shin: float
    heel: np.ndarray
    toe: np.ndarray
    hip_drop: float  # the hip joint below the pelvis origin, m

    @classmethod
    def of(cls, model: BodyModel) -> _Leg:
        d = model.kinematics(model.model.qpos0)
        pelvis = d.xpos[model.model.body("pelvis").id]
        site = {n: d.site_xpos[model.site_names.index(f"right_{n}")] for n in
                ("hip", "knee", "ankle", "heel", "toe")}  # fmt: skip
        xz = [0, 2]
        return cls(
            thigh=float(np.linalg.norm(site["knee"] - site["hip"])),
            shin=float(np.linalg.norm(site["ankle"] - site["knee"])),
            heel=(site["heel"] - site["ankle"])[xz],
            toe=(site["toe"] - site["ankle"])[xz],
            hip_drop=float(pelvis[2] - site["hip"][2]),
        )


def _pitched(v: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(x, z) offsets ``v`` (2,) of the foot pitched by ``pitch`` (n,) rad, toe up: (n, 2)."""
    c, s = np.cos(pitch), np.sin(pitch)
    return np.stack([c * v[0] - s * v[1], s * v[0] + c * v[1]], axis=-1)


def _foot_path(leg: _Leg, gait: Gait, g, x, z, x_next, z_next):
    """The ankle's place (n, 2) (x, z; m) and the foot's pitch (n,) (rad, toe up) over the
    gait cycle ``g`` (n,) in [0, 1), for a foot flat with its ankle at x on ground at height
    z, whose next place is x_next on ground z_next (all (n,))."""
    g, x, z, x_next, z_next = np.broadcast_arrays(g, x, z, x_next, z_next)
    ankle = np.zeros(g.shape + (2,))
    pitch = np.zeros(g.shape)
    # The strike: the foot rolls onto its sole about its heel (or toe, landing toe first).
    pivot = leg.heel if gait.strike >= 0 else leg.toe
    a = g < gait.flat
    pitch[a] = gait.strike * (1 - _smoothstep(g[a] / gait.flat))
    ankle[a] = np.stack([x[a] + pivot[0], z[a]], axis=-1) - _pitched(pivot, pitch[a])
    b = (g >= gait.flat) & (g < gait.heel_rise)  # flat
    ankle[b] = np.stack([x[b], z[b] - leg.heel[1]], axis=-1)
    # The heel rises: the foot rolls about its toe, faster and faster until toe off.
    c = (g >= gait.heel_rise) & (g < gait.toe_off)
    rise = gait.toe_off - gait.heel_rise
    pitch[c] = gait.toe_off_pitch * ((g[c] - gait.heel_rise) / rise) ** 2
    ankle[c] = np.stack([x[c] + leg.toe[0], z[c]], axis=-1) - _pitched(leg.toe, pitch[c])
    # Swing: a cubic (Hermite) path from toe off, at the pace the roll left it, to the next
    # strike, at rest; the ankle lifts a little more in between.
    w = g >= gait.toe_off
    u = (g[w] - gait.toe_off) / (1 - gait.toe_off)
    span = 1 - gait.toe_off  # the swing's length, cycles
    p0, rate = gait.toe_off_pitch, 2 * gait.toe_off_pitch / rise  # pitch, rad per cycle
    a0 = np.stack([x[w] + leg.toe[0], z[w]], axis=-1) - _pitched(leg.toe, np.array([p0]))
    # The ankle's rate at toe off, m per cycle (a rotation's derivative is the rotation by a
    # further quarter turn).
    da0 = -rate * _pitched(leg.toe, np.array([p0 + 0.5 * np.pi]))[0]
    a1 = np.stack([x_next[w] + pivot[0], z_next[w]], axis=-1)
    a1 = a1 - _pitched(pivot, np.array([gait.strike]))
    h00, h10, h01 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, 3 * u**2 - 2 * u**3
    ankle[w] = h00[:, None] * a0 + (h10 * span)[:, None] * da0 + h01[:, None] * a1
    ankle[w, 1] += gait.lift * np.sin(np.pi * u) ** 2
    pitch[w] = h00 * p0 + h10 * span * rate + h01 * gait.strike
    return ankle, pitch


def _leg_angles(leg: _Leg, hip: np.ndarray, ankle: np.ndarray):
    """Hip flexion and knee (rad, (n,)) that put the ankle at ``ankle`` (n, 2) from the hip
    at ``hip`` (n, 2), the knee bending backwards; a place out of reach gets a straight leg
    pointing at it."""
    v = ankle - hip
    d = np.minimum(np.linalg.norm(v, axis=-1), leg.thigh + leg.shin - 1e-9)
    t2, s2 = leg.thigh**2, leg.shin**2
    knee = np.pi - np.arccos(np.clip((t2 + s2 - d**2) / (2 * leg.thigh * leg.shin), -1, 1))
    toward = np.arctan2(v[:, 0], -v[:, 1])  # the hip-ankle line from straight down, forward
    ahead = np.arccos(np.clip((t2 + d**2 - s2) / (2 * leg.thigh * d), -1, 1))
    return toward + ahead, knee


def _gait_legs(leg: _Leg, t: np.ndarray, gait: Gait, place, fps: float):
    """The legs' joints and the pelvis path of a walker whose feet go where ``place`` says.

    Parameters
    ----------
    leg : _Leg
        The walker's legs (:meth:`_Leg.of` its model).
    t : (T,) ndarray
        Times, s. The right foot strikes at a quarter period, as the arms expect.
    gait : Gait
    place : callable
        ``place(times)`` -> (x, z): where the ankle of the foot that strikes at each time
        (m, along the path) stands flat, and the ground's height there. Strikes alternate,
        right first, half a period apart.
    fps : float

    Returns
    -------
    joints : dict of (T,) ndarray
        hip_flex, knee and ankle of each side, rad.
    x, z : (T,) ndarray
        The pelvis' place along the path and its height, m.
    """
    period = gait.period
    # Worked out over a period more either side, so that the ends need no care.
    pad = math.ceil(period * fps)
    t = np.concatenate([t[0] - np.arange(pad, 0, -1) / fps, t, t[-1] + np.arange(1, pad + 1) / fps])
    first = math.floor(t[0] / period - 0.25) - 1
    last = math.ceil(t[-1] / period - 0.25) + 2
    strikes = (np.arange(2 * first, 2 * last + 1) / 2 + 0.25) * period  # right, left, ...
    X, Z = place(strikes)
    # The pelvis passes over each flat foot's ankle at over_ankle into its cycle.
    x = np.interp(t, strikes + gait.over_ankle * period, X)
    line = np.polyval(np.polyfit(t, x, 1), t) if len(t) > 1 else x
    x = line + gaussian_smooth(x - line, 0.15 * fps)
    # As high as the legs on the ground reach with their knees bent knee_min.
    t2, s2, ts = leg.thigh**2, leg.shin**2, 2 * leg.thigh * leg.shin
    reach = math.sqrt(t2 + s2 + ts * math.cos(gait.knee_min))
    height = np.full(len(t), np.inf)
    paths = {}
    for n, side in enumerate(("right", "left")):
        cycles = t / period - 0.25 - 0.5 * n  # cycles since a strike of this side
        k = np.floor(cycles).astype(int)
        i = 2 * (k - first) + n  # this stance's strike
        g = cycles - k
        paths[side] = ankle, _ = _foot_path(leg, gait, g, X[i], Z[i], X[i + 2], Z[i + 2])
        top = ankle[:, 1] + np.sqrt(np.maximum(reach**2 - (ankle[:, 0] - x) ** 2, 0.0))
        height = np.where(g < gait.toe_off, np.minimum(height, top), height)
    r = max(1, round(2 * gait.smooth * fps))
    padded = np.pad(height, r, mode="edge")
    height = np.lib.stride_tricks.sliding_window_view(padded, 2 * r + 1).min(axis=1)
    height = gaussian_smooth(height, gait.smooth * fps)
    joints = {}
    for side, (ankle, pitch) in paths.items():
        hip_flex, knee = _leg_angles(leg, np.stack([x, height], axis=1), ankle)
        joints[f"{side}_hip_flex"] = hip_flex[pad:-pad]
        joints[f"{side}_knee"] = knee[pad:-pad]
        # the foot's pitch, less the shin's
        joints[f"{side}_ankle"] = (pitch - (hip_flex - knee))[pad:-pad]
    return joints, x[pad:-pad], height[pad:-pad] + leg.hip_drop


def _sole_points(model: BodyModel, qpos: np.ndarray) -> np.ndarray:
    """Heel and toe positions (T, 4, 3): left heel, left toe, right heel, right toe."""
    ids = [model.site_names.index(f"{s}_{p}") for s in SIDES for p in ("heel", "toe")]
    out = np.empty((len(qpos), 4, 3))
    for i, q in enumerate(qpos):
        out[i] = model.kinematics(q).site_xpos[ids]
    return out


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
    yaw = np.zeros(frames)
    joints: dict[str, np.ndarray] = {}
    props: dict = {}
    camera = "follow"
    path = None  # (x along the path, pelvis height), m, for the walkers
    if name in ("walk", "corner"):
        leg = _Leg.of(model)

        def place(strikes):  # on the floor, a step ahead of the other foot
            return WALK_SPEED * (strikes + WALK.over_ankle * WALK.period), 0.0 * strikes

        joints, *path = _gait_legs(leg, t, WALK, place, fps)
        joints |= _arm_joints(t, WALK.period, arm_swing=1.4 if name == "corner" else 1.0)
        joints["waist_flex"] = np.full(frames, 0.05)
        if name == "corner":
            turn_start = 0.4 * t[-1] if frames > 1 else 0.0
            # A 90 degree turn to the left, away from a camera on the right (Fig. 11).
            yaw = 0.5 * np.pi * _smoothstep((t - turn_start) / 1.2)
    elif name == "stairs":
        # The person starts on the top tread, 0.6 m before its edge, and walks down a tread
        # a step, each foot put down in the middle of its tread.
        edge, top = 0.6, STAIR_RISE * STAIR_STEPS
        props["stairs"] = (edge, top)
        leg = _Leg.of(model)
        middle = 0.5 * (leg.heel[0] + leg.toe[0])  # the foot's middle, from the ankle

        def place(strikes):
            x = STAIR_TREAD / (0.5 * STAIRS.period) * (strikes + STAIRS.over_ankle * STAIRS.period)
            tread = np.round((x + middle - edge) / STAIR_TREAD + 0.5)
            x = edge + (tread - 0.5) * STAIR_TREAD - middle
            return x, stairs_height(x + middle, edge, top)

        joints, *path = _gait_legs(leg, t, STAIRS, place, fps)
        joints |= _arm_joints(t, STAIRS.period, stairs=True)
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
    adr = {n: model.model.jnt_qposadr[model.joint_id(n)] for n in joints.keys() | ROOT}
    for joint, values in joints.items():
        qpos[:, adr[joint]] = values
    qpos[:, adr["root_yaw"]] = yaw
    if path is not None:
        along, height = path
        # Along the path as it turns: the pelvis moves the way it faces.
        step = np.diff(along, prepend=0.0)  # (the first: where the path starts)
        qpos[:, adr["root_x"]] = np.cumsum(step * np.cos(yaw))
        qpos[:, adr["root_y"]] = np.cumsum(step * np.sin(yaw))
        qpos[:, adr["root_z"]] = height
        # (In a turn the legs stay in the pelvis' sagittal plane, so the foot on the ground
        # turns with the body and slides round a little: the corner's feet a median 3 mm a
        # frame over its turn. Pinning it made the pelvis jump sideways at each step.)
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
    mirror = "copy" if name == "chair" else "auto"
    profile = "walk" if name == "walk" else name
    root = qpos[:, [adr[n] for n in ("root_x", "root_y", "root_z")]].copy()
    return Motion(name, qpos, camera, props, profile, mirror, root)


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
