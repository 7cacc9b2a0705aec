"""The settings file: a round trip, and a clear error for each kind of mistake."""

import pytest

from mjtrack.errors import MjtrackError
from mjtrack.sequence import Sequence
from mjtrack.settings import format_settings, read_settings


def write(tmp_path, text):
    p = tmp_path / "sequence.toml"
    p.write_text(text)
    return p


GOOD = """
[sequence]
frames = "frames"
fps = 30
[camera]
width = 160
height = 120
fovy = 45.0
position = [0.0, -3.0, 1.0]
look_at = [0.0, 0.0, 0.9]
[track]
params = "walk"
[pose]
root_z = 0.9
right_knee = 10
"""


def test_round_trip(tmp_path):
    data = read_settings(write(tmp_path, GOOD))
    again = read_settings(write(tmp_path, format_settings(data)))
    assert again == data


@pytest.mark.parametrize(
    "edit, message",
    [
        (("fps = 30", "fps = 30\nfps = 31"), "not valid TOML"),
        (("fovy = 45.0", "fovy = 45.0 ]"), "at line 8, column 13"),
        (("[track]", "[trak]"), "unknown table '[trak]'; did you mean '[track]'"),
        (('params = "walk"', 'parms = "walk"'), "unknown key 'parms'; did you mean 'params'"),
        (("width = 160", 'width = "wide"'), "[camera] width: expected an integer"),
        (("fovy = 45.0", "fovy = 400.0"), "[camera] fovy: expected a number in [1, 170]"),
        (("width = 160", "width = -5"), "[camera] width: expected an integer in [8"),
        (("position = [0.0, -3.0, 1.0]", "position = [0.0, -3.0]"), "a list of three numbers"),
        (('frames = "frames"\n', ""), "[sequence] frames is missing"),
        (("fovy = 45.0", "focal = 300.0\nfovy = 45.0"), "give one of fovy"),
        (("right_knee = 10", "right_knee = true"), "[pose] right_knee: expected a number"),
        (
            ('frames = "frames"\n', 'frames = "frames"\nforeground = "median"\n'),
            "[sequence] foreground: expected one of background, person",
        ),
    ],
)
def test_mistakes_are_reported(tmp_path, edit, message):
    with pytest.raises(MjtrackError) as exc:
        read_settings(write(tmp_path, GOOD.replace(*edit)))
    assert message in str(exc.value)
    assert str(tmp_path / "sequence.toml") in str(exc.value)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            ("right_knee = 10", "right_kne = 10"),
            "unknown joint 'right_kne'; did you mean 'right_knee'",
        ),
        (("right_knee = 10", "right_knee = 200"), "right_knee = 200 degrees is outside its range"),
        (("[track]", "[track]\nstart = 50"), "start = 50 is not a frame"),
        (("[track]", '[body]\nmodel = "nope.xml"\n[track]'), "no such MJCF file"),
    ],
)
def test_mistakes_found_with_the_model_and_frames(tmp_path, synth_seq, edit, message):
    import shutil

    seq = tmp_path / "seq"
    shutil.copytree(synth_seq("walk", frames=4, size=(160, 120)), seq)
    (seq / "sequence.toml").write_text(GOOD.replace(*edit))
    with pytest.raises(MjtrackError, match=None) as exc:
        Sequence(seq)
    assert message in str(exc.value)


def test_pose_at_a_range_limit_written_rounded_loads_clipped(tmp_path, synth_seq):
    # mjtrack init writes joint values to 3 decimals of a degree: one at its range limit may
    # come back a hair past it; that is the limit, while a value past it by more is an error.
    import math
    import shutil

    seq = tmp_path / "seq"
    shutil.copytree(synth_seq("walk", frames=4, size=(160, 120)), seq)
    lo = Sequence(seq).model.model.joint("right_hip_flex").range[0]
    past = math.degrees(lo) - 0.0009
    (seq / "sequence.toml").write_text(
        GOOD.replace("right_knee = 10", f"right_knee = 10\nright_hip_flex = {past:.4f}")
    )
    s = Sequence(seq)
    adr = s.model.model.joint("right_hip_flex").qposadr[0]
    assert s.q0[adr] == pytest.approx(lo, abs=1e-12)
    (seq / "sequence.toml").write_text(
        GOOD.replace("right_knee = 10", f"right_knee = 10\nright_hip_flex = {past - 0.1:.4f}")
    )
    with pytest.raises(MjtrackError, match="right_hip_flex = .* degrees is outside its range"):
        Sequence(seq)
