"""mjtrack init: settings from the frames alone (fixed camera), by fitting the silhouette."""

import numpy as np

from mjtrack import init
from mjtrack.cli import main
from mjtrack.options import TrackOptions
from mjtrack.settings import tomllib
from mjtrack.synth import synthesise


def test_work_size_keeps_the_person_large_enough():
    from mjtrack.init import PERSON_PX, work_size

    assert work_size(640, 480, 200) == 0  # small: the frames as they are
    assert work_size(1920, 1080, 2 * PERSON_PX) == 960  # large: halved
    assert work_size(1280, 720, 1.05 * PERSON_PX) == 0  # nearly: as they are


def test_init_finds_the_person_and_fits_the_start_pose(tmp_path, capsys):
    seq = synthesise(
        tmp_path / "seq", frames=40, camera="fixed", azimuth=0, distance=5, elevation=0
    )
    truth_settings = tomllib.loads((seq / "sequence.toml").read_text())
    (seq / "sequence.toml").unlink()
    (seq / "camera_track.csv").unlink()
    (seq / "truth.npz").unlink()
    assert main(["init", str(seq), "--fovy", "45"]) == 0
    out = capsys.readouterr().out
    fit = float(out.split("IoU ")[1].split()[0])
    assert fit > 0.7, out
    s = tomllib.loads((seq / "sequence.toml").read_text())
    true_cam = np.array(truth_settings["camera"]["position"])
    cam = np.array(s["camera"]["position"])
    person = np.array([s["pose"]["root_x"], s["pose"]["root_y"]])
    # The distance from the camera to the person, within 10 %.
    true_distance = -true_cam[1]
    assert (
        abs(np.hypot(person[0] - cam[0], person[1] - cam[1]) - true_distance) < 0.1 * true_distance
    )
    assert s["track"]["silhouette"] > 0 and s["track"]["refine"] == 2  # real-video options
    assert s["track"]["heading"] > 0
    assert s["track"]["anchor_squeeze"] == 0  # every start-frame anchor holds a real yaw
    assert s["track"]["find_limbs"] is False  # a real print shows less steadily
    assert s["track"]["ranges"] == "bound"  # steps within the joint ranges
    assert s["track"]["work_size"] == 0  # a small person is tracked at the frames' own size
    # every scale iterated to the finest one's tolerance
    assert s["track"]["coarse_tolerance"] == TrackOptions().tolerance
    # the keypoint rows' weight, where there are keypoints
    detector = s["sequence"].get("keypoints") == "mediapipe"
    assert s["track"].get("keypoints") == (init.KEYPOINTS if detector else None)
    assert list((seq).glob("init_*.png"))
    # The settings it wrote are a valid sequence to track.
    assert main(["run", str(seq), "-q", "--direction", "forward"]) == 0
    assert main(["init", str(seq)]) == 2  # it will not overwrite settings
    assert "already there" in capsys.readouterr().err
