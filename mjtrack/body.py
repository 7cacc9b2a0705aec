"""The body model: a full human as an MJCF of capsules and boxes, built from body dimensions.

The model stands at the origin facing +x with z up (so its left is +y) when every joint is at
zero, except ``root_z``, whose value is the pelvis height above the floor. Lengths are metres and
angles radians. Every joint is a hinge or a slide, so ``nq == nv`` and a joint's value is its
angle or offset. Positive angles are anatomical flexion (the limb moves forward), abduction (it
moves away from the midline) and internal twist; the axes of the left and right sides mirror each
other, so equal values on both sides give a symmetric pose.

The default dimensions are fractions of the standing height from the anthropometric table of
Drillis and Contini (1966), as reproduced in D. A. Winter, *Biomechanics and Motor Control of
Human Movement*, 4th ed., 2009, Fig. 4.1; radii and trunk depths are rounded adult averages.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

from .errors import MjtrackError

SIDES = ("left", "right")


def far_side(near: str) -> str:
    """The side that is not ``near`` (one of SIDES)."""
    return next(s for s in SIDES if s != near)


#: Fractions of the standing height (Winter 2009, Fig. 4.1) and adult average radii, all x height.
_DEFAULT_FRACTIONS = {
    "hip_height": 0.530,
    "waist_height": 0.600,
    "shoulder_height": 0.810,
    "chest_top": 0.830,
    "neck_height": 0.870,
    "head_radius": 0.058,
    "shoulder_width": 0.224,
    "hip_width": 0.106,
    "upper_arm_length": 0.186,
    "forearm_length": 0.146,
    "hand_length": 0.108,
    "thigh_length": 0.245,
    "shin_length": 0.246,
    "ankle_height": 0.039,
    "foot_length": 0.152,
    "foot_width": 0.055,
    "upper_arm_radius": 0.026,
    "forearm_radius": 0.020,
    "hand_radius": 0.015,
    "thigh_radius": 0.040,
    "shin_radius": 0.028,
    "neck_radius": 0.030,
    "chest_depth": 0.118,
    "chest_width": 0.190,
    "pelvis_depth": 0.110,
    "pelvis_width": 0.180,
}

#: Joint ranges (rad) of an adult, from the usual clinical range-of-motion tables.
JOINT_RANGES = {
    "waist_flex": (-0.52, 1.57),
    "waist_bend": (-0.52, 0.52),
    "waist_twist": (-0.79, 0.79),
    "shoulder_flex": (-1.05, 3.14),
    "shoulder_abduct": (-0.35, 3.14),
    "shoulder_twist": (-1.57, 1.57),
    "elbow": (0.0, 2.62),
    "hip_flex": (-0.52, 2.09),
    "hip_abduct": (-0.52, 0.79),
    "hip_twist": (-0.79, 0.79),
    "knee": (0.0, 2.44),
    "ankle": (-0.87, 0.52),
}

#: The keypoint sites, in the order that MPJPE and the result files use.
KEYPOINTS = ("head",) + tuple(
    f"{side}_{part}"
    for side in SIDES
    for part in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")
)

#: Root joints: three slides (m) then yaw, pitch and roll hinges (rad), intrinsic z-y-x.
ROOT_JOINTS = ("root_x", "root_y", "root_z", "root_yaw", "root_pitch", "root_roll")


@dataclasses.dataclass(frozen=True)
class BodySize:
    """The dimensions of a person, in metres.

    Heights are of the joint centres above the floor when standing; widths are between the left
    and right joint centres; ``*_depth`` and ``*_width`` of the chest and pelvis are full box
    sizes. Build one with :meth:`from_height`, which fills in what is not given.
    """

    height: float
    hip_height: float
    waist_height: float
    shoulder_height: float
    chest_top: float
    neck_height: float
    head_radius: float
    shoulder_width: float
    hip_width: float
    upper_arm_length: float
    forearm_length: float
    hand_length: float
    thigh_length: float
    shin_length: float
    ankle_height: float
    foot_length: float
    foot_width: float
    upper_arm_radius: float
    forearm_radius: float
    hand_radius: float
    thigh_radius: float
    shin_radius: float
    neck_radius: float
    chest_depth: float
    chest_width: float
    pelvis_depth: float
    pelvis_width: float

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_height(cls, height: float = 1.70, **overrides: float) -> BodySize:
        """A body of the given standing height with average proportions.

        Parameters
        ----------
        height : float
            Standing height, m.
        **overrides : float
            Any other field, m, in place of its average. The hip height follows a changed thigh,
            shin or ankle height unless it is given itself.
        """
        from .errors import unknown_name

        for key in overrides:
            if key not in _DEFAULT_FRACTIONS:
                raise unknown_name("body dimension", key, _DEFAULT_FRACTIONS)
        values = {k: f * height for k, f in _DEFAULT_FRACTIONS.items()}
        values.update(overrides)
        if "hip_height" not in overrides:
            values["hip_height"] = (
                values["thigh_length"] + values["shin_length"] + values["ankle_height"]
            )
        return cls(height=height, **values).validated()

    def scaled(self, limbs: float = 1.0, *, all: float = 1.0) -> BodySize:
        """A copy with limb lengths times ``limbs`` and every dimension times ``all``."""
        limb_fields = {
            "upper_arm_length",
            "forearm_length",
            "hand_length",
            "thigh_length",
            "shin_length",
        }
        values = {}
        for name in self.fields():
            v = getattr(self, name) * all
            if name in limb_fields:
                v *= limbs
            values[name] = v
        leg_gain = (values["thigh_length"] + values["shin_length"] + values["ankle_height"]) - (
            self.thigh_length + self.shin_length + self.ankle_height
        ) * all
        for name in ("hip_height", "waist_height", "shoulder_height", "chest_top", "neck_height"):
            values[name] += leg_gain
        values["height"] += leg_gain
        return BodySize(**values).validated()

    def validated(self) -> BodySize:
        for name in self.fields():
            v = getattr(self, name)
            if not (v == v and 0 < v < 5):  # also rejects NaN
                raise MjtrackError(f"body dimension {name} = {v!r} m is not in (0, 5)")
        order = ["hip_height", "waist_height", "chest_top", "neck_height"]
        for lo, hi in zip(order, order[1:], strict=False):
            if getattr(self, lo) >= getattr(self, hi):
                raise MjtrackError(f"body dimension {lo} must be below {hi}")
        if self.shoulder_height >= self.chest_top + self.head_radius:
            raise MjtrackError("body dimension shoulder_height must be below the chest top")
        return self


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.4g}" if abs(v) > 1e-12 else "0" for v in values)


def _sub(parent: ET.Element, tag: str, **attrib: str) -> ET.Element:
    return ET.SubElement(parent, tag, {k.rstrip("_"): v for k, v in attrib.items()})


def body_xml(size: BodySize | None = None, *, name: str = "human") -> str:
    """The MJCF of the body, as a string.

    Parameters
    ----------
    size : BodySize, optional
        The dimensions; the average 1.70 m adult by default.
    name : str
        The model name.
    """
    s = size or BodySize.from_height()
    root = ET.Element("mujoco", model=name)
    _sub(root, "compiler", angle="radian", autolimits="true")
    _sub(root, "visual").append(ET.Element("global", offwidth="1920", offheight="1080"))

    asset = _sub(root, "asset")
    palette = {
        "skin": ("0.85 0.66 0.55", "0.75 0.55 0.45"),
        "shirt": ("0.20 0.35 0.65", "0.85 0.85 0.80"),
        "trousers": ("0.25 0.25 0.28", "0.65 0.55 0.40"),
        "shoe": ("0.15 0.10 0.08", "0.50 0.45 0.40"),
    }
    for mat, (rgb1, rgb2) in palette.items():
        _sub(
            asset,
            "texture",
            name=mat,
            type="cube",
            builtin="flat",
            mark="random",
            random="0.1",
            width="128",
            height="128",
            rgb1=rgb1,
            rgb2=rgb2,
        )
        _sub(asset, "material", name=mat, texture=mat)

    default = _sub(root, "default")
    human = _sub(default, "default", class_="human")
    _sub(human, "geom", contype="0", conaffinity="0", group="1", density="1000")
    _sub(human, "joint", type="hinge", damping="1", armature="0.01")
    _sub(human, "site", group="4", size="0.015", rgba="1 0.2 0.2 1")
    for cls, geom_type in (("limb", "capsule"), ("trunk", "box"), ("head", "capsule")):
        _sub(_sub(human, "default", class_=cls), "geom", type=geom_type)
    _sub(_sub(human, "default", class_="root"), "joint", type="slide", damping="0", armature="0")
    _sub(_sub(human, "default", class_="root_rot"), "joint", damping="0", armature="0")

    world = _sub(root, "worldbody")
    # root_z's reference value is the standing pelvis height, so its value is the pelvis height.
    pelvis = _sub(world, "body", name="pelvis", pos=_fmt(0, 0, s.hip_height), childclass="human")
    axes = ("1 0 0", "0 1 0", "0 0 1", "0 0 1", "0 1 0", "1 0 0")
    for joint, axis in zip(ROOT_JOINTS, axes, strict=True):
        attrs = {"name": joint, "axis": axis}
        if joint == "root_z":
            attrs["ref"] = _fmt(s.hip_height)
        _sub(pelvis, "joint", class_="root" if joint in ROOT_JOINTS[:3] else "root_rot", **attrs)
    _sub(
        pelvis,
        "geom",
        name="pelvis",
        class_="trunk",
        material="trousers",
        pos=_fmt(0, 0, 0.4 * (s.waist_height - s.hip_height)),
        size=_fmt(s.pelvis_depth / 2, s.pelvis_width / 2, 0.65 * (s.waist_height - s.hip_height)),
    )

    chest = _sub(pelvis, "body", name="chest", pos=_fmt(0, 0, s.waist_height - s.hip_height))
    _joint(chest, "waist_flex", "0 1 0")
    _joint(chest, "waist_bend", "1 0 0")
    _joint(chest, "waist_twist", "0 0 1")
    half = (s.chest_top - s.waist_height) / 2
    _sub(
        chest,
        "geom",
        name="chest",
        class_="trunk",
        material="shirt",
        pos=_fmt(0, 0, half),
        size=_fmt(s.chest_depth / 2, s.chest_width / 2, half),
    )

    head = _sub(chest, "body", name="head", pos=_fmt(0, 0, s.neck_height - s.waist_height))
    neck_base = s.chest_top - s.neck_height
    _sub(
        head,
        "geom",
        name="neck",
        class_="limb",
        material="skin",
        size=_fmt(s.neck_radius),
        fromto=_fmt(0, 0, neck_base, 0, 0, s.head_radius * 0.5),
    )
    centre = 1.1 * s.head_radius
    _sub(
        head,
        "geom",
        name="head",
        class_="head",
        material="skin",
        pos=_fmt(0, 0, centre),
        size=_fmt(s.head_radius, 0.25 * s.head_radius),
    )
    _sub(head, "site", name="head", pos=_fmt(0, 0, centre))

    for side in SIDES:
        sign = 1.0 if side == "left" else -1.0
        _arm(chest, s, side, sign)
        _leg(pelvis, s, side, sign)

    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _joint(body: ET.Element, name: str, axis: str) -> None:
    key = name.split("_", 1)[1] if name.startswith(SIDES) else name
    lo, hi = JOINT_RANGES[key]
    _sub(body, "joint", name=name, axis=axis, range=_fmt(lo, hi))


def _axes(sign: float) -> tuple[str, str, str]:
    """Flex, abduct and twist axes of a limb on the side of ``sign`` (+1 left, -1 right)."""
    return "0 -1 0", _fmt(sign, 0, 0), _fmt(0, 0, sign)


def _arm(chest: ET.Element, s: BodySize, side: str, sign: float) -> None:
    flex, abduct, twist = _axes(sign)
    upper = _sub(
        chest,
        "body",
        name=f"{side}_upper_arm",
        pos=_fmt(0, sign * s.shoulder_width / 2, s.shoulder_height - s.waist_height),
    )
    _joint(upper, f"{side}_shoulder_flex", flex)
    _joint(upper, f"{side}_shoulder_abduct", abduct)
    _joint(upper, f"{side}_shoulder_twist", twist)
    _sub(
        upper,
        "geom",
        name=f"{side}_upper_arm",
        class_="limb",
        material="shirt",
        size=_fmt(s.upper_arm_radius),
        fromto=_fmt(0, 0, 0, 0, 0, -s.upper_arm_length),
    )
    _sub(upper, "site", name=f"{side}_shoulder")

    fore = _sub(upper, "body", name=f"{side}_forearm", pos=_fmt(0, 0, -s.upper_arm_length))
    _joint(fore, f"{side}_elbow", "0 -1 0")
    _sub(
        fore,
        "geom",
        name=f"{side}_forearm",
        class_="limb",
        material="shirt",
        size=_fmt(s.forearm_radius),
        fromto=_fmt(0, 0, 0, 0, 0, -s.forearm_length),
    )
    hand_end = s.forearm_length + 0.75 * s.hand_length - s.hand_radius
    _sub(
        fore,
        "geom",
        name=f"{side}_hand",
        class_="limb",
        material="skin",
        size=_fmt(s.hand_radius),
        fromto=_fmt(0, 0, -s.forearm_length, 0, 0, -hand_end),
    )
    _sub(fore, "site", name=f"{side}_elbow")
    _sub(fore, "site", name=f"{side}_wrist", pos=_fmt(0, 0, -s.forearm_length))


def _leg(pelvis: ET.Element, s: BodySize, side: str, sign: float) -> None:
    flex, abduct, twist = _axes(sign)
    thigh = _sub(pelvis, "body", name=f"{side}_thigh", pos=_fmt(0, sign * s.hip_width / 2, 0))
    _joint(thigh, f"{side}_hip_flex", flex)
    _joint(thigh, f"{side}_hip_abduct", abduct)
    _joint(thigh, f"{side}_hip_twist", twist)
    _sub(
        thigh,
        "geom",
        name=f"{side}_thigh",
        class_="limb",
        material="trousers",
        size=_fmt(s.thigh_radius),
        fromto=_fmt(0, 0, 0, 0, 0, -s.thigh_length),
    )
    _sub(thigh, "site", name=f"{side}_hip")

    shin = _sub(thigh, "body", name=f"{side}_shin", pos=_fmt(0, 0, -s.thigh_length))
    _joint(shin, f"{side}_knee", "0 1 0")
    _sub(
        shin,
        "geom",
        name=f"{side}_shin",
        class_="limb",
        material="trousers",
        size=_fmt(s.shin_radius),
        fromto=_fmt(0, 0, 0, 0, 0, -s.shin_length),
    )
    _sub(shin, "site", name=f"{side}_knee")

    foot = _sub(shin, "body", name=f"{side}_foot", pos=_fmt(0, 0, -s.shin_length))
    _joint(foot, f"{side}_ankle", "0 -1 0")
    heel = 0.22 * s.foot_length
    _sub(
        foot,
        "geom",
        name=f"{side}_foot",
        class_="trunk",
        material="shoe",
        pos=_fmt(s.foot_length / 2 - heel, 0, -s.ankle_height / 2),
        size=_fmt(s.foot_length / 2, s.foot_width / 2, s.ankle_height / 2),
    )
    _sub(foot, "site", name=f"{side}_ankle")
    _sub(foot, "site", name=f"{side}_heel", pos=_fmt(-heel, 0, -s.ankle_height))
    _sub(foot, "site", name=f"{side}_toe", pos=_fmt(s.foot_length - heel, 0, -s.ankle_height))


def scene_xml(
    body_file: str = "human.xml",
    *,
    floor: bool = True,
    extra_worldbody: str = "",
    extra_asset: str = "",
) -> str:
    """An MJCF scene that includes the body file and adds a floor, a light and a camera.

    Parameters
    ----------
    body_file : str
        The body MJCF to include (a file name, resolved beside the scene or in the assets).
    floor : bool
        Add a floor plane at z = 0.
    extra_worldbody, extra_asset : str
        MJCF fragments added to the scene's ``worldbody`` and ``asset`` (props such as stairs).
    """
    floor_xml = (
        '    <geom name="floor" type="plane" size="0 0 0.05" material="floor" group="2"/>\n'
        if floor
        else ""
    )
    return f"""<mujoco model="scene">
  <include file="{body_file}"/>
  <statistic center="0 0 0.9" extent="3"/>
  <visual>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
    <map znear="0.01" zfar="50"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="floor" type="2d" builtin="checker" width="512" height="512"
      rgb1="0.55 0.52 0.48" rgb2="0.45 0.43 0.40" mark="random" random="0.2" markrgb="0.3 0.3 0.3"/>
    <material name="floor" texture="floor" texrepeat="4 4" texuniform="true"/>
{extra_asset}  </asset>
  <worldbody>
    <light name="sun" pos="0 -2 5" dir="0.2 0.4 -1" directional="true" diffuse="0.35 0.35 0.35"
      castshadow="false"/>
{floor_xml}    <camera name="view" pos="0 -4 1" xyaxes="1 0 0 0 0 1" fovy="45"/>
{extra_worldbody}  </worldbody>
</mujoco>
"""
