"""End to end: short synthetic sequences tracked against their ground truth, within bounds."""

import numpy as np
import pytest

from mjtrack.evaluate import evaluate
from mjtrack.result import load_npz, model_of
from mjtrack.run import run_sequence
from mjtrack.sequence import Sequence


def track(seq_dir, **kw):
    seq = Sequence(seq_dir)
    res = run_sequence(seq, **kw)
    # (the body tracked: the settings' with its limb lengths fitted, see [track] fit_limbs)
    return seq, res, evaluate(model_of(res.arrays), res.arrays, load_npz(seq.truth_path(), "truth"))


@pytest.mark.parametrize("motion", ["walk", "stairs", "chair", "corner"])
def test_paper_profiles_track_their_motion(synth_seq, motion):
    seq, res, ev = track(synth_seq(motion, frames=30))
    assert (
        res.params.name == seq.track_settings["params"] == (motion if motion != "walk" else "walk")
    )
    assert ev.frames == 30
    assert ev.joint_rmse < 2.0, ev.summary()
    assert ev.root_error < 20.0, ev.summary()
    assert ev.mpjpe < 20.0, ev.summary()
    assert not ev.past_bound
    assert (res.arrays["status"] == "ok").all()


def test_the_corner_profile_follows_the_whole_turn(synth_seq):
    """The 90 degree turn (frames 24-60), which the start frame's anchors used to hold back and
    the start heading's steps made slip sideways: both cost a lateral offset that the paper's
    seven parameters cannot undo (root error 19 mm, 82 at worst)."""
    _, res, ev = track(synth_seq("corner", frames=60))
    assert ev.joint_rmse < 2.0, ev.summary()
    assert ev.root_error < 14.0 and ev.root_error_max < 40.0, ev.summary()  # 8 and 27 mm
    assert not ev.past_bound


@pytest.mark.parametrize(("yaw", "turned"), [(10.0, False), (30.0, True), (-350.0, False)])
def test_trunk_anchors_are_judged_by_foreshortening_only_after_a_turn(body_model, yaw, turned):
    import mujoco

    from mjtrack.params import resolve
    from mjtrack.tracker import Tracker

    tracker = Tracker(body_model, resolve(body_model, "corner"), fps=30.0)
    tracker._history.append(body_model.qpos_from_named({}))
    q = body_model.qpos_from_named({"root_yaw": yaw}, degrees=True)
    assert tracker._turned(body_model.kinematics(q, mujoco.MjData(body_model.model))) == turned


def test_side_profile_tracks_walking(synth_seq):
    _, res, ev = track(synth_seq("walk", frames=30), params="side")
    assert len(res.params) == 18
    assert ev.joint_rmse < 3.0, ev.summary()
    assert ev.mpjpe < 25.0, ev.summary()


def test_backward_and_both_directions_join_into_one_series(synth_seq):
    seq_dir = synth_seq("walk", frames=30)
    truth = load_npz(seq_dir / "truth.npz", "truth")
    from mjtrack.settings import tomllib

    # Start in the middle (the start pose from the truth): track back to 0 and on to the end.
    seq = Sequence(seq_dir)
    notes = []
    res = run_sequence(seq, start=15, direction="both", warn=notes.append)
    assert any("taken from truth.npz" in n for n in notes)
    a = res.arrays
    np.testing.assert_array_equal(a["frames"], np.arange(30))
    np.testing.assert_array_equal(a["qpos"][15], truth["qpos"][15])
    ev = evaluate(model_of(a), a, truth)
    assert ev.joint_rmse < 2.0, ev.summary()
    assert a["status"][15] == "ok" and a["iterations"][15] == 0  # the start frame
    # Velocities are in forward time on both halves: q[t+1] - q[t] = qvel[t] / fps.
    dq = np.diff(a["qpos"], axis=0)
    np.testing.assert_allclose(dq, a["qvel"][:-1] / a["fps"], atol=1e-9)
    assert tomllib.loads(str(a["settings"]))["track"]["direction"] == "both"


def test_backward_tracking_alone(synth_seq):
    seq = Sequence(synth_seq("walk", frames=30))
    res = run_sequence(seq, start=29, direction="backward")
    ev = evaluate(model_of(res.arrays), res.arrays, load_npz(seq.truth_path(), "truth"))
    assert ev.frames == 30 and ev.joint_rmse < 2.0, ev.summary()


def test_tracking_is_deterministic(synth_seq):
    seq_dir = synth_seq("walk", frames=8)
    a = run_sequence(Sequence(seq_dir)).arrays
    b = run_sequence(Sequence(seq_dir)).arrays
    np.testing.assert_array_equal(a["qpos"], b["qpos"])


def test_full_profile_tracks_both_sides(synth_seq):
    """All 27 parameters; the far limbs hide behind the body and come back."""
    _, res, ev = track(synth_seq("walk", frames=90), params="full")
    assert len(res.params) == 27
    assert ev.joint_rmse < 5.0, ev.summary()
    assert ev.root_error < 45.0, ev.summary()
    assert ev.mpjpe < 55.0, ev.summary()


def test_mpjpe_is_not_given_where_the_parameters_explain_no_keypoint(synth_seq):
    _, _, ev = track(synth_seq("walk", frames=5), params="root_z")
    assert ev.keypoints == ()
    assert "MPJPE                - (" in ev.summary() and "nan" not in ev.summary()


def test_a_walk_is_tracked_again_once_its_gait_period_shows(synth_seq, monkeypatch):
    """Before the period shows, the hidden far leg has only the anti-phase mirror of the hip;
    the second pass gives every far joint the near side's value half a period apart."""
    from mjtrack.tracker import Tracker

    seq = Sequence(synth_seq("walk", frames=90), track={"fit_limbs": 0})
    truth = load_npz(seq.truth_path(), "truth")
    m = seq.model
    far = [m.model.jnt_qposadr[m.joint_id(n)] for n in m.joint_names if n.startswith("left_")]
    steps = []
    step = Tracker.step
    monkeypatch.setattr(
        Tracker, "step", lambda self, *a, **k: steps.append(1) or step(self, *a, **k)
    )
    error, progress = {}, []
    for rewind in (False, True):
        steps.clear()
        progress.clear()
        a = run_sequence(seq, params="full", options={"rewind": rewind},
                         on_progress=lambda *p: progress.append(p)).arrays  # fmt: skip
        assert progress[-1] == (len(steps), len(steps))  # the progress counts both passes
        # The far joints' RMS error over the first 30 frames, rad.
        error[rewind] = np.sqrt(np.mean((a["qpos"][:30, far] - truth["qpos"][:30, far]) ** 2))
        np.testing.assert_array_equal(a["frames"], np.arange(90))
        if rewind:  # frames 1 to F twice: F about 1.2 gait periods (the walk's is 1.1 s)
            assert 35 <= len(steps) - 89 <= 60, len(steps)
        else:
            assert len(steps) == 89
    assert error[True] < 0.8 * error[False], error


def test_eval_splits_the_keypoint_error_into_image_plane_and_depth(body_model):
    # A result off the truth by 30 mm across the camera's view and 50 mm along it, every
    # frame: MPJPE sqrt(30^2 + 50^2), of which 30 in the image plane and 50 in depth.
    names = list(body_model.joint_names)
    adr = {n: body_model.model.jnt_qposadr[body_model.joint_id(n)] for n in names}
    qt = np.stack([body_model.qpos_from_named({"root_z": 0.9, "right_knee": 0.1 * f,
                                               "left_elbow": 0.05 * f}) for f in range(5)])  # fmt: skip
    truth = {"joint_names": np.array(names), "frames": np.arange(5), "qpos": qt,
             "keypoints": np.stack([body_model.keypoints(q) for q in qt])}  # fmt: skip
    q = qt.copy()
    q[:, adr["root_x"]] += 0.03
    q[:, adr["root_y"]] += 0.05
    # The camera looks along +y (rows: right, down, forward).
    rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    result = {"joint_names": np.array(names), "frames": np.arange(5), "qpos": q,
              "param_names": np.array(names), "camera_rot": np.repeat(rot[None], 5, axis=0)}  # fmt: skip
    ev = evaluate(body_model, result, truth)
    assert ev.mpjpe == pytest.approx(np.hypot(30, 50))
    assert ev.mpjpe_image == pytest.approx(30) and ev.mpjpe_depth == pytest.approx(50)
    assert set(ev.per_keypoint) == set(ev.keypoints)
    assert all(v == pytest.approx(np.hypot(30, 50)) for v in ev.per_keypoint.values())
    assert "image plane 30.0, depth 50.0" in ev.summary()
    # A result without a camera has no split.
    del result["camera_rot"]
    ev = evaluate(body_model, result, truth)
    assert np.isnan(ev.mpjpe_depth) and "depth" not in ev.summary()


def test_eval_counts_a_keypoint_that_its_own_joint_only_turns(body_model):
    # The ankle site sits on the ankle's axis: the foot turns about it, it stays. With the
    # hip and the knee estimated and the ankle moving untracked, the ankle keypoint counts
    # (its error is the knee's).
    names = list(body_model.joint_names)
    qt = np.stack([body_model.qpos_from_named({"root_z": 0.9, "right_knee": 0.1 * f,
                                               "right_ankle": 0.05 * f}) for f in range(5)])  # fmt: skip
    truth = {"joint_names": np.array(names), "frames": np.arange(5), "qpos": qt,
             "keypoints": np.stack([body_model.keypoints(q) for q in qt])}  # fmt: skip
    q = qt.copy()
    q[:, body_model.model.jnt_qposadr[body_model.joint_id("right_knee")]] += 0.1
    result = {"joint_names": np.array(names), "frames": np.arange(5), "qpos": q,
              "param_names": np.array(["root_z", "right_hip_flex", "right_knee"])}  # fmt: skip
    ev = evaluate(body_model, result, truth)
    assert "right_ankle" in ev.keypoints and "right_knee" in ev.keypoints
    assert ev.per_keypoint["right_ankle"] > 10 and ev.per_keypoint["right_knee"] < 1e-6
