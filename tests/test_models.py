"""Every model loads; the bundled MJCF is the generator's; dimensions and ranges are a human's."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjtrack.body import JOINT_RANGES, KEYPOINTS, BodySize, body_xml, scene_xml
from mjtrack.errors import MjtrackError
from mjtrack.model import BodyModel

MJCF = Path(__file__).resolve().parents[1] / "mjcf"


@pytest.mark.parametrize("path", sorted(MJCF.glob("*.xml")), ids=lambda p: p.name)
def test_every_mjcf_loads(path):
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nbody >= 14


def test_bundled_mjcf_is_the_generated_default():
    assert (MJCF / "human.xml").read_text() == body_xml(), "run: python tools/make_mjcf.py"
    assert (MJCF / "scene.xml").read_text() == scene_xml("human.xml"), (
        "run: python tools/make_mjcf.py"
    )


def test_standing_pose_matches_the_dimensions(body_model):
    s = BodySize.from_height(1.70)
    d = body_model.kinematics(body_model.model.qpos0)
    site = {n: d.site_xpos[i] for i, n in enumerate(body_model.site_names)}
    assert site["left_hip"][2] == pytest.approx(s.hip_height, abs=1e-6)
    assert site["left_knee"][2] == pytest.approx(s.hip_height - s.thigh_length, abs=1e-6)
    assert site["left_heel"][2] == pytest.approx(0.0, abs=1e-6)  # standing on the floor
    assert site["left_shoulder"][1] == pytest.approx(s.shoulder_width / 2, abs=1e-6)
    assert site["right_shoulder"][1] == pytest.approx(-s.shoulder_width / 2, abs=1e-6)
    assert set(KEYPOINTS) <= set(body_model.site_names)


def test_root_z_is_the_pelvis_height(body_model):
    q = body_model.qpos_from_named({"root_z": 0.5})
    d = body_model.kinematics(q)
    assert d.xpos[body_model.body_names.index("pelvis")][2] == pytest.approx(0.5)


def test_positive_flexion_moves_limbs_forward_and_sides_mirror(body_model):
    names = body_model.site_names
    for joint, site in [("hip_flex", "knee"), ("shoulder_flex", "elbow")]:
        for side in ("left", "right"):
            q = body_model.qpos_from_named({f"{side}_{joint}": 30.0}, degrees=True)
            p = body_model.kinematics(q).site_xpos[names.index(f"{side}_{site}")]
            assert p[0] > 0.1  # forward is +x
    q = body_model.qpos_from_named(
        {"left_hip_abduct": 20.0, "right_hip_abduct": 20.0}, degrees=True
    )
    d = body_model.kinematics(q)
    left, right = (d.site_xpos[names.index(f"{s}_knee")] for s in ("left", "right"))
    np.testing.assert_allclose(left * [1, -1, 1], right, atol=1e-9)  # mirror images
    assert left[1] > 0.09  # abduction moves away from the midline


def test_joint_ranges_are_set(body_model):
    m = body_model.model
    for j, name in enumerate(body_model.joint_names):
        key = name.split("_", 1)[1] if name.startswith(("left_", "right_")) else name
        if key in JOINT_RANGES:
            assert m.jnt_limited[j]
            np.testing.assert_allclose(m.jnt_range[j], JOINT_RANGES[key], atol=1e-3)


def test_body_size_overrides_and_scaling():
    s = BodySize.from_height(1.80, thigh_length=0.50)
    assert s.thigh_length == 0.50
    assert s.hip_height == pytest.approx(0.50 + s.shin_length + s.ankle_height)
    longer = BodySize.from_height(1.70).scaled(1.05)
    base = BodySize.from_height(1.70)
    assert longer.thigh_length == pytest.approx(1.05 * base.thigh_length)
    assert longer.hip_height > base.hip_height
    BodyModel.from_size(longer)  # compiles


def test_bad_body_dimensions_are_reported():
    with pytest.raises(MjtrackError, match="unknown body dimension 'thigh_lenght'.*thigh_length"):
        BodySize.from_height(1.7, thigh_lenght=0.4)
    with pytest.raises(MjtrackError, match="thigh_length"):
        BodySize.from_height(1.7, thigh_length=-0.1)


def test_mjcf_that_does_not_compile_names_the_file(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><geom type='sphere'/></body></worldbody></mujoco>")
    with pytest.raises(MjtrackError, match="bad.xml: the MJCF does not compile"):
        BodyModel.from_file(bad)
