"""Which motion parameters to estimate: the paper's profiles, ``side``, ``full`` or a list.

A parameter is a direction in the model's velocity (dof) space. Most are one joint's dof; the
paper's profiles also use ``root_forward``, the pelvis translating along its own heading, which
the paper calls the torso's forward translation (its coordinates rotate with the person, so it
stays the forward direction through a turn). A parameter set also names the bodies whose pixels
give constraints: the paper tracks only the camera-side limbs and the trunk, so pixels of the far
limbs, which it does not move, are left out.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from .body import SIDES, far_side
from .errors import MjtrackError, unknown_name
from .model import BodyModel

#: Parameters that are not joints.
VIRTUAL = ("root_forward",)

#: Going down stairs (Section 6.1): torso forward and vertical translation, and rotation of
#: shoulder, elbow, hip and knee about the body's left-right axis ({s}: the camera side).
_SIX = ("root_forward", "root_z", "{s}_shoulder_flex", "{s}_elbow", "{s}_hip_flex", "{s}_knee")
_PAPER = {
    "stairs": _SIX,
    "walk": _SIX,  # plain side-view walking uses the same six
    # Standing up from a chair (6.2): the six plus the waist about the left-right axis.
    "chair": _SIX[:2] + ("waist_flex",) + _SIX[2:],
    # Walking round a corner (6.3): the six plus the torso about the vertical axis.
    "corner": _SIX[:2] + ("root_yaw",) + _SIX[2:],
}
_TRUNK = ("pelvis", "chest", "head")
_PAPER_BODIES = _TRUNK + ("{s}_upper_arm", "{s}_forearm", "{s}_thigh", "{s}_shin")
PROFILES = tuple(_PAPER) + ("side", "full")
#: The joints frozen in the first pass of a proximal-first solve (the distal links).
DISTAL = ("elbow", "knee", "ankle")


@dataclasses.dataclass(frozen=True)
class ParamSet:
    """A set of estimated parameters.

    Attributes
    ----------
    name : str
        The profile name, or ``"custom"``.
    names : tuple of str
        One name per parameter.
    bodies : (B,) ndarray of int
        Body ids whose pixels give constraints.
    distal : (k,) ndarray of bool
        True for parameters frozen in the first pass of a proximal-first solve.
    angular : (k,) ndarray of bool
        True for rotations (rad), False for translations (m).
    side : str
        The camera-side limbs ("left" or "right").
    """

    name: str
    names: tuple[str, ...]
    bodies: np.ndarray
    distal: np.ndarray
    angular: np.ndarray
    side: str  # the camera-side limbs
    _dofs: tuple[int, ...]  # the dof of each parameter, -1 for root_forward

    def __len__(self) -> int:
        return len(self.names)

    def basis(self, model: BodyModel, qpos: np.ndarray, *, turn: float = 0.0) -> np.ndarray:
        """The (nv, k) matrix P with dof velocity = P @ parameter velocity, at ``qpos``.

        ``turn`` (rad) is added to the heading along which ``root_forward`` points.
        """
        P = np.zeros((model.nv, len(self.names)))
        for i, dof in enumerate(self._dofs):
            if dof >= 0:
                P[dof, i] = 1.0
            else:
                yaw = _root_value(model, qpos, "root_yaw") + turn
                P[_root_dof(model, "root_x"), i] = math.cos(yaw)
                P[_root_dof(model, "root_y"), i] = math.sin(yaw)
        return P

    def step(self, model: BodyModel, qpos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """The (nv,) dof displacement of one frame at parameter velocity ``vel`` from ``qpos``.

        ``root_forward`` moves along the heading halfway through the step's turn (the midpoint
        rule), not the start's: a walker turning 4 degrees a frame otherwise slips sideways
        by half of that each frame, which no parameter of the paper's corner profile can undo.
        """
        dq = self.basis(model, qpos) @ vel
        if -1 in self._dofs:
            turn = float(dq[_root_dof(model, "root_yaw")])
            if turn:
                dq = self.basis(model, qpos, turn=0.5 * turn) @ vel
        return dq

    def velocity(self, model: BodyModel, qpos: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The (k,) parameter velocity whose :meth:`step` from ``qpos`` comes nearest the dof
        displacement ``dq`` (nv,) (least squares)."""
        turn = float(dq[_root_dof(model, "root_yaw")]) if -1 in self._dofs else 0.0
        return np.linalg.lstsq(self.basis(model, qpos, turn=0.5 * turn), dq, rcond=None)[0]


def _root_dof(model: BodyModel, name: str) -> int:
    return int(model.model.jnt_dofadr[model.joint_id(name)])


def _root_value(model: BodyModel, qpos: np.ndarray, name: str) -> float:
    return float(qpos[model.model.jnt_qposadr[model.joint_id(name)]])


def resolve(
    model: BodyModel,
    spec: str | Sequence[str],
    *,
    side: str = "right",
    bodies: Sequence[str] | None = None,
    where: str = "params",
) -> ParamSet:
    """The parameter set of a profile name or a list of joint names.

    Parameters
    ----------
    model : BodyModel
    spec : str or sequence of str
        A profile (one of :data:`PROFILES`), a comma-separated list, or a list of names.
    side : {"left", "right"}
        The camera-side limbs, for the paper's profiles and ``side``.
    bodies : sequence of str, optional
        Body names whose pixels give constraints; by default the profile's, or every body.
    where : str
        Where the spec came from, for error messages.
    """
    if side not in SIDES:
        raise unknown_name("side", side, SIDES, where=where)
    if isinstance(spec, str):
        items = [p.strip() for p in spec.split(",") if p.strip()]
    else:
        items = list(spec)
    if not items:
        raise MjtrackError(f"{where}: no parameters given")
    default_bodies: Sequence[str] | None = None
    if len(items) == 1 and items[0] in PROFILES:
        name = items[0]
        if name in _PAPER:
            joints = [j.format(s=side) for j in _PAPER[name]]
            default_bodies = [b.format(s=side) for b in _PAPER_BODIES]
        elif name == "side":
            joints = [
                j
                for j in model.joint_names
                if not j.startswith(tuple(f"{s}_" for s in SIDES)) or j.startswith(f"{side}_")
            ]
            default_bodies = [b for b in model.body_names[1:] if not _other_side(b, side)]
        else:
            joints = list(model.joint_names)
    else:
        name = "custom"
        joints = items
        for j in joints:
            if j not in VIRTUAL and j not in model.joint_names:
                if len(items) == 1:
                    valid = list(PROFILES) + list(model.joint_names)
                    raise unknown_name("profile or joint", j, valid, where=where)
                raise unknown_name("joint", j, list(model.joint_names) + list(VIRTUAL), where=where)
    if len(set(joints)) != len(joints):
        raise MjtrackError(f"{where}: a parameter is named twice in {', '.join(joints)}")
    if "root_forward" in joints and ("root_x" in joints or "root_y" in joints):
        raise MjtrackError(f"{where}: root_forward cannot be estimated with root_x or root_y")
    angle = model.is_angle_dof()
    dofs, names, angular, distal = [], [], [], []
    for j in joints:
        if j == "root_forward":
            for needed in ("root_x", "root_y", "root_yaw"):
                model.joint_id(needed, where=f"{where} (root_forward needs it)")
            dofs.append(-1)
            names.append(j)
            angular.append(False)
            distal.append(False)
            continue
        for dof in model.dofs_of([j], where=where):
            dofs.append(int(dof))
            names.append(model.dof_names[dof])
            angular.append(bool(angle[dof]))
            distal.append(j.endswith(DISTAL))
    body_names = bodies if bodies is not None else default_bodies
    if body_names is None:
        body_ids = model.body_ids
    else:
        body_ids = []
        for b in body_names:
            if b not in model.body_names:
                raise unknown_name("body", b, model.body_names[1:], where=where)
            body_ids.append(model.body_names.index(b))
        body_ids = np.array(sorted(set(body_ids) & set(model.body_ids.tolist())), int)
    return ParamSet(
        name=name,
        names=tuple(names),
        bodies=np.asarray(body_ids, int),
        distal=np.array(distal, bool),
        angular=np.array(angular, bool),
        side=side,
        _dofs=tuple(dofs),
    )


def _other_side(body: str, side: str) -> bool:
    return body.startswith(f"{far_side(side)}_")
