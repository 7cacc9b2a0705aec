"""BVH motion files: reading (with line numbers in errors), forward kinematics, and writing the
body model's skeleton and a pose series so that Blender's BVH importer reads it.

Axes: BVH files are Y-up. The model is z-up facing +x; a vector (x, y, z) of the model is
(y, z, x) in the file, so the body faces +Z with +X to its left. Lengths are metres, angles
degrees. A joint's rotation channels compose in the order they are listed (the first is the
outermost), as in MuJoCo, where a body's joints compose in the order they are declared.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from .errors import MjtrackError
from .model import HINGE, SLIDE, BodyModel

AXES = "XYZ"


@dataclasses.dataclass(frozen=True)
class BvhJoint:
    name: str
    parent: int  # index into Bvh.joints, -1 for the root
    offset: np.ndarray  # (3,) in the parent's frame
    channels: tuple[str, ...]
    end_site: np.ndarray | None  # (3,) offset of the end site, if any


@dataclasses.dataclass(frozen=True)
class Bvh:
    """A parsed BVH file.

    Attributes
    ----------
    joints : tuple of BvhJoint
        In file order (parents before children).
    frame_time : float
        Seconds per frame.
    motion : (F, C) ndarray
        Channel values per frame: positions in file units, rotations in degrees.
    """

    joints: tuple
    frame_time: float
    motion: np.ndarray

    def column(self, joint: str, channel: str) -> int:
        """The motion column of a joint's channel (e.g. "Xrotation")."""
        c = 0
        for j in self.joints:
            for ch in j.channels:
                if j.name == joint and ch == channel:
                    return c
                c += 1
        raise KeyError((joint, channel))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)


def read_bvh(path: str | Path) -> Bvh:
    """Parse a BVH file; errors name the file and line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise MjtrackError(f"{path}: cannot read: {exc}") from None
    return parse_bvh(text, where=str(path))


def parse_bvh(text: str, *, where: str = "<bvh>") -> Bvh:
    lines = text.splitlines()
    tokens: list[tuple[str, int]] = []
    motion_line = None
    for n, line in enumerate(lines, start=1):
        if line.strip().upper().startswith("MOTION"):
            motion_line = n
            break
        tokens += [(t, n) for t in line.replace("{", " { ").replace("}", " } ").split()]
    if motion_line is None:
        raise MjtrackError(f"{where}: no MOTION section")
    pos = 0

    def take(expect: str | None = None) -> tuple[str, int]:
        nonlocal pos
        if pos >= len(tokens):
            raise MjtrackError(f"{where}:{motion_line}: the hierarchy ends early")
        tok, ln = tokens[pos]
        pos += 1
        if expect is not None and tok.upper() != expect:
            raise MjtrackError(f"{where}:{ln}: expected {expect}, found {tok!r}")
        return tok, ln

    def number() -> float:
        tok, ln = take()
        try:
            return float(tok)
        except ValueError:
            raise MjtrackError(f"{where}:{ln}: expected a number, found {tok!r}") from None

    take("HIERARCHY")
    joints: list[BvhJoint] = []

    def parse_joint(parent: int, keyword_line: int) -> None:
        name, _ = take()
        take("{")
        take("OFFSET")
        offset = np.array([number(), number(), number()])
        tok, ln = take("CHANNELS")
        count = int(number())
        channels = []
        for _ in range(count):
            ch, cl = take()
            if ch not in {f"{a}{k}" for a in AXES for k in ("position", "rotation")}:
                raise MjtrackError(f"{where}:{cl}: unknown channel {ch!r}")
            channels.append(ch)
        index = len(joints)
        joints.append(BvhJoint(name, parent, offset, tuple(channels), None))
        while True:
            tok, ln = take()
            key = tok.upper()
            if key == "}":
                return
            if key == "JOINT":
                parse_joint(index, ln)
            elif key == "END":
                take("SITE")
                take("{")
                take("OFFSET")
                end = np.array([number(), number(), number()])
                take("}")
                joints[index] = dataclasses.replace(joints[index], end_site=end)
            else:
                raise MjtrackError(f"{where}:{ln}: expected JOINT, End Site or }}, found {tok!r}")

    tok, ln = take("ROOT")
    parse_joint(-1, ln)
    if pos != len(tokens):
        raise MjtrackError(
            f"{where}:{tokens[pos][1]}: unexpected {tokens[pos][0]!r} after the root"
        )
    # MOTION
    rest = lines[motion_line:]
    header = {}
    i = 0
    while i < len(rest) and len(header) < 2:
        line = rest[i].strip()
        if line:
            key, _, value = line.partition(":")
            key = key.strip().lower()
            if key not in ("frames", "frame time"):
                raise MjtrackError(
                    f"{where}:{motion_line + 1 + i}: expected Frames: or Frame Time:"
                )
            try:
                header[key] = float(value)
            except ValueError:
                raise MjtrackError(
                    f"{where}:{motion_line + 1 + i}: bad number {value.strip()!r}"
                ) from None
        i += 1
    if len(header) < 2:
        raise MjtrackError(f"{where}: the MOTION section lacks Frames: or Frame Time:")
    nframes, frame_time = int(header["frames"]), header["frame time"]
    if frame_time <= 0:
        raise MjtrackError(f"{where}: Frame Time must be positive")
    ncol = sum(len(j.channels) for j in joints)
    data = []
    for k, line in enumerate(rest[i:], start=motion_line + 1 + i):
        if not line.strip():
            continue
        try:
            row = [float(x) for x in line.split()]
        except ValueError:
            raise MjtrackError(
                f"{where}:{k}: a frame holds something that is not a number"
            ) from None
        if len(row) != ncol:
            raise MjtrackError(
                f"{where}:{k}: a frame has {len(row)} values, the channels are {ncol}"
            )
        data.append(row)
    if len(data) < nframes:
        raise MjtrackError(f"{where}: {len(data)} frames, the header says {nframes}")
    motion = np.array(data[:nframes], float).reshape(nframes, ncol)
    if not np.all(np.isfinite(motion)):
        raise MjtrackError(f"{where}: the motion holds non-finite values")
    return Bvh(tuple(joints), frame_time, motion)


def _rot(axis: str, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def forward_kinematics(bvh: Bvh, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """World positions (J, 3) and rotations (J, 3, 3) of the joints in one frame."""
    J = len(bvh.joints)
    pos = np.zeros((J, 3))
    rot = np.zeros((J, 3, 3))
    row = bvh.motion[frame]
    c = 0
    for i, j in enumerate(bvh.joints):
        local_p = j.offset.copy()
        local_r = np.eye(3)
        for ch in j.channels:
            v = row[c]
            c += 1
            if ch.endswith("position"):
                local_p[AXES.index(ch[0])] += v
            else:
                local_r = local_r @ _rot(ch[0], v)
        if j.parent < 0:
            pos[i], rot[i] = local_p, local_r
        else:
            pos[i] = pos[j.parent] + rot[j.parent] @ local_p
            rot[i] = rot[j.parent] @ local_r
    return pos, rot


# --------------------------------------------------------------------------- the model's BVH
def to_file_axes(v) -> np.ndarray:
    """A model vector (x, y, z) in the file's axes (y, z, x)."""
    v = np.asarray(v, float)
    return v[..., [1, 2, 0]]


def from_file_axes(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v[..., [2, 0, 1]]


@dataclasses.dataclass(frozen=True)
class _Channel:
    joint: str  # BVH joint (body name)
    channel: str  # e.g. "Xrotation"
    qadr: int  # model qpos index, -1 for a constant zero
    sign: float


def skeleton(model: BodyModel) -> tuple[list, list[_Channel]]:
    """The model's BVH skeleton: (bodies in file order with offsets and channels, channels).

    Every body with geoms becomes a joint; its hinges become rotation channels about the file
    axis their axis lies along (hinges must be axis-aligned and bodies aligned at rest), padded
    to three; the root's slides become position channels.
    """
    m = model.model
    bodies = [b for b in range(1, m.nbody)]
    entries, channels = [], []
    for b in bodies:
        if not np.allclose(m.body_quat[b], [1, 0, 0, 0], atol=1e-9):
            raise MjtrackError(f"BVH export: body {model.body_names[b]} is turned at rest")
        name = model.body_names[b]
        rot, posch = [], []
        for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
            axis = to_file_axes(m.jnt_axis[j])
            k = int(np.argmax(np.abs(axis)))
            if not np.isclose(abs(axis[k]), 1.0, atol=1e-9):
                raise MjtrackError(f"BVH export: joint {model.joint_names[j]} is not axis-aligned")
            sign = float(np.sign(axis[k]))
            t = int(m.jnt_type[j])
            if t == HINGE:
                rot.append(_Channel(name, f"{AXES[k]}rotation", int(m.jnt_qposadr[j]), sign))
            elif t == SLIDE:
                posch.append(_Channel(name, f"{AXES[k]}position", int(m.jnt_qposadr[j]), sign))
            else:
                raise MjtrackError(
                    f"BVH export: joint {model.joint_names[j]} is not a hinge or slide"
                )
        if posch and m.body_parentid[b] != 0:
            raise MjtrackError(f"BVH export: only the root may slide ({name} does)")
        used = {c.channel[0] for c in rot}
        rot += [_Channel(name, f"{a}rotation", -1, 1.0) for a in "ZXY" if a not in used][
            : max(0, 3 - len(rot))
        ]
        if posch:
            posch = sorted(posch, key=lambda c: c.channel)
        chans = posch + rot
        parent = int(m.body_parentid[b])
        offset = to_file_axes(m.body_pos[b]) if parent != 0 else np.zeros(3)
        rest = to_file_axes(m.body_pos[b]) if posch else None  # the root's rest position
        children = [c for c in bodies if m.body_parentid[c] == b]
        end = None
        if not children:
            sites = [s for s in range(m.nsite) if m.site_bodyid[s] == b]
            far = max(sites, key=lambda s: np.linalg.norm(m.site_pos[s]), default=None)
            end = to_file_axes(m.site_pos[far]) if far is not None else np.array([0.0, 0.0, 0.1])
        entries.append((name, parent, offset, chans, end, rest))
        channels += chans
    return entries, channels


def _children(entries, model: BodyModel, i: int) -> list[int]:
    return [
        k for k, e in enumerate(entries) if e[1] != 0 and model.body_names[e[1]] == entries[i][0]
    ]


def model_bvh(model: BodyModel, qpos: np.ndarray, fps: float) -> str:
    """BVH text of the model's skeleton and a pose series (T, nq) at ``fps``.

    A channel's value is its joint's displacement from the rest pose (``qpos - qpos0``), in
    degrees for rotations; the root's position channels add the pelvis's rest position, so
    they give the pelvis's position in the world.
    """
    entries, _ = skeleton(model)
    roots = [i for i, e in enumerate(entries) if e[1] == 0]
    if len(roots) != 1:
        raise MjtrackError(f"BVH export: the model needs one root body, it has {len(roots)}")
    lines = ["HIERARCHY"]
    order: list[int] = []

    def emit(i: int, depth: int) -> None:
        name, _, offset, chans, end, _ = entries[i]
        order.append(i)
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {offset[0]:.6f} {offset[1]:.6f} {offset[2]:.6f}")
        lines.append(f"{pad}  CHANNELS {len(chans)} " + " ".join(c.channel for c in chans))
        for k in _children(entries, model, i):
            emit(k, depth + 1)
        if end is not None:
            lines.extend([f"{pad}  End Site", f"{pad}  {{",
                          f"{pad}    OFFSET {end[0]:.6f} {end[1]:.6f} {end[2]:.6f}", f"{pad}  }}"])  # fmt: skip
        lines.append(f"{pad}}}")

    emit(roots[0], 0)
    qpos0 = model.model.qpos0
    columns = [(c, entries[i][5]) for i in order for c in entries[i][3]]
    lines += ["MOTION", f"Frames: {len(qpos)}", f"Frame Time: {1.0 / fps:.8f}"]
    for q in qpos:
        vals = []
        for c, rest in columns:
            v = 0.0 if c.qadr < 0 else c.sign * (q[c.qadr] - qpos0[c.qadr])
            if c.channel.endswith("rotation"):
                v = math.degrees(v)
            elif rest is not None:
                v += rest[AXES.index(c.channel[0])]
            vals.append(f"{v:.6f}")
        lines.append(" ".join(vals))
    return "\n".join(lines) + "\n"


def qpos_from_model_bvh(model: BodyModel, bvh: Bvh) -> np.ndarray:
    """The pose series (F, nq) of a BVH written by :func:`model_bvh` for this model."""
    entries, channels = skeleton(model)
    rest = {e[0]: e[5] for e in entries}
    qpos0 = model.model.qpos0
    out = np.tile(qpos0, (len(bvh.motion), 1))
    for c in channels:
        if c.qadr < 0:
            continue
        try:
            col = bvh.motion[:, bvh.column(c.joint, c.channel)]
        except KeyError:
            raise MjtrackError(
                f"BVH has no {c.channel} on {c.joint}: not this model's skeleton"
            ) from None
        if c.channel.endswith("rotation"):
            out[:, c.qadr] = qpos0[c.qadr] + c.sign * np.radians(col)
        else:
            out[:, c.qadr] = qpos0[c.qadr] + c.sign * (
                col - rest[c.joint][AXES.index(c.channel[0])]
            )
    return out
