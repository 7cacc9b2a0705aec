"""Foreground masks of a fixed-camera sequence from its median background."""

import mujoco
import numpy as np
import pytest

from mjtrack.background import Background, iou
from mjtrack.body import BodySize
from mjtrack.camera import Camera
from mjtrack.maps import RaycastMaps
from mjtrack.motions import generate


@pytest.fixture(scope="module")
def walk_past_a_fixed_camera(body_model):
    """A person walking across the view of a fixed camera: frames, true masks."""
    from mjtrack.render import SceneRenderer
    from mjtrack.synth import scene_model

    motion = generate(body_model, "walk", frames=60, fps=30)
    cam = Camera.look_at([0.9, -4.5, 1.1], [0.9, 0, 0.9], width=320, height=240, fovy=50)
    scene = scene_model(BodySize.from_height(), motion, seed=3)
    d = mujoco.MjData(scene)
    rc = RaycastMaps(body_model)
    frames, truth = [], []
    with SceneRenderer(scene, cam.width, cam.height, shadows=False) as r:
        for q in motion.qpos:
            d.qpos[:] = q
            mujoco.mj_kinematics(scene, d)
            frames.append(r.render(d, cam))
            truth.append(rc(body_model.kinematics(q), cam).body >= 0)
    return frames, truth


def test_masks_match_the_person(walk_past_a_fixed_camera):
    frames, truth = walk_past_a_fixed_camera
    bg = Background.from_frames(lambda i: frames[i], range(len(frames)))
    scores = [iou(bg.mask(f), t) for f, t in zip(frames, truth, strict=True)]
    assert np.mean(scores) > 0.8, scores
    assert min(scores) > 0.6, scores


def test_an_empty_frame_has_no_foreground(walk_past_a_fixed_camera):
    frames, _ = walk_past_a_fixed_camera
    bg = Background.from_frames(lambda i: frames[i], range(len(frames)))
    assert bg.mask(bg.image.astype(np.uint8)).sum() == 0
    assert iou(np.zeros((4, 4), bool), np.zeros((4, 4), bool)) == 1.0


def test_silhouette_iou_of_a_fixed_camera_sequence(tmp_path, capsys):
    from mjtrack.background import silhouette_iou
    from mjtrack.cli import main
    from mjtrack.result import load_npz
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence
    from mjtrack.synth import synthesise

    seq_dir = synthesise(tmp_path / "seq", frames=40, camera="fixed", azimuth=0, distance=5)
    seq = Sequence(seq_dir)
    arrays = run_sequence(seq).arrays  # the paper's six parameters
    truth = load_npz(seq_dir / "truth.npz", "truth")
    exact = {**arrays, "qpos": truth["qpos"]}
    scores = silhouette_iou(seq, exact)
    assert scores.shape == (40,) and scores.mean() > 0.8 and scores.min() > 0.6
    # The far limbs stay where they were at the start: the tracked outline covers less.
    tracked = silhouette_iou(seq, arrays)
    assert 0.6 < tracked.mean() < scores.mean()
    from mjtrack.run import write_result

    write_result(tmp_path / "r.npz", arrays)
    assert main(["iou", str(seq_dir), str(tmp_path / "r.npz"), "-q"]) == 0
    assert "silhouette IoU" in capsys.readouterr().out
