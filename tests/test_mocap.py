"""Motion capture: BVH and ASF/AMC parsing, retargeting onto the model, a retargeted clip tracked."""

import re

import numpy as np
import pytest
from conftest import SHARED_DATA

from mjtrack.bvh import parse_bvh
from mjtrack.errors import MjtrackError
from mjtrack.mocap import Clip, read_clip
from mjtrack.retarget import match_joints, retarget

# A small CMU-style BVH: a hip, two legs and arms, a neck; 3 frames.
BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT LeftUpLeg
  {
    OFFSET 1 -1 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT LeftLeg
    {
      OFFSET 0 -4 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT LeftFoot
      {
        OFFSET 0 -4 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        JOINT LeftToeBase
        {
          OFFSET 0 -0.5 1.5
          CHANNELS 3 Zrotation Yrotation Xrotation
          End Site
          {
            OFFSET 0 0 0.5
          }
        }
      }
    }
  }
  JOINT RightUpLeg
  {
    OFFSET -1 -1 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT RightLeg
    {
      OFFSET 0 -4 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT RightFoot
      {
        OFFSET 0 -4 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        JOINT RightToeBase
        {
          OFFSET 0 -0.5 1.5
          CHANNELS 3 Zrotation Yrotation Xrotation
          End Site
          {
            OFFSET 0 0 0.5
          }
        }
      }
    }
  }
  JOINT Neck
  {
    OFFSET 0 5.5 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT LeftArm
    {
      OFFSET 1.8 -0.5 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT LeftForeArm
      {
        OFFSET 0 -3 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        JOINT LeftHand
        {
          OFFSET 0 -2.5 0
          CHANNELS 3 Zrotation Yrotation Xrotation
          End Site
          {
            OFFSET 0 -1 0
          }
        }
      }
    }
    JOINT RightArm
    {
      OFFSET -1.8 -0.5 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT RightForeArm
      {
        OFFSET 0 -3 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        JOINT RightHand
        {
          OFFSET 0 -2.5 0
          CHANNELS 3 Zrotation Yrotation Xrotation
          End Site
          {
            OFFSET 0 -1 0
          }
        }
      }
    }
  }
}
MOTION
Frames: {n}
Frame Time: 0.0333333
{rows}
"""

JOINTS = ["LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
          "RightToeBase", "Neck", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm",
          "RightHand"]  # fmt: skip
NCH = 6 + 3 * len(JOINTS)


def bvh_text(frames, template=BVH):
    rows = "\n".join(" ".join(f"{v:.6f}" for v in f) for f in frames)
    return template.replace("{n}", str(len(frames))).replace("{rows}", rows)


def frame(**angles):
    """A frame with the root at height 9 and the named (joint, channel) angles in degrees."""
    v = np.zeros(NCH)
    v[1] = 9.0
    for key, deg in angles.items():
        joint, ch = key.split("__")
        v[6 + 3 * JOINTS.index(joint) + "ZYX".index(ch)] = deg
    return v


def test_bvh_parsing_and_errors_name_the_line(tmp_path):
    b = parse_bvh(bvh_text([frame(), frame()]))
    assert len(b.joints) == 16 and b.motion.shape == (2, NCH)
    assert b.joints[b.names.index("LeftLeg")].parent == b.names.index("LeftUpLeg")
    bad = bvh_text([frame()]).replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation", 1)
    with pytest.raises(MjtrackError, match=r"<bvh>:9: unknown channel 'Wrotation'"):
        parse_bvh(bad)
    short = bvh_text([frame(), frame()]).rsplit("\n", 2)[0]
    with pytest.raises(MjtrackError, match="1 frames, the header says 2"):
        parse_bvh(short)
    (tmp_path / "x.bvh").write_text("HIERARCHY\nROOT a\n{\n OFFSET 0 0\n")
    with pytest.raises(MjtrackError, match="x.bvh"):
        read_clip(tmp_path / "x.bvh")


def clip_of(frames, tmp_path):
    p = tmp_path / "c.bvh"
    p.write_text(bvh_text(frames))
    return read_clip(p)


def test_a_known_source_rotation_gives_the_same_model_angle(body_model, tmp_path):
    """Bending the source's knee by 40 degrees (about its left-right axis) bends the model's by 40."""
    frames = [
        frame(LeftLeg__X=40.0, RightLeg__X=20.0, LeftUpLeg__X=-30.0, LeftForeArm__X=-50.0)
    ] * 4
    r = retarget(body_model, clip_of(frames, tmp_path), fps=30)
    q = r.qpos[-1]
    names = body_model.joint_names
    assert np.degrees(q[names.index("left_knee")]) == pytest.approx(40.0, abs=1.0)
    assert np.degrees(q[names.index("right_knee")]) == pytest.approx(20.0, abs=1.0)
    assert np.degrees(q[names.index("left_hip_flex")]) == pytest.approx(30.0, abs=1.5)
    assert np.degrees(q[names.index("left_elbow")]) == pytest.approx(50.0, abs=1.5)
    assert r.unused == ()


def test_source_and_model_agree_on_limb_directions(body_model, tmp_path):
    rng = np.random.default_rng(0)
    frames = [frame(LeftUpLeg__X=a, LeftLeg__X=b, RightUpLeg__Z=c, LeftArm__Z=d, RightArm__X=e)
              for a, b, c, d, e in rng.uniform([-40, 0, -15, 10, -60], [30, 80, 15, 60, 20], (6, 5))]  # fmt: skip
    clip = clip_of(frames, tmp_path)
    r = retarget(body_model, clip, fps=30)
    from mjtrack.retarget import _model_points, _source_series

    src = _source_series(clip, match_joints(clip)[0], 30)
    pts = _model_points(body_model)
    for t in range(len(r.qpos)):
        d = body_model.kinematics(r.qpos[t])

        def P(name, d=d):
            b, local = pts[name]
            return d.xpos[b] + d.xmat[b].reshape(3, 3) @ local

        for a, b in [("left_hip", "left_knee"), ("left_knee", "left_ankle"), ("right_hip", "right_knee"),
                     ("left_shoulder", "left_elbow"), ("right_shoulder", "right_elbow")]:  # fmt: skip
            u = P(b) - P(a)
            v = src[b][t] - src[a][t]
            # The clip is turned to face +x; compare angles between limb and vertical.
            angle_model = np.degrees(np.arccos(-u[2] / np.linalg.norm(u)))
            angle_src = np.degrees(np.arccos(-v[2] / np.linalg.norm(v)))
            assert angle_model == pytest.approx(angle_src, abs=2.0), (t, a, b)


def _with_offsets(bvh: str, offsets: dict) -> str:
    """The BVH text with the OFFSET of each named joint replaced."""
    for joint, offset in offsets.items():
        bvh, n = re.subn(rf"(JOINT {joint}\n\s*{{\n\s*OFFSET )[^\n]*", rf"\g<1>{offset}", bvh)
        assert n == 1, joint
    return bvh


def _lowest_sole(model, qpos):
    soles = [model.site_names.index(f"{s}_{p}") for s in ("left", "right") for p in ("heel", "toe")]
    return np.array([model.kinematics(q).site_xpos[soles, 2].min() for q in qpos])


def test_feet_stay_on_the_floor_in_a_squat_and_leave_it_in_a_jump(body_model, tmp_path):
    """The source's shins are twice its thighs (the model's are alike): in a squat the model's
    feet would float if its root just followed the source's pelvis; they are kept on the floor
    while the source's are, and in a jump the body rises as high as the source's."""
    thigh, shin = 2.67, 5.33
    bvh = _with_offsets(BVH, {f"{s}{j}": f"0 -{v} 0" for s in ("Left", "Right")
                              for j, v in (("Leg", thigh), ("Foot", shin))})  # fmt: skip
    squat, jump = [], []
    for a in np.radians(np.linspace(0, 50, 12)):  # thigh forward by a, shin back by a
        f = frame(**{f"{s}{j}__X": np.degrees(v) for s in ("Left", "Right")
                     for j, v in (("UpLeg", -a), ("Leg", 2 * a), ("Foot", -a))})  # fmt: skip
        # The source's ankles stay where they are (the hips go down and back).
        f[1] = 9.0 - (thigh + shin) * (1 - np.cos(a))
        f[2] = (shin - thigh) * np.sin(a)
        squat.append(f)
    for h in np.concatenate([np.zeros(5), np.sin(np.linspace(0, np.pi, 9)) * 2.0, np.zeros(5)]):
        f = frame()
        f[1] = 9.0 + h
        jump.append(f)
    for name, frames in (("squat", squat), ("jump", jump)):
        (tmp_path / f"{name}.bvh").write_text(bvh_text(frames, bvh))
    r = retarget(body_model, read_clip(tmp_path / "squat.bvh"), fps=30)
    knee = np.degrees(r.qpos[:, body_model.joint_names.index("left_knee")])
    assert knee.max() > 80  # it squats
    assert np.abs(_lowest_sole(body_model, r.qpos)).max() < 0.002
    r = retarget(body_model, read_clip(tmp_path / "jump.bvh"), fps=30)
    low = _lowest_sole(body_model, r.qpos)
    t = np.arange(len(r.qpos)) / 30
    src_t = np.arange(len(jump)) / 30
    src_h = np.interp(t, src_t, [f[1] - 9.0 for f in jump]) * r.scale
    assert np.abs(low - src_h).max() < 0.01  # on the floor, then as high as the source


def test_unknown_joints_are_listed_not_guessed(tmp_path):
    text = bvh_text([frame()]).replace("LeftForeArm", "LeftElbowThing")
    (tmp_path / "u.bvh").write_text(text)
    with pytest.raises(
        MjtrackError, match=r"cannot match left_elbow \(tried LeftForeArm.*the clip's joints are"
    ):
        match_joints(read_clip(tmp_path / "u.bvh"))


def test_asf_amc_parsing(tmp_path):
    asf = tmp_path / "a.asf"
    asf.write_text(""":version 1.10
:name t
:units
  length 1
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name lfemur
     direction 0 -1 0
     length 4
     axis 0 0 0 XYZ
    dof rx ry rz
  end
  begin
     id 2
     name ltibia
     direction 0 -1 0
     length 4
     axis 0 0 0 XYZ
    dof rx
  end
:hierarchy
  begin
    root lfemur
    lfemur ltibia
  end
""")
    amc = tmp_path / "a.amc"
    amc.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 9 0 0 0 0\nlfemur 0 0 0\nltibia 90\n"
                   "2\nroot 0 9 1 0 0 0\nlfemur 0 0 0\nltibia 0\n")  # fmt: skip
    clip = read_clip(amc, asf)
    assert clip.names == ("root", "lfemur", "ltibia") and len(clip) == 2
    np.testing.assert_allclose(clip.joint("ltibia")[0], [0, 5, 0], atol=1e-9)  # the knee
    # Knee bent 90 degrees about x: the shin's end points along the rotated -y, i.e. -z... +z.
    end = clip.ends["ltibia"][0]
    np.testing.assert_allclose(np.abs(end - [0, 5, 0]), [0, 0, 4], atol=1e-9)
    (tmp_path / "b.amc").write_text("1\nroot 0 0 0 0 0 0\nlknee 3\n")
    with pytest.raises(MjtrackError, match=r"b.amc:3: bone 'lknee' is not in a.asf"):
        read_clip(tmp_path / "b.amc", asf)
    with pytest.raises(MjtrackError, match="needs its skeleton"):
        read_clip(amc)


SHARED = [("cmu_02_01_walk.bvh", None), ("cmu_09_01_run.bvh", None), ("cmu_16_01_jump.bvh", None),
          ("HDM_bd_squat1Reps_001_120.amc", "HDM_bd.asf")]  # fmt: skip


@pytest.mark.parametrize("clip_name, skeleton", SHARED, ids=[c for c, _ in SHARED])
def test_shared_clips_read_and_retarget(body_model, clip_name, skeleton):
    path = SHARED_DATA / "mocap" / clip_name
    if not path.exists():
        pytest.skip(f"{path} is absent (the shared data is beside the checkout on CI machines)")
    clip = read_clip(path, SHARED_DATA / "mocap" / skeleton if skeleton else None)
    assert isinstance(clip, Clip) and len(clip) > 30
    r = retarget(body_model, clip, fps=30)
    assert np.isfinite(r.qpos).all()
    assert body_model.out_of_range(r.qpos[0]) == []
    knee = np.degrees(r.qpos[:, body_model.joint_names.index("left_knee")])
    assert knee.max() - knee.min() > 20  # the legs move
    # Feet on the floor while standing (a quarter of the frames at least, in the run too),
    # never far into it.
    low = _lowest_sole(body_model, r.qpos)
    assert np.percentile(np.abs(low), 25) < 0.002 and low.min() > -0.02


def test_a_retargeted_clip_tracks_within_bounds(tmp_path):
    from mjtrack.evaluate import evaluate
    from mjtrack.synth import synthesise

    frames = [frame(LeftLeg__X=40 * s, RightLeg__X=40 * (1 - s), LeftUpLeg__X=-25 * s,
                    RightUpLeg__X=-25 * (1 - s), LeftForeArm__X=-30 * s)
              for s in (0.5 + 0.5 * np.sin(np.linspace(0, 3 * np.pi, 40)))]  # fmt: skip
    (tmp_path / "c.bvh").write_text(bvh_text(frames))
    seq = synthesise(tmp_path / "seq", mocap=tmp_path / "c.bvh", frames=0)
    from mjtrack.result import load_npz, model_of
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence

    s = Sequence(seq)
    assert s.track_settings["params"] == "full"
    res = run_sequence(s, params="side")
    ev = evaluate(model_of(res.arrays), res.arrays, load_npz(s.truth_path(), "truth"))
    assert ev.frames == 40
    assert ev.joint_rmse < 4.0, ev.summary()
    assert ev.mpjpe < 40.0, ev.summary()


def _squat_frames(thigh, shin, n=40, depth=60.0):
    """A squat down and up again (the ankles stay put, the hips go down and back)."""
    out = []
    for a in np.radians(depth * np.sin(np.linspace(0, np.pi, n)) ** 2):
        f = frame(**{f"{s}{j}__X": np.degrees(v) for s in ("Left", "Right")
                     for j, v in (("UpLeg", -a), ("Leg", 2 * a), ("Foot", -a))})  # fmt: skip
        f[1] = 9.0 - (thigh + shin) * (1 - np.cos(a))
        f[2] = (shin - thigh) * np.sin(a)
        out.append(f)
    return out


def test_the_floor_holds_a_squatters_feet(body_model, tmp_path):
    """A side view sees a squatter's height and depth poorly: tracked without the floor and
    contact priors, the feet sink into the floor; with either (both are on by default), they
    stay on it."""
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence
    from mjtrack.synth import synthesise

    thigh = shin = 4.0
    bvh = _with_offsets(BVH, {f"{s}{j}": f"0 -{v} 0" for s in ("Left", "Right")
                              for j, v in (("Leg", thigh), ("Foot", shin))})  # fmt: skip
    (tmp_path / "squat.bvh").write_text(bvh_text(_squat_frames(thigh, shin), bvh))
    seq = Sequence(
        synthesise(tmp_path / "seq", mocap=tmp_path / "squat.bvh", frames=0), track={"fit_limbs": 0}
    )
    low = {}
    for floor, contact in ((0.0, 0.0), (2.0, 0.0), (0.0, 0.5)):
        res = run_sequence(seq, params="full", options={"floor": floor, "contact": contact})
        low[floor, contact] = _lowest_sole(body_model, res.arrays["qpos"]).min()
    # m: -15, -8 and -4 mm (below -30 mm without the floor under the earlier defaults,
    # sigma_rot 0.05 and ankle_sigma 0.6)
    none, floor, contact = low[0.0, 0.0], low[2.0, 0.0], low[0.0, 0.5]
    assert none < -0.012 and floor > -0.012 and floor > none + 0.005, low
    assert contact > -0.012 and contact > none + 0.005, low


def test_the_first_frames_search_leaves_a_hidden_forearm_alone(tmp_path):
    """With no prediction (the first frame) the distal links' velocities are searched on a
    grid, judged by the image; for the CMU walk's far forearm, hidden behind the body, the
    image's noise chose, and swung it from 18 degrees to its limit at 0."""
    path = SHARED_DATA / "mocap" / "cmu_02_01_walk.bvh"
    if not path.exists():
        pytest.skip(f"shared data not found: {path}")
    from mjtrack.result import load_npz
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence
    from mjtrack.synth import synthesise

    s = Sequence(synthesise(tmp_path / "seq", mocap=path, frames=4))
    res = run_sequence(s, params="full")
    truth = load_npz(s.truth_path(), "truth")
    i = s.model.joint_names.index("left_elbow")
    err = np.degrees(np.abs(res.arrays["qpos"][:, i] - truth["qpos"][:4, i]))
    assert err.max() < 5.0, err


def test_a_board_moving_behind_a_jumper_does_not_drag_the_model(tmp_path):
    """The bench's cluttered CMU jump (a textured board swinging behind the person, a fixed
    camera), tracked from its truth at frame 200: the board's edge crosses the person's back
    from frame 236, and the rows near the outline saw it move. Without leaving them out
    (TrackOptions.moving_background) the arms swung up and the root went 1.3 m astray by frame
    276; with it, the root stays within 11 mm."""
    path = SHARED_DATA / "mocap" / "cmu_16_01_jump.bvh"
    if not path.exists():
        pytest.skip(f"shared data not found: {path}")
    from mjtrack.result import load_npz
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence
    from mjtrack.synth import synthesise

    s = Sequence(
        synthesise(tmp_path / "seq", mocap=path, frames=290, clutter=True), track={"fit_limbs": 0}
    )
    frames = list(range(200, 290))
    res = run_sequence(s, params="full", start=200, frames=frames, warn=lambda m: None)
    truth = load_npz(s.truth_path(), "truth")
    root = np.linalg.norm(res.arrays["qpos"][:, :3] - truth["qpos"][frames, :3], axis=1)
    assert root.max() < 0.05, root.max()
