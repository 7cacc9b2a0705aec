"""tools/one_step.py: each step started from the truth, against the tracked run."""

import re
import shutil

import numpy as np
import pytest
from conftest import load_tool


@pytest.fixture(scope="module")
def tool():
    return load_tool("one_step")


def test_a_wrong_start_pose_builds_up_when_tracked_but_not_one_step(tool, synth_seq, tmp_path,
                                                                    capsys):  # fmt: skip
    # The start pose's knees 12 degrees off: the tracked run carries the error on, while the
    # steps started from the truth do not see it.
    seq = tmp_path / "seq"
    shutil.copytree(synth_seq("walk", frames=8), seq)
    toml = (seq / "sequence.toml").read_text()

    def bent(m):
        return f"{m.group(1)} = {float(m.group(2)) + 12.0}"

    toml, n = re.subn(r"^(\w+_knee) = (\S+)$", bent, toml, flags=re.M)
    assert n == 2
    (seq / "sequence.toml").write_text(toml)
    assert tool.main([str(seq), "--params", "walk"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0] == "| joint | tracked RMS | one-step RMS | one-step mean | unit |"
    rows = {c[0]: c[1:] for c in ([x.strip() for x in ln.strip("|").split("|")] for ln in out[2:])}
    knee = next(n for n in rows if n.endswith("_knee"))
    tracked, one_rms, one_mean = (float(x) for x in rows[knee][:3])
    assert tracked > 6.0, rows[knee]
    assert one_rms < 2.0 and abs(one_mean) <= one_rms, rows[knee]
    assert rows["root_x"][3] == "mm" and rows[knee][3] == "deg"
    # the worst tracked joint first
    values = [float(r[0]) for r in rows.values()]
    assert values == sorted(values, reverse=True)


def test_from_truth_starts_every_step_at_the_true_pose(tool, synth_seq):
    from mjtrack.sequence import Sequence

    seq = Sequence(synth_seq("walk", frames=8))
    t = np.load(seq.truth_path())
    truth = {int(f): q for f, q in zip(t["frames"], t["qpos"], strict=True)}
    seen = []
    cls = tool.from_truth(truth)

    class Spy(cls):
        def step(self, frame, q_t, images, cameras, prediction, **kw):
            out = super().step(frame, q_t + 0.1, images, cameras, prediction, **kw)
            seen.append((frame, prediction is None))
            return out

    from mjtrack.run import run_sequence

    res = run_sequence(seq, params="walk", tracker_class=Spy)
    # (the pose passed in, 0.1 off everywhere, is replaced by the truth's)
    errors = tool.joint_errors(seq, res.arrays, truth)
    assert max(float(np.max(np.abs(e))) for n, e in errors.items() if n != "root_x") < 3.0
    assert seen[0] == (0, True) and all(not none for _, none in seen[1:])


def test_a_sequence_without_truth_is_a_one_line_error(tool, synth_seq, tmp_path, capsys):
    seq = tmp_path / "seq"
    shutil.copytree(synth_seq("walk", frames=8), seq)
    (seq / "truth.npz").unlink()
    assert tool.main([str(seq)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "truth.npz: no ground truth" in err and "\n" not in err
