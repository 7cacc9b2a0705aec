"""Reliability: honest status, nothing lost on a crash or Ctrl-C, bad input as one-line errors."""

import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mjtrack.cli import main
from mjtrack.result import load_npz
from mjtrack.run import run_sequence
from mjtrack.sequence import Sequence


def cli(capsys, *argv):
    try:
        status = main([str(a) for a in argv])
    except SystemExit as exc:
        status = exc.code
    out, err = capsys.readouterr()
    return status, out, err


# --------------------------------------------------------------------------- honest status
def test_person_swapped_for_background_is_lost_within_a_few_frames(synth_seq):
    seq = Sequence(synth_seq("walk", frames=36, vanish=18), track={"fit_limbs": 0})
    status = run_sequence(seq).arrays["status"]
    assert (status[:18] == "ok").all()
    lost = np.flatnonzero(status == "lost")
    assert len(lost) and lost[0] <= 18 + 4
    assert (status[lost[0] :] == "lost").all()  # from that frame on


def test_clean_sequence_is_ok_throughout(synth_seq):
    status = run_sequence(Sequence(synth_seq("walk", frames=36))).arrays["status"]
    assert (status == "ok").all()


def test_on_lost_stop_ends_the_result_and_says_so(synth_seq, tmp_path, capsys):
    seq = synth_seq("walk", frames=36, vanish=18)
    out = tmp_path / "r.npz"
    status, stdout, _ = cli(
        capsys, "run", seq, "-o", out, "--on-lost", "stop", "-q", "--set", "fit_limbs=0"
    )
    assert status == 0
    r = load_npz(out, "result")
    assert bool(r["partial"]) and r["status"][-1] == "lost" and len(r["frames"]) < 36
    assert "tracking lost from frame" in stdout and "stopped" in stdout


def test_set_overrides_a_track_setting_and_refuses_unknown_keys(synth_seq, tmp_path, capsys):
    seq = synth_seq("walk", frames=8)
    out = tmp_path / "r.npz"
    status, _, err = cli(capsys, "run", seq, "-o", out, "--set", "silhoutte=1", "-q")
    assert status == 2 and not out.exists()
    assert err.count("\n") == 1 and "--set silhoutte=1" in err and "'silhouette'" in err
    status, _, err = cli(capsys, "run", seq, "-o", out, "--set", "samples=-3", "-q")
    assert status == 2 and "[track] samples" in err
    status, _, _ = cli(capsys, "run", seq, "-o", out, "--set", "samples=300", "-q")
    assert status == 0
    assert "samples = 300" in str(load_npz(out, "result")["settings"])
    assert int(load_npz(out, "result")["iterations"].max()) > 0


# --------------------------------------------------------------------------- nothing is lost
def _restore_sigint():
    # A runner started in the background (``cmd &`` in a script) ignores SIGINT, and its
    # children inherit that; Python then installs no KeyboardInterrupt handler.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _mjtrack(*argv):
    return subprocess.Popen([sys.executable, "-m", "mjtrack.cli", *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_restore_sigint)  # fmt: skip


def _wait_for(path, proc, timeout=60):
    t0 = time.time()
    while not path.exists():
        assert proc.poll() is None, "the run ended before the checkpoint appeared"
        assert time.time() - t0 < timeout
        time.sleep(0.02)


def test_resume_after_sigkill_equals_an_uninterrupted_run(synth_seq, tmp_path):
    seq = synth_seq("walk", frames=60)
    whole = tmp_path / "whole.npz"
    assert main(["run", str(seq), "-o", str(whole), "-q"]) == 0
    out = tmp_path / "killed.npz"
    checkpoint = tmp_path / "killed.checkpoint.npz"
    proc = _mjtrack("run", seq, "-o", out, "--checkpoint-every", "10", "-q")
    _wait_for(checkpoint, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert not out.exists()
    assert main(["run", str(seq), "-o", str(out), "--resume", "-q"]) == 0
    a, b = load_npz(whole, "result"), load_npz(out, "result")
    np.testing.assert_array_equal(a["qpos"], b["qpos"])  # bit-identical
    np.testing.assert_array_equal(a["status"], b["status"])
    assert not checkpoint.exists()


def test_ctrl_c_leaves_a_valid_partial_result(synth_seq, tmp_path):
    seq = synth_seq("walk", frames=60)
    out = tmp_path / "r.npz"
    proc = _mjtrack("run", seq, "-o", out, "--checkpoint-every", "5", "-q")
    _wait_for(tmp_path / "r.checkpoint.npz", proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert b"partial result" in err and b"--resume" in err and b"Traceback" not in err
    r = load_npz(out, "result")
    assert bool(r["partial"]) and 5 <= len(r["frames"]) < 60


def test_resume_refuses_other_settings(synth_seq, tmp_path, capsys):
    seq = tmp_path / "seq"
    shutil.copytree(synth_seq("walk", frames=8), seq)
    out = tmp_path / "r.npz"
    np.savez(tmp_path / "r.checkpoint.npz", checkpoint=np.int64(1), fingerprint=np.str_("other"))
    status, _, err = cli(capsys, "run", seq, "-o", out, "--resume", "-q")
    assert status == 2 and "made with other settings" in err
    status, _, err = cli(capsys, "run", seq, "-o", tmp_path / "x.npz", "--resume", "-q")
    assert status == 2 and "no checkpoint" in err


# --------------------------------------------------------------------------- bad input
def _seq_copy(synth_seq, tmp_path):
    seq = tmp_path / "seq"
    shutil.copytree(synth_seq("walk", frames=6, size=(160, 120)), seq)
    return seq


def _edit(path, old, new):
    path.write_text(path.read_text().replace(old, new, 1))


BAD_INPUTS = {
    "empty folder": (lambda s: [shutil.rmtree(s), s.mkdir()], "no settings file"),
    "no frames": (lambda s: [shutil.rmtree(s / "frames"), (s / "frames").mkdir()], "no frames"),
    "not an image": (
        lambda s: (s / "frames" / "000003.png").write_bytes(b"hello"),
        "000003.png: cannot read",
    ),
    "truncated": (
        lambda s: (s / "frames" / "000002.png").write_bytes(
            (s / "frames" / "000002.png").read_bytes()[:200]
        ),
        "000002.png",
    ),
    "other size": (
        lambda s: __import__("cv2").imwrite(
            str(s / "frames" / "000004.png"), np.zeros((60, 80, 3), np.uint8)
        ),
        "000004.png: frame is 80x60",
    ),
    "toml syntax": (
        lambda s: _edit(s / "sequence.toml", "fps = 30.0", "fps = = 30"),
        "line 6, column",
    ),
    "unknown key": (lambda s: _edit(s / "sequence.toml", "fovy =", "fov ="), "did you mean 'fovy'"),
    "wrong type": (
        lambda s: _edit(s / "sequence.toml", "width = 160", 'width = "160"'),
        "[camera] width: expected an integer",
    ),
    "fov range": (
        lambda s: _edit(s / "sequence.toml", "fovy = 45.0", "fovy = 0.1"),
        "fovy: expected a number in [1, 170]",
    ),
    "negative size": (
        lambda s: _edit(s / "sequence.toml", "height = 120", "height = -120"),
        "height: expected an integer in [8",
    ),
    "start past end": (
        lambda s: _edit(s / "sequence.toml", "start = 0", "start = 60"),
        "start = 60 is not a frame",
    ),
    "unknown joint": (
        lambda s: _edit(s / "sequence.toml", "right_knee =", "rigth_knee ="),
        "did you mean 'right_knee'",
    ),
    "unknown profile": (
        lambda s: _edit(s / "sequence.toml", 'params = "walk"', 'params = "wlk"'),
        "did you mean 'walk'",
    ),
    "pose range": (
        lambda s: _edit(s / "sequence.toml", "right_knee = ", "right_knee = 170 #"),
        "right_knee = 170 degrees is outside its range",
    ),
    "bad mjcf": (
        lambda s: [
            (s / "b.xml").write_text("<mujoco><worldbody><bodyy/></worldbody></mujoco>"),
            _edit(s / "sequence.toml", 'model = "bundled"\nheight = 1.7', 'model = "b.xml"'),
        ],
        "b.xml: the MJCF does not compile",
    ),
    "camera track": (
        lambda s: (s / "camera_track.csv").write_text("frame,x\n0,1\n"),
        "camera_track.csv: the first line must be",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_one_line_and_status_2(case, synth_seq, tmp_path, capsys):
    seq = _seq_copy(synth_seq, tmp_path)
    spoil, message = BAD_INPUTS[case]
    spoil(seq)
    status, _, err = cli(capsys, "run", seq, "-o", tmp_path / "r.npz", "-q")
    assert status == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    assert message in err, err
    assert not (tmp_path / "r.npz").exists()


@pytest.mark.parametrize("mode", ["grey", "rgba", "16bit"])
def test_grey_rgba_and_16_bit_frames_just_work(mode, synth_seq, tmp_path):
    import cv2

    seq = _seq_copy(synth_seq, tmp_path)
    for p in sorted((seq / "frames").iterdir()):
        img = cv2.imread(str(p))
        if mode == "grey":
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        elif mode == "rgba":
            img = cv2.cvtColor(img, cv2.COLOR_BGR2BGRA)
        else:
            img = img.astype(np.uint16) * 257
        cv2.imwrite(str(p), img)
    res = run_sequence(Sequence(seq))
    assert len(res.arrays["frames"]) == 6 and np.isfinite(res.arrays["qpos"]).all()


def test_result_and_truth_files_are_checked(synth_seq, tmp_path, capsys):
    from mjtrack.errors import MjtrackError

    seq = synth_seq("walk", frames=6, size=(160, 120))
    good = load_npz(seq / "truth.npz", "truth")
    cases = {
        "missing": ({k: v for k, v in good.items() if k != "qpos"}, "missing qpos"),
        "newer": ({**good, "schema": np.int64(99)}, "schema version 99 is newer"),
        "nan": ({**good, "qpos": good["qpos"] * np.nan}, "qpos holds non-finite values"),
    }
    for name, (arrays, message) in cases.items():
        path = tmp_path / f"{name}.npz"
        np.savez(path, **arrays)
        with pytest.raises(MjtrackError, match=message):
            load_npz(path, "truth")
        status, _, err = cli(capsys, "eval", tmp_path / "none.npz", path)
        assert status == 2 and err.count("\n") == 1
        status, _, err = cli(capsys, "plot", path)  # a truth file where a result belongs
        assert status == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_a_video_that_ends_early(synth_seq, tmp_path, capsys):
    import cv2

    seq = _seq_copy(synth_seq, tmp_path)
    frames = [cv2.imread(str(p)) for p in sorted((seq / "frames").iterdir())]
    writer = cv2.VideoWriter(str(seq / "clip.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 30, (160, 120))
    for f in frames:
        writer.write(f)
    writer.release()
    data = (seq / "clip.avi").read_bytes()
    (seq / "clip.avi").write_bytes(data[: len(data) * 2 // 3])  # cut the tail off
    _edit(seq / "sequence.toml", 'frames = "frames"', 'frames = "clip.avi"')
    shutil.rmtree(seq / "frames")
    status, _, err = cli(capsys, "run", seq, "-o", tmp_path / "r.npz", "-q")
    assert status == 2 and err.count("\n") == 1, err
    assert "clip.avi: the video ends after" in err and "(it claims 6)" in err


# --------------------------------------------------------------------------- fuzz
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_VALUES = st.one_of(
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.booleans(),
    st.lists(st.floats(-10, 10), max_size=4),
)
_KEYS = st.sampled_from(["fps", "width", "height", "fovy", "focal", "position", "look_at",
                         "start", "params", "samples", "levels", "root_z", "right_knee",
                         "frames", "model", "height", "lam", "direction", "nonsense"])  # fmt: skip


def _toml(v):
    from mjtrack.settings import _toml_value

    if isinstance(v, float) and not np.isfinite(v):
        return "nan" if np.isnan(v) else ("inf" if v > 0 else "-inf")
    return _toml_value(v)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(table=st.sampled_from(["sequence", "camera", "body", "track", "pose"]), key=_KEYS,
       value=_VALUES, garbage=st.one_of(st.none(), st.binary(max_size=64)))  # fmt: skip
def test_fuzz_settings_and_frames_work_or_fail_in_one_line(synth_seq, tmp_path_factory, table,
                                                           key, value, garbage):  # fmt: skip
    import contextlib
    import io

    base = synth_seq("walk", frames=3, size=(64, 48))
    seq = tmp_path_factory.mktemp("fuzz") / "seq"
    shutil.copytree(base, seq)
    text = (seq / "sequence.toml").read_text()
    line = f"{key} = {_toml(value)}"
    if f"[{table}]" in text:
        text = text.replace(f"[{table}]", f"[{table}]\n{line}", 1)
    else:
        text += f"\n[{table}]\n{line}\n"
    (seq / "sequence.toml").write_text(text)
    if garbage is not None:
        (seq / "frames" / "000001.png").write_bytes(garbage)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = main(["run", str(seq), "-o", str(seq / "r.npz"), "-q"])
        except SystemExit as exc:
            status = exc.code
    message = err.getvalue()
    assert status in (0, 2), message
    if status == 2:
        assert message.startswith("error: ") and message.count("\n") == 1, message
        assert not (seq / "r.npz").exists()
    else:
        assert np.isfinite(load_npz(seq / "r.npz", "result")["qpos"]).all()


def test_a_joint_resting_at_its_limit_is_not_a_degraded_frame(body_model):
    """Only a step that pushes a joint well past its range degrades the frame."""
    from mjtrack.params import resolve
    from mjtrack.tracker import Tracker

    tracker = Tracker(body_model, resolve(body_model, "full"))
    q = body_model.qpos_from_named({"root_z": 0.9}, degrees=True)
    knee = body_model.model.jnt_qposadr[body_model.joint_id("left_knee")]
    lo = body_model.model.jnt_range[body_model.joint_id("left_knee"), 0]
    for past, status in ((0.01, "ok"), (0.3, "degraded")):
        q[knee] = lo - past
        assert body_model.range_excess(q) == pytest.approx(past)
        pushed = body_model.range_excess(q) > tracker.options.range_slack
        assert tracker._status(1.0, None, 1.0, pushed, q) == status
    # A hidden part's joint pushed past its range is not counted (Tracker.step skips it).
    skip = (
        body_model.model.jnt_bodyid == body_model.model.jnt_bodyid[body_model.joint_id("left_knee")]
    )
    assert body_model.range_excess(q, skip=skip) == 0.0


def test_a_run_resumed_in_its_second_pass_ends_as_an_uninterrupted_one(synth_seq, tmp_path):
    """A walk is tracked again once its gait period shows (TrackOptions.rewind): the
    checkpoint holds the period and the first pass's poses."""
    seq = Sequence(synth_seq("walk", frames=60, size=(160, 120)), track={"fit_limbs": 0})
    whole = run_sequence(seq, params="full")
    logs = []

    def stop_in_the_second_pass(log):
        logs.append(log.frame)
        if logs.count(1) == 2 and log.frame == 12:  # frame 12 of the second pass
            raise KeyboardInterrupt

    checkpoint = tmp_path / "c.npz"
    part = run_sequence(seq, params="full", on_frame=stop_in_the_second_pass,
                        checkpoint=checkpoint, checkpoint_every=4)  # fmt: skip
    assert part.track.partial and checkpoint.exists()
    assert max(logs) > 40 and len(part.track.frames) < 20, "stopped in the first pass"
    resumed = run_sequence(seq, params="full", checkpoint=checkpoint, resume=True)
    np.testing.assert_array_equal(resumed.arrays["qpos"], whole.arrays["qpos"])
    # Frames tracked twice count both passes' time.
    assert np.all(resumed.arrays["ms"][1:10] > 0)


def test_after_a_turn_the_anchor_reference_is_renewed_and_a_resumed_run_keeps_it(
    synth_seq, tmp_path, monkeypatch
):
    """The corner walk turns 90 degrees over frames 60-96 of 150: once its heading holds, that
    frame becomes the anchor's reference (TrackOptions.reanchor), and the checkpoint says so."""
    from mjtrack.tracker import Tracker

    seq = Sequence(synth_seq("corner", frames=150), track={"fit_limbs": 0})
    renewed = []
    set_reference = Tracker.set_reference

    def spy(self, image, q, camera, *, frame=None):
        renewed.append(frame)
        return set_reference(self, image, q, camera, frame=frame)

    monkeypatch.setattr(Tracker, "set_reference", spy)
    whole = run_sequence(seq, params="full")  # (the renewal needs every joint estimated)
    later = [f for f in renewed if f is not None]
    assert len(later) == 1 and 96 <= later[0] < 145, renewed
    renewed.clear()

    def stop(log):
        if log.frame == later[0] + 4:
            raise KeyboardInterrupt

    checkpoint = tmp_path / "c.npz"
    part = run_sequence(seq, params="full", on_frame=stop, checkpoint=checkpoint,
                        checkpoint_every=3)  # fmt: skip
    assert part.track.partial
    resumed = run_sequence(seq, params="full", checkpoint=checkpoint, resume=True)
    np.testing.assert_array_equal(resumed.arrays["qpos"], whole.arrays["qpos"])
    assert renewed[-1] == later[0]  # the resumed run took up the renewed reference
    without = run_sequence(seq, params="full", options={"reanchor": 0.0}).arrays
    assert not np.array_equal(without["qpos"], whole.arrays["qpos"])
    renewed.clear()
    run_sequence(seq)  # the paper's corner profile: the start frame's reference only
    assert renewed == [None]
