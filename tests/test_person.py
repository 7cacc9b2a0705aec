"""MediaPipe's person masks and keypoints (mjtrack.person), and the settings that ask for them.

The tests that run MediaPipe skip where it is not installed (``pip install 'mjtrack[person]'``).
"""

import importlib.util

import numpy as np
import pytest

from mjtrack.cli import main
from mjtrack.errors import MjtrackError
from mjtrack.sequence import Sequence

HAVE_MEDIAPIPE = importlib.util.find_spec("mediapipe") is not None
needs_mediapipe = pytest.mark.skipif(
    not HAVE_MEDIAPIPE, reason="MediaPipe is not installed (pip install 'mjtrack[person]')"
)


def _with(seq, **sequence_keys):
    """The sequence's settings file with keys added to its [sequence] table."""
    path = seq / "sequence.toml"
    text = path.read_text()
    extra = "".join(f'{k} = "{v}"\n' for k, v in sequence_keys.items())
    path.write_text(text.replace("[sequence]\n", "[sequence]\n" + extra, 1))
    return seq


@pytest.mark.skipif(HAVE_MEDIAPIPE, reason="MediaPipe is installed here")
@pytest.mark.parametrize("key, value", [("foreground", "person"), ("keypoints", "mediapipe")])
def test_asking_for_mediapipe_without_it_says_what_to_install(tmp_path, synth_seq, key, value,
                                                              capsys):  # fmt: skip
    import shutil

    seq = _with(shutil.copytree(synth_seq(frames=4), tmp_path / "seq"), **{key: value})
    with pytest.raises(MjtrackError, match=r"needs MediaPipe: pip install 'mjtrack\[person\]'"):
        Sequence(seq)
    assert main(["run", str(seq), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "sequence.toml" in err


@needs_mediapipe
def test_person_masks_and_keypoints_match_the_rendered_truth(tmp_path, synth_seq):
    """MediaPipe on the rendered body (a textured model, not a photograph): its mask
    overlaps the true silhouette, and its keypoints lie near the true sites' projections."""
    import shutil

    from mjtrack.background import iou
    from mjtrack.maps import RaycastMaps

    folder = shutil.copytree(synth_seq(frames=12), tmp_path / "seq")
    seq = Sequence(_with(folder, foreground="person", keypoints="mediapipe"))
    masks, points = seq.masks(), seq.keypoints()
    truth = np.load(seq.truth_path())
    maps = RaycastMaps(seq.model)
    overlaps, misses = [], []
    for i, f in enumerate(truth["frames"]):
        d = seq.model.kinematics(truth["qpos"][i])
        cam = seq.camera_at(int(f))
        overlaps.append(iou(maps(d, cam).body >= 0, masks(int(f))))
        p = points(int(f))
        seen = np.isfinite(p).all(axis=1) & (p[:, 2] > 0.5)
        uv = cam.project(d.site_xpos)
        misses.extend(np.linalg.norm(uv[seen] - p[seen, :2], axis=1))
    assert np.mean(overlaps) > 0.6, overlaps
    assert len(misses) > 8 * len(overlaps)  # most sites are seen
    assert np.median(misses) < 8.0, np.median(misses)  # pixels, of a body 150 pixels tall


@needs_mediapipe
def test_init_and_run_with_mediapipe_end_to_end(tmp_path, synth_seq, capsys):
    """``mjtrack init`` on frames alone writes the person segmentation and the keypoints into
    the settings, faces the model the way the detector's feet point, and ``run`` and
    ``iou`` use them."""
    from mjtrack.settings import tomllib
    from mjtrack.synth import synthesise

    seq = synthesise(
        tmp_path / "seq", frames=24, camera="fixed", azimuth=0, distance=5, elevation=0
    )
    for name in ("sequence.toml", "camera_track.csv", "truth.npz"):
        (seq / name).unlink()
    assert main(["init", str(seq), "--fovy", "45"]) == 0
    out = capsys.readouterr().out
    assert "foreground           person" in out and "keypoints            mediapipe" in out
    s = tomllib.loads((seq / "sequence.toml").read_text())
    assert s["sequence"]["foreground"] == "person" and s["sequence"]["keypoints"] == "mediapipe"
    assert abs(s["pose"]["root_yaw"]) < 1.0  # the synthetic walker faces +x, to the right
    assert (seq / "person_masks.npz").is_file()  # (run and iou read MediaPipe's output there)
    assert main(["run", str(seq), "-q", "-o", str(tmp_path / "r.npz")]) == 0
    assert main(["iou", str(seq), str(tmp_path / "r.npz"), "-q"]) == 0
    mean = float(capsys.readouterr().out.split("mean ")[1].split(",")[0])
    assert mean > 0.6


def test_where_the_segmenter_finds_nobody_a_fixed_camera_takes_the_background(synth_seq):
    """MediaPipe finds a person only once most of them shows; a person coming into view is
    still in the median background's mask, which stands in for the frames it finds nobody."""
    folder = synth_seq(frames=12, camera="fixed")
    background = Sequence(folder).masks()
    seq = Sequence(folder)
    seq.foreground = "person"  # (as [sequence] foreground = "person" gives, without MediaPipe)
    found = np.zeros((seq.height, seq.width), bool)
    found[10:20, 10:20] = True
    seq._person_masks = lambda size: lambda frame: found if frame % 2 else np.zeros_like(found)
    masks = seq.masks()
    assert np.array_equal(masks(3), found)
    assert background(4).sum() > 500 and np.array_equal(masks(4), background(4))


class _FakePose:
    """Stands in for MediaPipe's pose module: a person mask of the pixels brighter than 128
    and one landmark at their centre; ``calls`` counts the frames it was given."""

    calls = 0

    class Pose:
        def __init__(self, **options):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def process(self, image):
            from types import SimpleNamespace

            _FakePose.calls += 1
            bright = image.mean(axis=2) > 128
            v, u = np.nonzero(bright)
            h, w = bright.shape
            marks = [
                SimpleNamespace(x=(u.mean() + 0.5) / w, y=(v.mean() + 0.5) / h, visibility=0.9)
            ]
            return SimpleNamespace(segmentation_mask=bright.astype(np.float32),
                                   pose_landmarks=SimpleNamespace(landmark=marks * 33))  # fmt: skip


def test_masks_and_keypoints_are_kept_beside_the_frames(tmp_path, monkeypatch):
    """The second command on the same frames reads MediaPipe's output from the cache file and
    runs no model; other frames' content, or a damaged file, makes them again."""
    from mjtrack import person

    monkeypatch.setattr(person, "_pose_module", lambda: _FakePose)
    frames = {}
    for f in range(5):
        image = np.zeros((40, 60, 3), np.uint8)
        image[10:30, 5 + 8 * f : 15 + 8 * f] = 200
        frames[f] = image
    cache = tmp_path / person.CACHE_FILE

    def made(key):
        _FakePose.calls = 0
        masks = person.PersonMasks(frames.__getitem__, range(5), cache=cache, key=key)
        out = [(masks(f), masks.keypoints(f, ["left_shoulder", "head"])) for f in range(5)]
        return out, _FakePose.calls

    first, calls = made("a")
    assert calls == 5 and cache.is_file()
    assert first[2][0].sum() == 200 and first[2][0][20, 25]
    assert np.allclose(first[2][1][0], [25.5, 19.5, 0.9]) and np.isnan(first[2][1][1]).all()
    again, calls = made("a")
    assert calls == 0
    for (m0, k0), (m1, k1) in zip(first, again, strict=True):
        assert np.array_equal(m0, m1) and np.array_equal(k0, k1, equal_nan=True)
    assert made("b")[1] == 5  # other frames under the same name
    cache.write_bytes(b"not a zip file")
    assert made("b")[1] == 5  # damaged: made again, and written over
    assert made("b")[1] == 0


def test_the_frames_fingerprint_changes_with_their_files(synth_seq, tmp_path):
    import os
    import shutil

    from mjtrack.frames import FrameSource

    frames = shutil.copytree(synth_seq(frames=4) / "frames", tmp_path / "frames")
    before = FrameSource(frames).fingerprint()
    assert FrameSource(frames).fingerprint() == before
    first = sorted(frames.iterdir())[0]
    os.utime(first, ns=(0, first.stat().st_mtime_ns + 1))
    assert FrameSource(frames).fingerprint() != before
