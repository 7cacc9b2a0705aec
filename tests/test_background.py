"""Foreground masks of a fixed-camera sequence from its median background."""

import mujoco
import numpy as np
import pytest

from mjtrack.background import IN_VIEW, Background, iou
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


@pytest.mark.parametrize("n", [3, 4, 7, 40])
@pytest.mark.parametrize("channels", [None, 3, 4])
def test_median_of_8_bit_frames_is_numpys_median_of_their_floats(n, channels):
    # The integer path (a partial sort and a histogram) against np.median on float RGB.
    rng = np.random.default_rng(n)
    shape = (9, 11) if channels is None else (9, 11, channels)
    frames = [rng.integers(0, 256, shape, dtype=np.uint8) for _ in range(n)]
    frames[0][0, 0] = 0  # (a deviation of 255 and more)
    frames[1][0, 0] = 255
    rgb = [np.repeat(f[..., None], 3, axis=2) if f.ndim == 2 else f[..., :3] for f in frames]
    stack = np.stack(rgb).astype(np.float32)
    image = np.median(stack, axis=0)
    noise = float(1.4826 * np.median(np.abs(stack - image[None]).max(axis=3)))
    bg = Background.from_frames(lambda i: frames[i], range(n))
    np.testing.assert_array_equal(bg.image, image)
    assert bg.noise == max(noise, 1.0)
    # and 16-bit frames take NumPy's median itself
    wide = Background.from_frames(lambda i: frames[i].astype(np.uint16) * 257, range(n))
    np.testing.assert_array_equal(wide.image, image)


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
    assert scores.iou.shape == (40,) and (scores.view == IN_VIEW).all()
    assert scores.iou.mean() > 0.8 and scores.iou.min() > 0.6
    # The far limbs are not tracked (they stay as they start): the tracked outline covers less.
    tracked_scores = silhouette_iou(seq, arrays)
    tracked = tracked_scores.iou
    assert 0.6 < tracked.mean() < scores.iou.mean()
    # ... and lies farther from the person's outline; the mask's own noise is under a pixel
    assert scores.outline.mean() < 1.0 < tracked_scores.outline.mean()
    assert np.all((scores.pixel_cost > 0.05) & (scores.pixel_cost < 0.3))  # (0.14-0.19 here)
    from mjtrack.run import write_result

    write_result(tmp_path / "r.npz", arrays)
    csv_path = tmp_path / "iou.csv"
    assert main(["iou", str(seq_dir), str(tmp_path / "r.npz"), "-q", "--csv", str(csv_path)]) == 0
    out = capsys.readouterr().out
    assert "silhouette IoU" in out and "outline distance" in out
    # the per-frame CSV holds what the summary was taken from
    lines = csv_path.read_text().splitlines()
    assert lines[0] == "frame,iou,view,outline_px" and len(lines) == 41
    rows = [line.split(",") for line in lines[1:]]
    assert [int(r[0]) for r in rows] == list(range(40)) and {r[2] for r in rows} == {"in"}
    np.testing.assert_allclose([float(r[1]) for r in rows], tracked, atol=1e-4)
    np.testing.assert_allclose([float(r[3]) for r in rows], tracked_scores.outline, atol=0.01)
    assert main(["iou", str(seq_dir), str(tmp_path / "r.npz"), "-q",
                 "--csv", str(tmp_path / "no" / "iou.csv")]) == 2  # fmt: skip
    out = capsys.readouterr()
    assert "does not exist" in out.err and "silhouette IoU" not in out.out  # checked first


def _disc(radius: float, centre=(60.0, 50.0), shape=(100, 120)) -> np.ndarray:
    y, x = np.mgrid[: shape[0], : shape[1]]
    return (x - centre[0]) ** 2 + (y - centre[1]) ** 2 <= radius**2


def test_outline_distance_is_how_far_apart_the_outlines_lie():
    from mjtrack.background import outline_distance, pixel_cost

    assert outline_distance(_disc(30), _disc(30)) == 0.0
    for grow in (1, 3, 6):  # concentric: every outline point is `grow` pixels from the other
        assert outline_distance(_disc(30), _disc(30 + grow)) == pytest.approx(grow, abs=0.25)
    # a shift by s: the outlines lie (2 / pi) s apart on average, both ways
    shifted = outline_distance(_disc(30), _disc(30, centre=(64.0, 50.0)))
    assert shifted == pytest.approx(2 / np.pi * 4, rel=0.15)
    assert np.isnan(outline_distance(_disc(30), np.zeros((100, 120), bool)))
    # A pixel all round costs a disc of radius r about 2 / r of its IoU: twice as much for
    # half the size, which the IoU alone does not tell.
    small, large = pixel_cost(_disc(15)), pixel_cost(_disc(30))
    assert small == pytest.approx(2 / 15, rel=0.2) and large == pytest.approx(2 / 30, rel=0.2)
    assert np.isnan(pixel_cost(np.zeros((5, 5), bool)))


def test_a_model_out_of_the_image_has_no_outline_distance():
    from mjtrack.background import OUT_OF_VIEW, SilhouetteScores

    nan = float("nan")
    scores = SilhouetteScores(np.array([3, 4]), np.array([0.0, 1.0]),
                              np.array([IN_VIEW, OUT_OF_VIEW]), np.array([nan, nan]),
                              np.array([0.1, nan]))  # fmt: skip
    assert "outline distance" not in scores.summary()  # (the model missed the person)
    assert scores.csv().splitlines()[1:] == ["3,0.0000,in,", "4,1.0000,out,"]


@pytest.fixture(scope="module")
def fixed_camera_walk(tmp_path_factory):
    """A 60-frame synthetic walk past a fixed camera (profile side): its folder."""
    from mjtrack.synth import synthesise

    return synthesise(tmp_path_factory.mktemp("fixed") / "seq", frames=60, camera="fixed",
                      azimuth=0, distance=4, profile="side")  # fmt: skip


def test_silhouette_rows_pull_a_misaligned_start_back(fixed_camera_walk):
    """The paper's failure (METHOD.md): a misaligned start is never corrected by brightness
    alone. With the person's pixels known, the silhouette rows tie the model back."""
    from mjtrack.evaluate import evaluate
    from mjtrack.result import load_npz
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence

    seq_dir = fixed_camera_walk
    truth = load_npz(seq_dir / "truth.npz", "truth")
    errors, warnings = {}, []
    for silhouette in (0.0, 1.0):
        seq = Sequence(seq_dir, track={"silhouette": silhouette, "fit_limbs": 0})
        seq.q0 = seq.q0.copy()
        seq.q0[seq.model.joint_names.index("root_x")] += 0.05  # 5 cm off along the walk
        seq.q0[seq.model.joint_names.index("right_hip_flex")] += np.radians(8)
        arrays = run_sequence(seq, warn=warnings.append).arrays
        late = {k: (v[30:] if k in ("qpos", "frames") else v) for k, v in arrays.items()}
        errors[silhouette] = evaluate(seq.model, late, truth).mpjpe
    assert not [w for w in warnings if "without silhouette rows" in w], warnings  # masks used
    assert errors[1.0] < 0.7 * errors[0.0], errors


def test_with_silhouette_rows_the_floor_holds_a_walker(fixed_camera_walk):
    """With the person's pixels known, the floor prior holds a walker too: without it the
    model's feet go through the floor (the body slipping along the camera's rays, which the
    outline hardly changes); with it they stay within the slack, and the pose is nearer."""
    from mjtrack.evaluate import evaluate
    from mjtrack.result import load_npz
    from mjtrack.run import run_sequence
    from mjtrack.sequence import Sequence

    truth = load_npz(fixed_camera_walk / "truth.npz", "truth")
    errors, lowest, warnings = {}, {}, []
    for floor in (0.0, 2.0):
        seq = Sequence(fixed_camera_walk, track={"silhouette": 1.0, "floor": floor, "fit_limbs": 0})
        arrays = run_sequence(seq, warn=warnings.append).arrays
        errors[floor] = evaluate(seq.model, arrays, truth).mpjpe
        m = seq.model
        feet = [m.model.site(f"{s}_{p}").id for s in ("left", "right") for p in ("heel", "toe")]
        lowest[floor] = min(m.kinematics(q).site_xpos[feet, 2].min() for q in arrays["qpos"])
    assert not [w for w in warnings if "without silhouette rows" in w], warnings  # masks used
    assert lowest[0.0] < -0.02 and lowest[2.0] > -0.015, lowest
    assert errors[2.0] < errors[0.0], errors  # (12.3 -> 12.0 mm; 10% and more on the old gait)
