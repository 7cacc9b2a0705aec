"""Retargeting a motion capture clip onto the body model.

The source's joints are matched to the model's keypoints by name (the CMU BVH, the CMU
hip/abdomen BVH and the Acclaim ASF conventions are known); then, frame by frame, the model's
joint values are solved (Gauss-Newton, warm-started from the last frame) so that its bones point
where the source's bones point: thighs, shins, feet, upper arms, forearms, the spine, the hip
line and the shoulder line. Ball joints of the source so become the model's hinge angles, and
different proportions do not matter. The root follows the source's pelvis, scaled by the ratio
of leg lengths, the clip is turned to walk along +x, and the model's height is corrected frame
by frame so that its feet rest on the floor wherever the source's do.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from .body import SIDES
from .errors import MjtrackError
from .mocap import Clip
from .model import BodyModel

#: Model point -> source joint names that mean it (compared case-insensitively).
ALIASES = {
    "pelvis": ("hips", "hip", "root"),
    "neck": ("neck", "lowerneck"),
}
for _side, _s, _S in (("left", "l", "Left"), ("right", "r", "Right")):
    ALIASES.update({
        f"{_side}_hip": (f"{_S}UpLeg", f"{_s}Thigh", f"{_s}femur"),
        f"{_side}_knee": (f"{_S}Leg", f"{_s}Shin", f"{_s}tibia"),
        f"{_side}_ankle": (f"{_S}Foot", f"{_s}Foot"),
        f"{_side}_toe": (f"{_S}ToeBase", f"{_s}toes", f"{_s}Toe"),
        f"{_side}_shoulder": (f"{_S}Arm", f"{_s}Shldr", f"{_s}humerus"),
        f"{_side}_elbow": (f"{_S}ForeArm", f"{_s}ForeArm", f"{_s}radius"),
        f"{_side}_wrist": (f"{_S}Hand", f"{_s}Hand", f"{_s}wrist"),
    })  # fmt: skip

#: Bones (model point pairs) whose directions the model copies, with weights.
BONES = [("pelvis", "neck", 2.0), ("right_hip", "left_hip", 2.0), ("right_shoulder", "left_shoulder", 1.0)] + [
    (f"{s}_{a}", f"{s}_{b}", w)
    for s in SIDES
    for a, b, w in (("hip", "knee", 1.0), ("knee", "ankle", 1.0), ("ankle", "toe", 0.7),
                    ("shoulder", "elbow", 1.0), ("elbow", "wrist", 1.0))
]  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Retargeted:
    """A clip on the model: poses (T, nq) at ``fps``, and what was matched and left out."""

    qpos: np.ndarray
    fps: float
    matched: dict  # model point -> source joint
    unused: tuple  # source joints not used
    scale: float  # model length per source length


def match_joints(clip: Clip) -> tuple[dict, tuple]:
    """Model points -> source joint names; raises listing what is missing."""
    lower = {n.lower(): n for n in clip.names}
    matched, missing = {}, []
    for point, names in ALIASES.items():
        hit = next((lower[n.lower()] for n in names if n.lower() in lower), None)
        if hit is None and point.endswith("_toe"):
            # No toe joint: the end of the foot bone (a BVH end site) is the toe.
            ankle = matched.get(point.replace("_toe", "_ankle"))
            if ankle in clip.ends:
                hit = f"{ankle}:end"
        if hit is None:
            missing.append(f"{point} (tried {', '.join(names)})")
        else:
            matched[point] = hit
    if missing:
        raise MjtrackError(f"{clip.source}: cannot match {'; '.join(missing)}; the clip's joints are "
                           f"{', '.join(clip.names)}")  # fmt: skip
    used = {v for v in matched.values()}
    unused = tuple(n for n in clip.names if n not in used)
    return matched, unused


def _model_points(model: BodyModel):
    """Model point -> (body id, position in the body frame)."""
    m = model.model
    pts = {
        "pelvis": (model.body_names.index("pelvis"), np.zeros(3)),
        "neck": (model.body_names.index("head"), np.zeros(3)),
    }
    for s in SIDES:
        for p in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist"):
            i = model.site_names.index(f"{s}_{p}")
            pts[f"{s}_{p}"] = (int(m.site_bodyid[i]), m.site_pos[i].copy())
        # The toe point is the ball of the foot, at the height of the source's toe joint.
        toe = model.site_names.index(f"{s}_toe")
        heel = model.site_names.index(f"{s}_heel")
        p_toe, p_heel = m.site_pos[toe], m.site_pos[heel]
        ball = p_heel + 0.72 * (p_toe - p_heel)
        ball[2] *= 0.5
        pts[f"{s}_toe"] = (int(m.site_bodyid[toe]), ball)
    return pts


def retarget(
    model: BodyModel, clip: Clip, *, fps: float = 30.0, iterations: int = 12
) -> Retargeted:
    """Solve the model's joint values for every frame of ``clip`` resampled to ``fps``."""
    matched, unused = match_joints(clip)
    src = _source_series(clip, matched, fps)  # point -> (T, 3) in model axes, source units
    T = len(next(iter(src.values())))
    if T < 2:
        raise MjtrackError(f"{clip.source}: the clip is too short")
    # Scale by the legs: model thigh + shin over the source's.
    d0 = model.kinematics(model.model.qpos0)
    pts = _model_points(model)

    def model_len(a, b):
        pa = d0.xpos[pts[a][0]] + d0.xmat[pts[a][0]].reshape(3, 3) @ pts[a][1]
        pb = d0.xpos[pts[b][0]] + d0.xmat[pts[b][0]].reshape(3, 3) @ pts[b][1]
        return np.linalg.norm(pa - pb)

    src_leg = np.mean([np.linalg.norm(src[f"{s}_hip"] - src[f"{s}_knee"], axis=1).mean()
                       + np.linalg.norm(src[f"{s}_knee"] - src[f"{s}_ankle"], axis=1).mean()
                       for s in SIDES])  # fmt: skip
    mdl_leg = np.mean(
        [model_len(f"{s}_hip", f"{s}_knee") + model_len(f"{s}_knee", f"{s}_ankle") for s in SIDES]
    )
    scale = mdl_leg / src_leg
    # Turn the clip to head along +x (or, if it hardly travels, to face +x at the start).
    pelvis = src["pelvis"]
    travel = pelvis[-1, :2] - pelvis[0, :2]
    if np.linalg.norm(travel) * scale > 0.5:
        heading = np.arctan2(travel[1], travel[0])
    else:
        left = src["left_hip"][0] - src["right_hip"][0]
        facing = np.cross(left, [0, 0, 1.0])
        heading = np.arctan2(facing[1], facing[0])
    c, s_ = np.cos(-heading), np.sin(-heading)
    Rz = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
    origin = np.array([pelvis[0, 0], pelvis[0, 1], 0.0])
    src = {k: (v - origin) @ Rz.T for k, v in src.items()}
    root_target = src["pelvis"] * scale
    qpos = _solve(model, pts, src, root_target, iterations)
    qpos = _on_the_floor(model, qpos, src, scale, fps)
    return Retargeted(qpos, fps, matched, unused, float(scale))


def _source_series(clip: Clip, matched: dict, fps: float) -> dict:
    """Matched source points resampled to ``fps``, in model axes (z up)."""
    t_src = np.arange(len(clip)) / clip.fps
    n = int(np.floor(t_src[-1] * fps + 1e-3)) + 1  # (frame times are rounded in files)
    t = np.arange(n) / fps
    out = {}
    for point, name in matched.items():
        if name.endswith(":end"):
            series = clip.ends[name[:-4]]
        else:
            series = clip.joint(name)
        resampled = np.stack([np.interp(t, t_src, series[:, k]) for k in range(3)], axis=1)
        out[point] = resampled[:, [2, 0, 1]]  # source (x, y up, z) -> model (z, x, y)
    return out


def _solve(model: BodyModel, pts: dict, src: dict, root_target: np.ndarray, iterations: int):
    m = model.model
    d = mujoco.MjData(m)
    nv = m.nv
    T = len(root_target)
    out = np.empty((T, m.nq))
    q = m.qpos0.copy()
    jac = np.empty((3, nv))
    # Joint values the bones leave open are held toward zero (weights per rad): a limb's twist
    # when it is straight, and the split of a trunk lean between the pelvis and the waist (the
    # pelvis pitched one way, the waist and both hips the other, moves no bone).
    held = {n: 0.1 for n in model.joint_names if n.endswith(("_twist", "_bend"))}
    held.update({n: 0.3 for n in model.joint_names if n.startswith("waist_")})
    held_dofs = np.array([m.jnt_dofadr[model.joint_id(n)] for n in held], int)
    held_qadr = np.array([m.jnt_qposadr[model.joint_id(n)] for n in held], int)
    held_w = np.array(list(held.values()))
    pelvis_body = pts["pelvis"][0]
    for t in range(T):
        if t == 0:
            q[:3] = root_target[0]  # root_x, root_y, root_z are the pelvis position
        for _ in range(iterations):
            model.kinematics(q, d)

            def point(name):
                b, local = pts[name]
                return d.xpos[b] + d.xmat[b].reshape(3, 3) @ local, b

            rows, res = [], []
            for a, b, w in BONES:
                pa, ba = point(a)
                pb, bb = point(b)
                v = pb - pa
                length = np.linalg.norm(v)
                u = v / length
                target = src[b][t] - src[a][t]
                target /= np.linalg.norm(target) or 1.0
                mujoco.mj_jac(m, d, jac, None, pb, bb)
                Jb = jac.copy()
                mujoco.mj_jac(m, d, jac, None, pa, ba)
                J = (np.eye(3) - np.outer(u, u)) @ (Jb - jac) / length
                rows.append(w * J)
                res.append(w * (u - target))
            mujoco.mj_jac(m, d, jac, None, d.xpos[pelvis_body], pelvis_body)
            rows.append(2.0 * jac.copy())
            res.append(2.0 * (d.xpos[pelvis_body] - root_target[t]))
            prior = np.zeros((len(held_dofs), nv))
            prior[np.arange(len(held_dofs)), held_dofs] = held_w
            rows.append(prior)
            res.append(held_w * (q[held_qadr] - m.qpos0[held_qadr]))
            A = np.vstack(rows)
            r = np.concatenate(res)
            step = -np.linalg.solve(A.T @ A + 1e-4 * np.eye(nv), A.T @ r)
            mujoco.mj_integratePos(m, q, step, 1.0)
            model.clip_to_range(q)
            if np.max(np.abs(step)) < 1e-6:
                break
        out[t] = q
    return out


def _on_the_floor(model: BodyModel, qpos: np.ndarray, src: dict, scale: float, fps: float):
    """Raise or lower the model, frame by frame, so that its lowest sole point is on the floor
    (z = 0) wherever a source foot rests on the source's floor (see _contacts); in between
    (a run's flight, a jump) the correction is interpolated, so the body keeps the source's
    height above the floor.

    The root follows the source's pelvis scaled by the legs' length, but the model's legs
    have their own proportions, so with bent knees (a squat) their feet would float or sink.
    """
    soles = [model.site_names.index(f"{s}_{p}") for s in SIDES for p in ("heel", "toe")]
    lowest = np.array([model.kinematics(q).site_xpos[soles, 2].min() for q in qpos])
    contact = _contacts(src, scale, fps)
    t = np.arange(len(qpos))
    if contact.any():
        offset = np.interp(t, t[contact], -lowest[contact])
    else:  # never standing: the lowest frames on the floor
        offset = np.full(len(qpos), -np.percentile(lowest, 5))
    out = qpos.copy()
    out[:, model.model.jnt_qposadr[model.joint_id("root_z")]] += offset
    return out


#: A source foot point rests on the floor while it is within this height (m, model scale) of
#: where it rests and moves slower than this speed (m/s).
CONTACT_HEIGHT, CONTACT_SPEED = 0.03, 0.5


def _contacts(src: dict, scale: float, fps: float) -> np.ndarray:
    """(T,) bool: the frames where some source foot point (ankle or toe) is on the floor.

    Each point's resting height is its 5th percentile over the clip (a foot is down for more
    than that share of any clip that stands or walks); a point is on the floor where it is
    less than CONTACT_HEIGHT above that and slower than CONTACT_SPEED (a foot that lifts off
    is still low for a frame or two, but already fast).
    """
    on = []
    for s in SIDES:
        for p in ("ankle", "toe"):
            x = src[f"{s}_{p}"] * scale
            speed = np.linalg.norm(np.gradient(x, axis=0), axis=1) * fps
            on.append(
                (x[:, 2] - np.percentile(x[:, 2], 5) < CONTACT_HEIGHT) & (speed < CONTACT_SPEED)
            )
    return np.any(on, axis=0)
