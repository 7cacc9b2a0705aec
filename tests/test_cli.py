"""The command line end to end on tiny synthetic sequences, and its errors."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mjtrack.cli import main
from mjtrack.result import RESULT_KEYS, SCHEMA_VERSION, load_npz


def run_cli(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


def test_synth_run_eval_overlay(tmp_path, capsys):
    seq = tmp_path / "seq"
    status, out, _ = run_cli(
        capsys, "synth", seq, "--motion", "walk", "--frames", 6, "--size", "160x120", "-q"
    )
    assert status == 0 and "wrote" in out
    assert sorted(p.name for p in (seq / "frames").iterdir()) == [f"{i:06d}.png" for i in range(6)]
    truth = load_npz(seq / "truth.npz", "truth")
    assert truth["qpos"].shape == (6, 27)

    status, out, _ = run_cli(capsys, "run", seq, "-o", tmp_path / "r.npz", "-q")
    assert status == 0, out
    r = load_npz(tmp_path / "r.npz", "result")
    assert set(RESULT_KEYS) <= set(r)
    assert int(r["schema"]) == SCHEMA_VERSION
    assert r["qpos"].shape == (6, 27) and r["qvel"].shape == (6, 27)
    assert list(r["param_names"]) == [
        "root_forward",
        "root_z",
        "right_shoulder_flex",
        "right_elbow",
        "right_hip_flex",
        "right_knee",
    ]
    assert "frames/s" in out and "over all frames" in out and "stages" in out

    status, out, _ = run_cli(capsys, "eval", tmp_path / "r.npz", seq / "truth.npz")
    assert status == 0 and "joint RMSE" in out and "MPJPE" in out and "past 10" in out

    status, out, _ = run_cli(capsys, "overlay", seq, "--frame", 0, "-o", tmp_path / "o.png")
    assert status == 0
    import cv2

    img = cv2.imread(str(tmp_path / "o.png"))
    assert img.shape == (120, 160, 3)
    assert (img == 255).all(axis=2).sum() > 50  # the white outline


def test_params_override_and_other_profiles(tmp_path, capsys, synth_seq):
    seq = synth_seq("walk", frames=4, size=(160, 120))
    out_file = tmp_path / "r.npz"
    status, _, _ = run_cli(
        capsys, "run", seq, "-o", out_file, "--params", "root_z,right_knee", "-q"
    )
    assert status == 0
    assert list(load_npz(out_file, "result")["param_names"]) == ["root_z", "right_knee"]


def test_demo_writes_its_outputs(tmp_path, capsys):
    status, out, _ = run_cli(capsys, "demo", "--out", tmp_path / "demo", "--frames", 8, "-q")
    assert status == 0, out
    assert "joint RMSE" in out and "frames/s" in out
    for name in ("result.npz", "overlay_sheet.png", "seq/sequence.toml", "seq/truth.npz"):
        assert (tmp_path / "demo" / name).exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "{tmp}/nope"], "no such sequence folder"),
        (["run", "{seq}", "--params", "stairz"], "did you mean 'stairs'"),
        (
            ["run", "{seq}", "--params", "right_kne"],
            "unknown profile or joint 'right_kne'; did you mean 'right_knee'",
        ),
        (["run", "{seq}", "--start", "99"], "--start 99: not a frame"),
        (["synth", "{tmp}/x", "--motion", "dance"], "unknown motion 'dance'"),
        (["eval", "{tmp}/missing.npz", "{seq}/truth.npz"], "missing.npz: no such file"),
        (["eval", "{seq}/truth.npz", "{seq}/truth.npz"], "truth file, expected a result file"),
        (["eval", "{seq}/sequence.toml", "{seq}/truth.npz"], "sequence.toml: not an .npz file"),
        (["synth", "{tmp}/x", "--size", "320by240"], "WIDTHxHEIGHT"),
        (["synth", "{tmp}/x", "--fps", "0"], "--fps 0: must be positive"),
        (["bench", "--sizes", "320x240,3x3"], "argument --sizes: size 3x3 is not between"),
        (["synth", "{tmp}/x", "--noise", "-1"], "--noise -1: must be 0 or more"),
    ],
)
def test_errors_are_one_line_with_status_2(tmp_path, capsys, synth_seq, argv, message):
    seq = synth_seq("walk", frames=4, size=(160, 120))
    try:
        status = main([a.format(tmp=tmp_path, seq=seq) for a in argv])
    except SystemExit as exc:  # argparse's own errors exit from inside
        status = exc.code
    _, err = capsys.readouterr()
    assert status == 2
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert message in err
    assert "Traceback" not in err


def test_no_command_lists_the_commands(capsys):
    status, out, err = run_cli(capsys)
    assert status == 2 and not out
    assert "mjtrack demo" in err and "COMMAND -h" in err
    for command in ("demo", "synth", "run", "eval", "init", "iou", "export"):
        assert f"    {command} " in err


def test_console_script_is_installed(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "mjtrack.cli", "--version"], capture_output=True, text=True
    )
    assert out.returncode == 0 and out.stdout.startswith("mjtrack ")
    import shutil

    assert shutil.which("mjtrack"), "pip install -e . registers the mjtrack command"


def test_no_half_written_result_when_tracking_fails(tmp_path, capsys, synth_seq):
    import shutil

    seq = tmp_path / "seq"
    shutil.copytree(synth_seq("walk", frames=4, size=(160, 120)), seq)
    (seq / "frames" / "000002.png").write_bytes(b"not a png")
    status, _, err = run_cli(capsys, "run", seq, "-q")
    assert status == 2 and "000002.png: cannot read the image" in err
    assert not (seq / "result.npz").exists()
    assert not [p for p in seq.iterdir() if p.name.startswith(".result")]


def test_nothing_to_track_is_warned_of(tmp_path, capsys, synth_seq):
    seq = synth_seq("walk", frames=4, size=(160, 120))
    out_file = tmp_path / "r.npz"
    status, _, err = run_cli(capsys, "run", seq, "-o", out_file, "--direction", "backward", "-q")
    assert status == 0
    assert "warning: " in err and "no frames backward of the start frame 0" in err
    assert list(load_npz(out_file, "result")["frames"]) == [0]
    status, _, err = run_cli(capsys, "run", seq, "-o", out_file, "--direction", "both", "-q")
    assert status == 0 and "no frames" not in err


def test_a_gap_in_the_frame_numbers_is_warned_of(tmp_path, capsys, synth_seq):
    import shutil

    seq = tmp_path / "seq"
    shutil.copytree(synth_seq("walk", frames=4, size=(160, 120)), seq)
    status, _, err = run_cli(capsys, "run", seq, "-q")
    assert status == 0 and "missing" not in err
    (seq / "frames" / "000002.png").unlink()
    status, _, err = run_cli(capsys, "run", seq, "-q")
    assert status == 0
    assert "warning: " in err and "1 frame number missing (the first gap: 1 to 3)" in err
    assert list(load_npz(seq / "result.npz", "result")["frames"]) == [0, 1, 3]


def test_bench_prints_and_writes_its_table(tmp_path, capsys):
    md, csv = tmp_path / "bench.md", tmp_path / "bench.csv"
    status, out, _ = run_cli(
        capsys, "bench", "--suite", "procedural", "--sizes", "96x72", "--profiles", "walk",
        "--frames", "4", "--work", tmp_path / "work", "--markdown", md, "--csv", csv, "-q",
    )  # fmt: skip
    assert status == 0
    rows = [line for line in out.splitlines() if line.startswith("| ") and "96x72" in line]
    assert [r.split("|")[1].strip() for r in rows] == ["walk", "stairs", "chair", "corner"]
    assert md.read_text().count("96x72") == 4
    lines = csv.read_text().splitlines()
    assert len(lines) >= 5 and "nan" not in csv.read_text()
    for r in rows:
        cells = [c.strip() for c in r.split("|")[1:-1]]
        assert all(c.replace(".", "").isdigit() for c in cells[3:]), cells
        assert float(cells[7]) <= float(cells[6])  # MPJPE's part in depth, of MPJPE
    header = next(line for line in out.splitlines() if "fps (median)" in line)
    names = [c.strip() for c in header.split("|")[1:-1]]
    assert names[names.index("fps (median)") + 1] == "fps (all)"


def test_throughput_counts_the_slow_frames():
    from mjtrack.result import throughput

    # nine 10 ms frames and one that searched for a second: 10 frames in 1.09 s, where the
    # median frame says 100 frames/s
    assert throughput(np.array([10.0] * 9 + [1000.0])) == pytest.approx(10 / 1.09)
    assert np.isnan(throughput(np.zeros(0)))


def test_bench_over_several_seeds_gives_their_means(tmp_path, capsys):
    status, out, _ = run_cli(
        capsys, "bench", "--suite", "procedural", "--sizes", "96x72", "--profiles", "walk",
        "--frames", "4", "--work", tmp_path / "work", "--seeds", "0,1", "-q",
    )  # fmt: skip
    assert status == 0
    assert "MPJPE per seed (mm) | past 10 deg per seed" in out
    rows = [line for line in out.splitlines() if line.startswith("| ") and "96x72" in line]
    assert len(rows) == 4
    for r in rows:
        cells = [c.strip() for c in r.split("|")[1:-1]]
        per_seed = [float(v) for v in cells[-2].split("/")]
        past = [int(v) for v in cells[-1].split("/")]
        assert len(per_seed) == 2 and len(past) == 2
        # the row's mean is that of the seeds'
        assert float(cells[6]) == pytest.approx(np.mean(per_seed), abs=0.06)
        assert float(cells[6]) == pytest.approx(sum(per_seed) / 2, abs=0.051)
    # seed 0 keeps the folder name it always had; seed 1 is synthesised beside it, in the
    # subfolder of the synthesising code's digest
    from mjtrack.bench import synth_key

    cache = tmp_path / "work" / f"synth-{synth_key()}"
    assert (cache / "walk_96x72_4").is_dir()
    assert (cache / "walk_96x72_4_seed1").is_dir()


def _bench_runs(monkeypatch) -> list:
    """The (sequence folder's name, [track] settings beyond its file's) of each run the bench
    makes from now on."""
    from mjtrack import bench
    from mjtrack.settings import read_settings

    seen = []
    real = bench.run_sequence

    def recording(seq, **kw):
        own = read_settings(seq.settings_path).get("track", {})
        seen.append(
            (seq.folder.name, {k: v for k, v in seq.track_settings.items() if k not in own})
        )
        return real(seq, **kw)

    monkeypatch.setattr(bench, "run_sequence", recording)
    return seen


def test_bench_set_overrides_a_setting_in_every_run(tmp_path, capsys, monkeypatch):
    # --set reaches every run of the suite, and each table's title says so.
    seen = _bench_runs(monkeypatch)
    status, out, _ = run_cli(
        capsys, "bench", "--suite", "procedural", "--sizes", "96x72", "--profiles", "walk",
        "--frames", "4", "--work", tmp_path / "work", "--set", "iterations=3", "-q",
    )  # fmt: skip
    assert status == 0
    assert [options for _, options in seen] == [{"iterations": 3}] * 4  # the four motions
    assert "### procedural motions (--set iterations=3)" in out
    # An unknown key is an error naming the valid ones, before anything runs.
    status, _, err = run_cli(capsys, "bench", "--suite", "procedural", "--set", "iteratoins=3")
    assert status == 2 and "iteratoins" in err and "iterations" in err
    assert "Traceback" not in err and len(seen) == 4


def test_bench_over_several_shuffles_tracks_each_sequence_once_per_shuffle(
    tmp_path, capsys, monkeypatch
):
    # --shuffles runs each sequence with each [track] seed, on the same images; a row is the
    # mean over all its runs, and its last two columns give each run's figures.
    seen = _bench_runs(monkeypatch)
    status, out, _ = run_cli(
        capsys, "bench", "--suite", "procedural", "--sizes", "96x72", "--profiles", "walk",
        "--frames", "4", "--work", tmp_path / "work", "--seeds", "0,1", "--shuffles", "3,4",
        "--set", "iterations=3", "-q",
    )  # fmt: skip
    assert status == 0
    assert seen[:4] == [
        ("walk_96x72_4", {"iterations": 3, "seed": 3}),
        ("walk_96x72_4", {"iterations": 3, "seed": 4}),
        ("walk_96x72_4_seed1", {"iterations": 3, "seed": 3}),
        ("walk_96x72_4_seed1", {"iterations": 3, "seed": 4}),
    ]
    assert len(seen) == 16  # the four motions
    assert "### procedural motions (--set iterations=3 --shuffles 3,4)" in out
    assert "MPJPE per seed, per shuffle (mm) | past 10 deg per seed, per shuffle" in out
    rows = [line for line in out.splitlines() if line.startswith("| ") and "96x72" in line]
    for r in rows:
        cells = [c.strip() for c in r.split("|")[1:-1]]
        runs = [[float(v) for v in seed.split(",")] for seed in cells[-2].split("/")]
        past = [[int(v) for v in seed.split(",")] for seed in cells[-1].split("/")]
        assert [len(seed) for seed in runs] == [2, 2] and [len(seed) for seed in past] == [2, 2]
        assert float(cells[6]) == pytest.approx(np.mean(runs), abs=0.051)
    # Both choose the sample pixels: an error, before anything runs.
    status, _, err = run_cli(capsys, "bench", "--shuffles", "0,1", "--set", "seed=2")
    assert status == 2 and "--shuffles" in err and "Traceback" not in err
    assert len(seen) == 16


def test_bench_set_lies_under_each_comparisons_own_settings(tmp_path, monkeypatch, synth_seq):
    # The paper's comparisons keep their variant (no prediction, ...) on top of --set.
    from mjtrack import bench

    seq = synth_seq("walk", frames=4, size=(96, 72))
    monkeypatch.setattr(bench, "_sequence", lambda *a, **kw: seq)
    calls = []

    def measured(seqs, params, **kw):
        calls.append(kw)
        return {"joint": 1.0, "mpjpe": 1.0, "depth": 1.0, "root": 1.0, "past": 0, "fps": 1.0, "fps_all": 1.0,
                "wall": 0.0,
                "params": 27, "frames": 4, "stages": [0.0] * 4, "mpjpe_seeds": [[1.0]]}  # fmt: skip

    monkeypatch.setattr(bench, "measure_seeds", measured)
    bench.mocap_suite(tmp_path, [(tmp_path / "clip.bvh", None)], [(96, 72)], 0, log=lambda m: None,
                      options={"lam": 0.2, "predict": True})  # fmt: skip
    conditions = calls[: len(bench.CONDITIONS)]
    assert all(c["options"] == {"lam": 0.2, "predict": True} for c in conditions)
    variants = {c["options"].get("predict"): c["options"] for c in calls[len(conditions) :]}
    assert variants[False] == {"lam": 0.2, "predict": False}  # "no prediction (5.2)"
    assert all(c["options"]["lam"] == 0.2 for c in calls)


def test_bench_cells_without_a_figure_say_so():
    from mjtrack.bench import _fmt

    # A profile that explains no keypoint of a motion has no MPJPE there: "-", not "nan".
    assert _fmt(float("nan"), 1) == "-" and _fmt(12.345, 1) == "12.3"


def test_a_closed_pipe_ends_quietly(tmp_path, synth_seq):
    # mjtrack eval ... | head -0: the reader is gone before the report is written.
    seq = synth_seq("walk", frames=6, size=(160, 120))
    res = tmp_path / "r.npz"
    assert main(["run", str(seq), "-o", str(res), "-q"]) == 0
    cmd = [sys.executable, "-m", "mjtrack.cli", "eval", str(res), str(seq / "truth.npz")]
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        proc.stdout.close()
        err = proc.stderr.read()
    assert proc.returncode == 141 and b"Traceback" not in err, err


def test_bench_caches_sequences_by_the_code_that_makes_them(tmp_path, monkeypatch):
    # A sequence is synthesised once per digest of the synthesising code: the same code
    # reuses it, other code (a changed motion, say) makes its own beside it.
    from mjtrack import bench

    made = []
    monkeypatch.setattr(bench, "synthesise", lambda seq, **kw: made.append(seq) or _touch(seq))
    first = bench._sequence(tmp_path, "walk", (96, 72), 4, motion="walk", seed=0)
    again = bench._sequence(tmp_path, "walk", (96, 72), 4, motion="walk", seed=0)
    assert first == again and made == [first]
    assert first.parent.name == f"synth-{bench.synth_key()}" and first.name == "walk_96x72_4"
    monkeypatch.setattr(bench, "synth_key", lambda: "0123abcd")
    other = bench._sequence(tmp_path, "walk", (96, 72), 4, motion="walk", seed=0)
    assert other == tmp_path / "synth-0123abcd" / "walk_96x72_4" and made == [first, other]


def _touch(seq):
    seq.mkdir(parents=True)
    (seq / "truth.npz").write_bytes(b"")


def test_the_synth_key_changes_with_the_synthesising_code(monkeypatch, tmp_path):
    from mjtrack import bench

    key = bench.synth_key()
    assert len(key) == 8 and int(key, 16) >= 0
    copy = tmp_path / "mjtrack"
    copy.mkdir()
    src = Path(bench.__file__).parent
    for name in bench.SYNTH_MODULES:
        (copy / f"{name}.py").write_bytes((src / f"{name}.py").read_bytes())
    monkeypatch.setattr(bench, "__file__", str(copy / "bench.py"))
    bench.synth_key.cache_clear()
    try:
        assert bench.synth_key() == key  # the same code, elsewhere
        (copy / "motions.py").write_text((src / "motions.py").read_text() + "\n# changed\n")
        bench.synth_key.cache_clear()
        assert bench.synth_key() != key
    finally:
        monkeypatch.undo()
        bench.synth_key.cache_clear()


def test_the_synth_key_covers_every_module_synth_imports():
    import ast

    from mjtrack import bench

    src = Path(bench.__file__).parent
    seen, todo = set(), ["synth"]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        tree = ast.parse((src / f"{name}.py").read_text())
        for node in ast.walk(tree):  # lazy imports inside functions count too
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
                todo.append(node.module)
    assert seen - {"errors"} <= set(bench.SYNTH_MODULES)  # errors.py holds messages only
