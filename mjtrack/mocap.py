"""Motion capture clips: BVH and ASF/AMC read into joint positions over time.

A :class:`Clip` holds, per frame, the world position of every joint of the source skeleton (the
start of each bone), in the source's units and axes (Y up), at the source's frame rate.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from .bvh import forward_kinematics, read_bvh
from .errors import MjtrackError


@dataclasses.dataclass(frozen=True)
class Clip:
    """Joint positions of a captured motion.

    Attributes
    ----------
    names : tuple of str
        Joint names (BVH joints, or ASF bones by the joint at their start).
    positions : (F, J, 3) ndarray
        World positions, source units, Y up.
    ends : dict of str to (F, 3) ndarray
        Positions of the ends of leaf bones (BVH end sites, ASF bone ends), by joint name.
    fps : float
    source : str
    """

    names: tuple
    positions: np.ndarray
    ends: dict
    fps: float
    source: str

    def __len__(self) -> int:
        return len(self.positions)

    def joint(self, name: str) -> np.ndarray:
        return self.positions[:, self.names.index(name)]


def read_clip(path: str | Path, skeleton: str | Path | None = None) -> Clip:
    """Read a .bvh clip, or an .amc clip with its .asf skeleton (leading T-poses dropped)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".bvh":
        clip = _bvh_clip(path)
    elif suffix == ".amc":
        if skeleton is None:
            raise MjtrackError(f"{path}: an AMC clip needs its skeleton (--skeleton ACTOR.asf)")
        clip = _amc_clip(Path(skeleton), path)
    else:
        raise MjtrackError(
            f"{path}: read .bvh, or .amc with --skeleton .asf, not {suffix or 'this'}"
        )
    return drop_reference_pose(clip)


def drop_reference_pose(clip: Clip) -> Clip:
    """Drop leading frames from which the motion jumps (a T-pose exported before the take).

    A frame goes when the joints move from it to the next frame more than three times as far as
    they do between frames in the clip as a whole (at most the first tenth of the clip goes).
    """
    pos = clip.positions
    if len(pos) < 4:
        return clip
    step = np.linalg.norm(np.diff(pos, axis=0), axis=2).mean(axis=1)  # (F-1,)
    typical = np.median(step) + 1e-12
    k = 0
    while k < max(1, len(step) // 10) and step[k] > 3 * typical:
        k += 1
    if k == 0:
        return clip
    return dataclasses.replace(
        clip, positions=pos[k:], ends={n: e[k:] for n, e in clip.ends.items()}
    )


def _bvh_clip(path: Path) -> Clip:
    bvh = read_bvh(path)
    F = len(bvh.motion)
    J = len(bvh.joints)
    pos = np.empty((F, J, 3))
    ends = {j.name: np.empty((F, 3)) for j in bvh.joints if j.end_site is not None}
    for f in range(F):
        p, r = forward_kinematics(bvh, f)
        pos[f] = p
        for i, j in enumerate(bvh.joints):
            if j.end_site is not None:
                ends[j.name][f] = p[i] + r[i] @ j.end_site
    return Clip(bvh.names, pos, ends, 1.0 / bvh.frame_time, str(path))


# --------------------------------------------------------------------------- ASF / AMC
@dataclasses.dataclass(frozen=True)
class _Bone:
    name: str
    parent: str
    direction: np.ndarray
    length: float
    axis: np.ndarray  # C: the bone's frame, from its axis angles
    dofs: tuple


def _euler_xyz(deg) -> np.ndarray:
    """Rotation Rz @ Ry @ Rx for angles (x, y, z) in degrees (the Acclaim convention)."""
    x, y, z = (math.radians(a) for a in deg)
    cx, sx, cy, sy, cz, sz = (
        math.cos(x),
        math.sin(x),
        math.cos(y),
        math.sin(y),
        math.cos(z),
        math.sin(z),
    )
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _read_asf(path: Path):
    try:
        lines = path.read_text(encoding="latin-1").splitlines()
    except OSError as exc:
        raise MjtrackError(f"{path}: cannot read: {exc}") from None
    bones: dict[str, _Bone] = {}
    parents: dict[str, str] = {}
    root_axis = np.eye(3)
    section = None
    cur: dict = {}
    for n, raw in enumerate(lines, start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith(":"):
            section = line.split()[0][1:].lower()
            if section == "root":
                cur = {}
            continue
        words = line.split()
        try:
            if section == "root" and words[0] == "orientation":
                root_axis = _euler_xyz([float(w) for w in words[1:4]])
            elif section == "bonedata":
                if words[0] == "begin":
                    cur = {"dofs": ()}
                elif words[0] == "end":
                    if "name" not in cur or "direction" not in cur or "length" not in cur:
                        raise MjtrackError(
                            f"{path}:{n}: a bone lacks its name, direction or length"
                        )
                    bones[cur["name"]] = _Bone(cur["name"], "", cur["direction"], cur["length"],
                                               cur.get("axis", np.eye(3)), cur["dofs"])  # fmt: skip
                elif words[0] == "name":
                    cur["name"] = words[1]
                elif words[0] == "direction":
                    d = np.array([float(w) for w in words[1:4]])
                    cur["direction"] = d / (np.linalg.norm(d) or 1.0)
                elif words[0] == "length":
                    cur["length"] = float(words[1])
                elif words[0] == "axis":
                    if len(words) >= 5 and words[4].upper() != "XYZ":
                        raise MjtrackError(
                            f"{path}:{n}: axis order {words[4]} is not supported (XYZ)"
                        )
                    cur["axis"] = _euler_xyz([float(w) for w in words[1:4]])
                elif words[0] == "dof":
                    cur["dofs"] = tuple(w.lower() for w in words[1:])
            elif section == "hierarchy" and words[0] not in ("begin", "end"):
                for child in words[1:]:
                    parents[child] = words[0]
        except (ValueError, IndexError):
            raise MjtrackError(f"{path}:{n}: cannot read {line!r}") from None
    if not bones:
        raise MjtrackError(f"{path}: no :bonedata in the skeleton")
    for name in bones:
        if name not in parents:
            raise MjtrackError(f"{path}: bone {name} is not in the :hierarchy")
        bones[name] = dataclasses.replace(bones[name], parent=parents[name])
    return bones, root_axis


def _amc_clip(asf: Path, amc: Path) -> Clip:
    bones, root_axis = _read_asf(asf)
    try:
        lines = amc.read_text(encoding="latin-1").splitlines()
    except OSError as exc:
        raise MjtrackError(f"{amc}: cannot read: {exc}") from None
    frames: list[dict] = []
    for n, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith(("#", ":")):
            continue
        words = line.split()
        if len(words) == 1 and words[0].isdigit():
            frames.append({})
            continue
        if not frames:
            raise MjtrackError(f"{amc}:{n}: a value before the first frame number")
        try:
            values = [float(w) for w in words[1:]]
        except ValueError:
            raise MjtrackError(f"{amc}:{n}: cannot read {line!r}") from None
        name = words[0]
        if name != "root" and name not in bones:
            raise MjtrackError(f"{amc}:{n}: bone {name!r} is not in {asf.name}")
        expected = 6 if name == "root" else len(bones[name].dofs)
        if len(values) != expected:
            raise MjtrackError(
                f"{amc}:{n}: {name} has {len(values)} values, its dofs are {expected}"
            )
        frames[-1][name] = values
    if not frames:
        raise MjtrackError(f"{amc}: no frames")
    order = _topological(bones)
    names = ("root",) + tuple(order)
    F = len(frames)
    pos = np.zeros((F, len(names), 3))
    ends = {}
    leaf = {b for b in bones if not any(c.parent == b for c in bones.values())}
    for b in leaf:
        ends[b] = np.zeros((F, 3))
    root_inv = root_axis.T
    for f, frame in enumerate(frames):
        r = frame.get("root", [0.0] * 6)
        mat = {"root": root_axis @ _euler_xyz(r[3:6]) @ root_inv}
        end = {"root": np.array(r[:3])}
        pos[f, 0] = end["root"]
        for i, b in enumerate(order, start=1):
            bone = bones[b]
            angles = dict.fromkeys(("rx", "ry", "rz"), 0.0)
            for dof, v in zip(bone.dofs, frame.get(b, [0.0] * len(bone.dofs)), strict=False):
                angles[dof] = v
            local = bone.axis @ _euler_xyz([angles["rx"], angles["ry"], angles["rz"]]) @ bone.axis.T
            mat[b] = mat[bone.parent] @ local
            pos[f, i] = end[bone.parent]  # a bone starts where its parent ends
            end[b] = end[bone.parent] + bone.length * (mat[b] @ bone.direction)
            if b in ends:
                ends[b][f] = end[b]
    if not np.all(np.isfinite(pos)):
        raise MjtrackError(f"{amc}: the motion holds non-finite values")
    return Clip(names, pos, ends, 120.0, str(amc))


def _topological(bones: dict) -> list[str]:
    out, seen = [], {"root"}
    pending = list(bones)
    while pending:
        progressed = False
        for b in list(pending):
            if bones[b].parent in seen:
                out.append(b)
                seen.add(b)
                pending.remove(b)
                progressed = True
        if not progressed:
            raise MjtrackError(f"bones {', '.join(pending)} do not hang from the root")
    return out
