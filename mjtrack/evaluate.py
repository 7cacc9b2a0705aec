"""Accuracy of a result against ground truth: joint RMSE, root error, MPJPE, lost frames."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .errors import MjtrackError
from .model import BALL, HINGE, BodyModel
from .result import estimated_joints

#: A frame counts as past the bound when an estimated joint is off by more than this, degrees.
LOST_DEGREES = 10.0


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """Errors of a result against the truth over the frames both hold.

    Attributes
    ----------
    frames : int
        Frames compared.
    joint_rmse : float
        RMS error of the estimated joint angles, degrees.
    root_error : float
        Mean distance between the estimated and true pelvis positions, mm.
    root_error_max : float
        Largest such distance, mm.
    mpjpe : float
        Mean per-joint position error over the keypoints the estimated parameters explain, mm.
    mpjpe_image, mpjpe_depth : float
        Its two parts seen from the camera, mm: the mean length of each keypoint's error
        across the camera's viewing axis (in the image plane) and along it (in depth), which
        one camera sees least. NaN where the result has no camera.
    keypoints : tuple of str
        Those keypoints.
    per_keypoint : dict of str to float
        Mean position error per keypoint, mm.
    past_bound : tuple of int
        Frames where an estimated joint is off by more than :data:`LOST_DEGREES`.
    per_joint : dict of str to float
        RMS error per estimated joint, degrees.
    """

    frames: int
    joint_rmse: float
    root_error: float
    root_error_max: float
    mpjpe: float
    mpjpe_image: float
    mpjpe_depth: float
    keypoints: tuple
    past_bound: tuple
    per_joint: dict
    per_keypoint: dict

    def summary(self) -> str:
        past = ", ".join(map(str, self.past_bound[:20])) + (
            " ..." if len(self.past_bound) > 20 else ""
        )
        lines = [
            f"frames compared      {self.frames}",
            f"joint RMSE           {self.joint_rmse:.2f} degrees"
            if self.per_joint
            else "joint RMSE           - (no rotation estimated)",
            f"root error           {self.root_error:.1f} mm (max {self.root_error_max:.1f})",
            f"MPJPE                {self.mpjpe:.1f} mm over {len(self.keypoints)} keypoints"
            + (
                f" (image plane {self.mpjpe_image:.1f}, depth {self.mpjpe_depth:.1f})"
                if math.isfinite(self.mpjpe_depth)
                else ""
            )
            if self.keypoints
            else "MPJPE                - (the parameters explain no keypoint's motion)",
            f"frames past {LOST_DEGREES:g} deg  {len(self.past_bound)}"
            + (f": {past}" if past else ""),
        ]
        worst = sorted(self.per_joint.items(), key=lambda kv: -kv[1])[:5]
        if worst:
            lines.append("worst joints         " + ", ".join(f"{k} {v:.2f}" for k, v in worst))
        worst = sorted(self.per_keypoint.items(), key=lambda kv: -kv[1])[:5]
        if worst:
            lines.append("worst keypoints      " + ", ".join(f"{k} {v:.1f}" for k, v in worst))
        return "\n".join(lines)


def _site_joints(model: BodyModel, site: int) -> set[str]:
    """The joints that move a site: those of its body and the bodies above it, less its own
    body's rotations about the site itself (an ankle site turns with the foot, but stays)."""
    m = model.model
    body = int(m.site_bodyid[site])
    own = range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body])
    names = {
        model.joint_names[j]
        for j in own
        if int(m.jnt_type[j]) not in (HINGE, BALL)
        or not np.allclose(m.jnt_pos[j], m.site_pos[site])
    }
    return names | _chain_joints(model, int(m.body_parentid[body]))


def _chain_joints(model: BodyModel, body: int) -> set[str]:
    m = model.model
    names = set()
    while body > 0:
        for j in range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body]):
            names.add(model.joint_names[j])
        body = int(m.body_parentid[body])
    return names


def evaluate(model: BodyModel, result: dict, truth: dict) -> Evaluation:
    """Compare a result file's arrays with a truth file's (see :mod:`mjtrack.result`)."""
    if list(result["joint_names"]) != list(truth["joint_names"]):
        raise MjtrackError("result and truth have different joints (a different body model)")
    common, ri, ti = np.intersect1d(result["frames"], truth["frames"], return_indices=True)
    if not len(common):
        raise MjtrackError("result and truth share no frames")
    q = result["qpos"][ri]
    qt = truth["qpos"][ti]
    m = model.model
    params = estimated_joints(result)
    hinge = [n for n in model.hinge_joints() if n in params]
    per_joint = {}
    err = np.zeros((len(common), 0))
    if hinge:
        adr = [m.jnt_qposadr[model.joint_id(n)] for n in hinge]
        err = np.degrees(q[:, adr] - qt[:, adr])
        per_joint = {n: float(np.sqrt(np.mean(err[:, i] ** 2))) for i, n in enumerate(hinge)}
    joint_rmse = float(np.sqrt(np.mean(err**2))) if err.size else math.nan
    past = (
        tuple(int(f) for f in common[np.any(np.abs(err) > LOST_DEGREES, axis=1)])
        if err.size
        else ()
    )
    root = [
        m.jnt_qposadr[model.joint_id(n)]
        for n in ("root_x", "root_y", "root_z")
        if n in model.joint_names
    ]
    root_d = np.linalg.norm(q[:, root] - qt[:, root], axis=1) * 1000 if root else np.zeros(1)
    # Keypoints explained by the estimate: every joint above them that moves in the truth is
    # estimated (the paper's profiles leave the far limbs out).
    moving = {
        n
        for j, n in enumerate(model.joint_names)
        if np.ptp(qt[:, m.jnt_qposadr[j]]) > (math.radians(0.5) if m.jnt_type[j] == HINGE else 1e-3)
    }
    keep = [
        i
        for i, s in enumerate(model.keypoint_ids)
        if (_site_joints(model, int(s)) & moving) <= params
    ]
    kp = np.stack([model.keypoints(x) for x in q])[:, keep]
    kpt = truth["keypoints"][ti][:, keep]
    miss = (kp - kpt) * 1000  # (T, K, 3), mm
    dist = np.linalg.norm(miss, axis=2)
    mpjpe = float(dist.mean()) if keep else math.nan
    image = depth = math.nan
    if keep and "camera_rot" in result:
        forward = np.asarray(result["camera_rot"])[ri, 2]  # (T, 3): the viewing axis
        along = np.einsum("tkc,tc->tk", miss, forward)
        depth = float(np.abs(along).mean())
        image = float(np.linalg.norm(miss - along[..., None] * forward[:, None], axis=2).mean())
    return Evaluation(
        frames=len(common),
        joint_rmse=joint_rmse,
        root_error=float(root_d.mean()),
        root_error_max=float(root_d.max()),
        mpjpe=mpjpe,
        mpjpe_image=image,
        mpjpe_depth=depth,
        keypoints=tuple(model.keypoint_names[i] for i in keep),
        past_bound=past,
        per_joint=per_joint,
        per_keypoint={
            model.keypoint_names[i]: float(e) for i, e in zip(keep, dist.mean(axis=0), strict=True)
        },
    )
