"""The tracker's view of a body MJCF: names, indices, ranges and forward kinematics."""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping
from pathlib import Path

import mujoco
import numpy as np

from .body import KEYPOINTS, SIDES, BodySize, body_xml
from .errors import MjtrackError, unknown_name

#: The group that holds the body's own geoms (the scene's props are in other groups).
BODY_GROUP = 1
#: Joint types as plain ints (numpy's ints do not compare with MuJoCo's enums in a tuple).
FREE, BALL, SLIDE, HINGE = (
    int(mujoco.mjtJoint.mjJNT_FREE),
    int(mujoco.mjtJoint.mjJNT_BALL),
    int(mujoco.mjtJoint.mjJNT_SLIDE),
    int(mujoco.mjtJoint.mjJNT_HINGE),
)
#: Number of dofs of each joint type.
JOINT_DOFS = {FREE: 6, BALL: 3, SLIDE: 1, HINGE: 1}


class BodyModel:
    """A compiled body model with a camera named ``view`` added for rendering.

    Parameters
    ----------
    xml : str
        A standalone MJCF of the body.
    source : str
        Where the XML came from, for error messages.

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    xml : str
        The standalone MJCF (what a result file stores as ``model_xml``).
    joint_names : tuple of str
        Every joint, in qpos order.
    dof_names : tuple of str
        One name per degree of freedom (a ball joint's three get ``_0``, ``_1``, ``_2``).
    body_ids : (B,) ndarray
        The bodies that carry geoms of the body group.
    """

    def __init__(self, xml: str, *, source: str = "<string>"):
        try:
            spec = mujoco.MjSpec.from_string(xml)
            self.xml = spec.to_xml()
            spec.worldbody.add_camera(name="view", pos=[0, -4, 1], fovy=45)
            self.model = spec.compile()
        except Exception as exc:  # MuJoCo raises ValueError with its own message
            msg = " ".join(str(exc).split())
            raise MjtrackError(f"{source}: the MJCF does not compile: {msg}") from None
        self.source = source
        m = self.model
        self.data = mujoco.MjData(m)
        self.cam_id = m.ncam - 1
        self.joint_names = tuple(m.joint(j).name for j in range(m.njnt))
        dof_names = []
        for j in range(m.njnt):
            n = JOINT_DOFS[int(m.jnt_type[j])]
            name = self.joint_names[j]
            dof_names += [name] if n == 1 else [f"{name}_{k}" for k in range(n)]
        self.dof_names = tuple(dof_names)
        self.body_names = tuple(m.body(b).name for b in range(m.nbody))
        body_geoms = (m.geom_group == BODY_GROUP) & (m.geom_bodyid > 0)
        if not body_geoms.any():
            body_geoms = m.geom_bodyid > 0
        self.body_geom_mask = body_geoms
        self.body_ids = np.unique(m.geom_bodyid[body_geoms])
        if m.nbody < 2 or not len(self.body_ids):
            raise MjtrackError(f"{source}: the model has no body with geoms to track")
        self.site_names = tuple(m.site(s).name for s in range(m.nsite))
        self.keypoint_ids = np.array(
            [self.site_names.index(k) for k in KEYPOINTS if k in self.site_names], int
        )
        self.keypoint_names = tuple(self.site_names[i] for i in self.keypoint_ids)

    @classmethod
    def from_size(cls, size: BodySize | None = None) -> BodyModel:
        return cls(body_xml(size), source="<bundled body model>")

    @classmethod
    def from_file(cls, path: str | Path) -> BodyModel:
        path = Path(path)
        try:
            spec = mujoco.MjSpec.from_file(str(path))
            xml = spec.to_xml()
        except Exception as exc:
            msg = " ".join(str(exc).split())
            raise MjtrackError(f"{path}: the MJCF does not compile: {msg}") from None
        return cls(xml, source=str(path))

    # ----------------------------------------------------------------- names and indices
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    def joint_id(self, name: str, *, where: str = "") -> int:
        if name not in self.joint_names:
            raise unknown_name("joint", name, self.joint_names, where=where)
        return self.joint_names.index(name)

    def dofs_of(self, joints: Iterable[str], *, where: str = "") -> np.ndarray:
        """The dof indices (sorted) of the named joints."""
        m = self.model
        dofs = []
        for name in joints:
            j = self.joint_id(name, where=where)
            n = JOINT_DOFS[int(m.jnt_type[j])]
            dofs += range(m.jnt_dofadr[j], m.jnt_dofadr[j] + n)
        return np.array(sorted(set(dofs)), int)

    def is_angle_dof(self) -> np.ndarray:
        """(nv,) bool: True where the dof is a rotation (rad), False for translations (m)."""
        m = self.model
        out = np.ones(m.nv, bool)
        for j in range(m.njnt):
            t, a = int(m.jnt_type[j]), m.jnt_dofadr[j]
            if t == SLIDE:
                out[a] = False
            elif t == FREE:
                out[a : a + 3] = False
        return out

    def hinge_joints(self) -> tuple[str, ...]:
        m = self.model
        return tuple(n for j, n in enumerate(self.joint_names) if m.jnt_type[j] == HINGE)

    # ----------------------------------------------------------------- poses
    def qpos_from_named(
        self, values: Mapping[str, float], *, degrees: bool = False, where: str = ""
    ) -> np.ndarray:
        """A qpos (nq,) from named joint values; unnamed joints keep their reference value.

        Parameters
        ----------
        values : mapping of str to float
            Joint values: rad (or degrees with ``degrees=True``) for hinges, m for slides.
        """
        m = self.model
        qpos = m.qpos0.copy()
        for name, value in values.items():
            j = self.joint_id(name, where=where)
            t = int(m.jnt_type[j])
            if t not in (HINGE, SLIDE):
                raise MjtrackError(f"{where or 'pose'}: joint {name!r} is not a hinge or slide")
            v = float(value)
            if not math.isfinite(v):
                raise MjtrackError(f"{where or 'pose'}: joint {name!r} has a non-finite value")
            if degrees and t == HINGE:
                v = math.radians(v)
            qpos[m.jnt_qposadr[j]] = v
        return qpos

    def named(self, qpos: np.ndarray, *, degrees: bool = False) -> dict[str, float]:
        """Hinge and slide joint values of ``qpos`` by name (rad or degrees, and m)."""
        m = self.model
        out = {}
        for j, name in enumerate(self.joint_names):
            t = int(m.jnt_type[j])
            if t in (HINGE, SLIDE):
                v = float(qpos[m.jnt_qposadr[j]])
                if degrees and t == HINGE:
                    v = math.degrees(v)
                out[name] = v
        return out

    @functools.cached_property
    def limits(self):
        """(joint ids, qpos addresses, lows, highs) of the limited hinge and slide joints: (n,)
        each (rad or m)."""
        m = self.model
        j = np.flatnonzero(m.jnt_limited.astype(bool) & np.isin(m.jnt_type, (SLIDE, HINGE)))
        return j, m.jnt_qposadr[j], m.jnt_range[j, 0], m.jnt_range[j, 1]

    def out_of_range(self, qpos: np.ndarray, *, tol: float = 1e-9) -> list[str]:
        """Names of limited joints whose value in ``qpos`` lies outside their range."""
        j, adr, lo, hi = self.limits
        v = np.asarray(qpos)[adr]
        return [self.joint_names[i] for i in j[(v < lo - tol) | (v > hi + tol)]]

    def range_excess(self, qpos: np.ndarray, *, skip: np.ndarray | None = None) -> float:
        """How far (rad or m) ``qpos`` goes past its limited hinge and slide joints' ranges at
        most; 0 inside them. ``skip``: (njnt,) bool, joints not counted."""
        j, adr, lo, hi = self.limits
        v = np.asarray(qpos)[adr]
        over = np.maximum(lo - v, v - hi)
        if skip is not None:
            over = over[~skip[j]]
        return float(max(0.0, np.max(over, initial=0.0)))

    def clip_to_range(self, qpos: np.ndarray) -> bool:
        """Clip limited hinge and slide joints of ``qpos`` in place; True if any was clipped."""
        _, adr, lo, hi = self.limits
        v = qpos[adr]
        hit = bool(np.any((v < lo) | (v > hi)))
        if hit:
            qpos[adr] = np.minimum(np.maximum(v, lo), hi)
        return hit

    def kinematics(self, qpos: np.ndarray, data: mujoco.MjData | None = None) -> mujoco.MjData:
        """Forward kinematics at ``qpos`` (body, geom and site poses, and the dof axes that the
        Jacobian functions read), in ``data``."""
        d = self.data if data is None else data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        return d

    def keypoints(self, qpos: np.ndarray) -> np.ndarray:
        """World positions (K, 3), m, of the keypoint sites at ``qpos``."""
        return self.kinematics(qpos).site_xpos[self.keypoint_ids].copy()

    def camera_side(self, qpos: np.ndarray, camera_position: np.ndarray) -> str:
        """The side ("left" or "right") whose shoulder and hip are nearer the camera."""
        d = self.kinematics(qpos)
        dist = {}
        for side in SIDES:
            ids = [
                self.site_names.index(f"{side}_{p}")
                for p in ("shoulder", "hip")
                if f"{side}_{p}" in self.site_names
            ]
            if not ids:
                return "right"
            dist[side] = float(np.linalg.norm(d.site_xpos[ids] - camera_position, axis=1).mean())
        return min(dist, key=dist.get)
