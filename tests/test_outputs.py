"""Re-animation and the outputs users expect: animate, overlay videos and sheets, plot, export."""

import math

import numpy as np
import pytest

from mjtrack.cli import main
from mjtrack.errors import MjtrackError
from mjtrack.result import load_npz


@pytest.fixture(scope="module")
def tracked(tmp_path_factory, synth_seq):
    """A tracked 45-frame walk (the paper's six parameters; its gait period of 33 frames shows
    once 1.2 periods are tracked): (sequence folder, result path)."""
    seq = synth_seq("walk", frames=45)
    out = tmp_path_factory.mktemp("tracked") / "result.npz"
    assert main(["run", str(seq), "-o", str(out), "-q"]) == 0
    return seq, out


def test_animation_has_every_frame_at_the_result_rate(tracked, tmp_path, capsys):
    from mjtrack.video import read_video_info

    _, result = tracked
    for name in ("anim.mp4", "anim.gif"):
        out = tmp_path / name
        assert main(["animate", str(result), "-o", str(out), "--size", "160x120", "-q"]) == 0
        n, fps, size = read_video_info(out)
        assert n == 45 and size == (160, 120)
        if name.endswith(".mp4"):
            assert fps == pytest.approx(30.0, rel=1e-3)  # 45 frames last 1.50 s
        else:  # GIF stores each frame's time in hundredths of a second: 0.03 s
            assert 1 / fps == pytest.approx(0.03, abs=1e-4)
    out = capsys.readouterr().out
    assert "mirror: half-period" in out and "1.50 s" in out


def test_half_period_mirroring_shifts_by_half_the_period():
    from mjtrack.symmetry import complete_sides

    fps, period_s = 30.0, 1.1
    t = np.arange(120) / fps
    names = ["right_hip_flex", "left_hip_flex", "right_knee", "left_knee"]
    adr = {n: i for i, n in enumerate(names)}
    q = np.zeros((120, 4))
    q[:, 0] = 0.3 * np.sin(2 * np.pi * t / period_s)
    q[:, 2] = 0.5 + 0.4 * np.sin(4 * np.pi * t / period_s + 0.3)
    out, mode, period = complete_sides(names, adr, q, {"right_hip_flex", "right_knee"}, "right",
                                       "auto", fps)  # fmt: skip
    assert mode == "half-period"
    assert period == pytest.approx(period_s, abs=0.02)
    shifted = 0.3 * np.sin(2 * np.pi * (t - period_s / 2) / period_s)
    np.testing.assert_allclose(out[20:, 1], shifted[20:], atol=0.02)
    copy, mode, _ = complete_sides(
        names, adr, q, {"right_hip_flex", "right_knee"}, "right", "copy", fps
    )
    assert mode == "copy"
    np.testing.assert_array_equal(copy[:, 1], q[:, 0])
    none, mode, _ = complete_sides(names, adr, q, {"right_hip_flex"}, "right", "none", fps)
    assert mode == "none" and np.all(none == q)


def test_bvh_export_reads_back_with_our_reader_and_a_third_party_one(tracked, tmp_path):
    import bvh as thirdparty

    from mjtrack.bvh import forward_kinematics, from_file_axes, qpos_from_model_bvh, read_bvh
    from mjtrack.result import model_of

    _, result_path = tracked
    out = tmp_path / "motion.bvh"
    assert main(["export", str(result_path), "-o", str(out)]) == 0
    res = load_npz(result_path, "result")
    model = model_of(res)
    ours = read_bvh(out)
    assert ours.motion.shape[0] == 45
    assert ours.frame_time == pytest.approx(1 / 30, abs=1e-7)
    q = qpos_from_model_bvh(model, ours)
    hinge = [
        model.model.jnt_qposadr[j] for j in range(model.model.njnt) if model.model.jnt_type[j] == 3
    ]
    np.testing.assert_allclose(np.degrees(q[:, hinge]), np.degrees(res["qpos"][:, hinge]), atol=0.1)
    # The file's own kinematics puts every joint where MuJoCo does.
    for f in (0, 20, 39):
        pos, _ = forward_kinematics(ours, f)
        d = model.kinematics(res["qpos"][f])
        ids = [model.body_names.index(j.name) for j in ours.joints]
        np.testing.assert_allclose(from_file_axes(pos), d.xpos[ids], atol=1e-5)
    # A well-known parser from PyPI reads the same angles.
    with open(out) as f:
        mocap = thirdparty.Bvh(f.read())
    assert mocap.nframes == 45
    assert mocap.frame_time == pytest.approx(1 / 30, abs=1e-7)
    knee = model.model.jnt_qposadr[model.joint_id("right_knee")]
    values = [mocap.frame_joint_channel(f, "right_shin", "Xrotation") for f in range(45)]
    np.testing.assert_allclose(values, np.degrees(res["qpos"][:, knee]), atol=0.1)
    assert mocap.joint_channels("pelvis")[:3] == ["Xposition", "Yposition", "Zposition"]


def test_csv_export_and_smoothing(tracked, tmp_path):
    import csv

    _, result_path = tracked
    out = tmp_path / "motion.csv"
    assert main(["export", str(result_path), "-o", str(out)]) == 0
    rows = list(csv.reader(out.read_text().splitlines()))
    assert rows[0][:3] == ["frame", "time_s", "root_x_m"] and "right_knee_deg" in rows[0]
    assert len(rows) == 46
    res = load_npz(result_path, "result")
    from mjtrack.result import model_of

    model = model_of(res)
    knee = model.model.jnt_qposadr[model.joint_id("right_knee")]
    k = rows[0].index("right_knee_deg")
    assert float(rows[5][k]) == pytest.approx(math.degrees(res["qpos"][4, knee]), abs=1e-5)
    assert main(["export", str(result_path), "-o", str(tmp_path / "s.bvh"), "--smooth", "7"]) == 0
    assert main(["export", str(result_path), "-o", str(tmp_path / "s.bvh"), "--smooth", "6"]) == 2


def test_savgol_keeps_polynomials_and_cuts_noise():
    from mjtrack.export import smooth

    t = np.linspace(0, 1, 60)[:, None]
    quad = 1 + 2 * t - 3 * t**2
    np.testing.assert_allclose(smooth(quad, 9, 2), quad, atol=1e-9)  # also at the ends
    noisy = quad + np.random.default_rng(0).normal(0, 0.05, quad.shape)
    # A 9-point quadratic fit keeps about half the noise (less at the middle, more at the ends).
    assert np.std(smooth(noisy, 9, 2) - quad) < 0.7 * np.std(noisy - quad)


def test_plot_and_overlay_sheet_have_the_stated_size(tracked, tmp_path):
    import cv2

    seq, result_path = tracked
    plot = tmp_path / "plot.png"
    assert main(["plot", str(result_path), "-o", str(plot), "--truth", str(seq / "truth.npz"),
                 "--size", "800x600"]) == 0  # fmt: skip
    assert cv2.imread(str(plot)).shape == (600, 800, 3)
    # The per-frame support is drawn: a result whose support differs plots differently.
    from mjtrack.plot import plot_result

    res = load_npz(result_path, "result")
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    plot_result(res, a, width=800, height=600)
    plot_result({**res, "support": 1.0 - np.asarray(res["support"])}, b, width=800, height=600)
    assert (cv2.imread(str(a)) != cv2.imread(str(b))).any()
    # It writes a PNG, so another name is a one-line error, and nothing is written.
    with pytest.raises(MjtrackError, match=r"plot\.txt: write \.png, not \.txt"):
        plot_result(res, tmp_path / "plot.txt")
    assert not (tmp_path / "plot.txt").exists()
    sheet = tmp_path / "sheet.png"
    video = tmp_path / "overlay.mp4"
    assert main(["overlay", str(seq), "--result", str(result_path), "-o", str(video),
                 "--sheet", str(sheet), "--every", "12", "-q"]) == 0  # fmt: skip
    img = cv2.imread(str(sheet))
    assert img.shape == (240, 4 * 320, 3)  # frames 0, 12, 24, 36 in one row of four
    # The outline takes the frame's status colour, as the plot marks it: frame 12 said lost.
    status = np.asarray(res["status"]).astype("U8")  # (a run all "ok" has them as U2)
    status[12] = "lost"
    lost = tmp_path / "lost.npz"
    np.savez(lost, **{**res, "status": status})
    assert main(["overlay", str(seq), "--result", str(lost), "-o", str(tmp_path / "l.mp4"),
                 "--sheet", str(sheet), "--every", "12", "-q"]) == 0  # fmt: skip
    tiles = np.split(cv2.imread(str(sheet)).astype(int), 4, axis=1)  # BGR
    red = [int(np.sum((t[..., 2] > 200) & (t[..., 1] < 60) & (t[..., 0] < 60))) for t in tiles]
    white = [int(np.sum((t > 240).all(axis=2))) for t in tiles]
    assert red[1] > 50 and red[0] == red[2] == red[3] == 0, red
    assert white[1] < white[0] / 5, white
    from mjtrack.video import read_video_info

    assert read_video_info(video)[0] == 45


def test_written_files_get_the_usual_mode_not_a_temporary_files(tmp_path):
    """Files are written to a temporary file and renamed; the temporary file is private
    (0600), the result takes the mode the umask gives."""
    import os

    from mjtrack.io import write_text

    old = os.umask(0o022)
    try:
        write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]
