"""``mjtrack bench``: accuracy and speed on suites of synthetic sequences, as tables.

Two suites:

- ``procedural``: the four procedural motions x image sizes x profiles (the paper's and
  ``full``), 300 frames;
- ``mocap``: every clip in a folder (the shared CMU and HDM05 clips by default) x image sizes x
  conditions (clean; pixel noise 2 grey levels; limbs 5% longer than the tracker's model; a
  moving textured object behind) with ``full``, then the paper's own comparisons on the clean
  clips: with and without equalised constraints (5.1), with and without prediction (5.2), one
  iteration against iterating (5.3), forward against backward tracking (6.3).

Sequences are synthesised once into a work folder and reused while the code that makes them is
unchanged (a subfolder named by its digest, :func:`synth_key`). With several seeds (the person's
and the scene's textures, and the clutter's path, differ by seed), each row gives the mean over
the seeds' sequences and the last two columns list each seed's MPJPE and frames past 10
degrees: tracking is deterministic for one sequence, but a small change of input can move it
far either way, so a figure of one seed says little on its own. With several shuffles (the
``[track] seed``, which chooses the sample pixels), each sequence is also tracked once per
shuffle, on the same images: a change that helps at one shuffle and loses the body at another
is seen in one table. Each table is printed as Markdown and can be written as Markdown and
CSV.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import time
from pathlib import Path

import mujoco
import numpy as np

from .evaluate import evaluate
from .motions import MOTIONS
from .options import STAGES
from .result import load_npz, model_of, throughput
from .run import run_sequence
from .sequence import Sequence
from .synth import synthesise

CONDITIONS = {
    "clean": {},
    "noise 2": {"noise": 2.0},
    "limbs +5%": {"render_scale": 1.05},
    "clutter": {"clutter": True},
}
COMPARISONS = {
    "as is": ({}, None),
    "no equalising (5.1)": ({"equalize": False}, None),
    "no prediction (5.2)": ({"predict": False}, None),
    "one iteration (5.3)": ({"iterate": False}, None),
    "backward (6.3)": ({}, "backward"),
}
FIGURES = ["params", "frames", "joint RMSE (deg)", "MPJPE (mm)", "of it in depth (mm)",
           "root (mm)", "past 10 deg", "fps (median)", "fps (all)"] + [f"{s} (ms)" for s in STAGES]  # fmt: skip


def default_clips() -> list[tuple[Path, Path | None]]:
    """The shared clips beside the checkout (../shared/data/mocap), or none."""
    folder = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "mocap"
    return clips_in(folder) if folder.is_dir() else []


def clips_in(folder: Path) -> list[tuple[Path, Path | None]]:
    """(clip, skeleton) pairs of a folder: every .bvh, and every .amc with the folder's .asf."""
    folder = Path(folder)
    out = [(p, None) for p in sorted(folder.glob("*.bvh"))]
    asfs = sorted(folder.glob("*.asf"))
    for amc in sorted(folder.glob("*.amc")):
        match = [a for a in asfs if amc.stem.startswith(a.stem)] or asfs
        if match:
            out.append((amc, match[0]))
    return out


def measure(seq_dir: Path, params: str, *, options=None, direction=None, start=None) -> dict:
    """Track a synthetic sequence and compare with its truth; returns the figures.
    ``options``: [track] settings (tracker options, ``fit_limbs``, ...)."""
    seq = Sequence(seq_dir, track=options or None)
    t0 = time.perf_counter()
    res = run_sequence(seq, params=params, direction=direction, start=start)
    wall = time.perf_counter() - t0
    ev = evaluate(model_of(res.arrays), res.arrays, load_npz(seq.truth_path(), "truth"))
    ms = res.arrays["ms"][1:]
    return {
        "params": len(res.params),
        "frames": ev.frames,
        "joint": ev.joint_rmse,
        "mpjpe": ev.mpjpe,
        "depth": ev.mpjpe_depth,
        "root": ev.root_error,
        "past": len(ev.past_bound),
        "fps": 1000 / np.median(ms) if len(ms) else float("nan"),
        "fps_all": throughput(ms),
        "stages": np.median(res.arrays["stage_ms"][1:], axis=0),
        "wall": wall,
    }


def measure_seeds(seq_dirs: list[Path], params: str, *, shuffles=None, options=None,
                  **kw) -> dict:  # fmt: skip
    """:func:`measure` on each of ``seq_dirs`` (one per seed), and with ``shuffles`` (the
    ``[track] seed``s, which choose the sample pixels) on each once per shuffle: the means of
    the figures over all the runs (fps and the stages' times too), with each seed's MPJPE and
    frames past 10 degrees as ``mpjpe_seeds`` and ``past_seeds`` (per seed, a list over the
    shuffles)."""
    runs = [{}] if shuffles is None else [{"seed": s} for s in shuffles]
    per_seed = [[measure(d, params, options={**(options or {}), **r}, **kw) for r in runs]
                for d in seq_dirs]  # fmt: skip
    ms = [m for seed in per_seed for m in seed]
    out = {
        k: float(np.mean([m[k] for m in ms]))
        for k in ("joint", "mpjpe", "depth", "root", "past", "fps", "fps_all", "wall")
    }
    out["params"], out["frames"] = ms[0]["params"], ms[0]["frames"]
    out["stages"] = np.mean([m["stages"] for m in ms], axis=0)
    out["mpjpe_seeds"] = [[m["mpjpe"] for m in seed] for seed in per_seed]
    out["past_seeds"] = [[m["past"] for m in seed] for seed in per_seed]
    return out


def _fmt(value: float, digits: int) -> str:
    """A figure, or "-" where there is none (no keypoint or joint explained by the profile)."""
    return "-" if not np.isfinite(value) else f"{value:.{digits}f}"


def _row(name, size, condition, m) -> list:
    # (several runs: past 10 deg is a mean, and each seed's figures follow, a seed's shuffles
    # joined by commas)
    one = sum(len(seed) for seed in m["mpjpe_seeds"]) == 1
    row = [name, size, condition, m["params"], m["frames"], _fmt(m["joint"], 2), _fmt(m["mpjpe"], 1),
           _fmt(m["depth"], 1), _fmt(m["root"], 1), int(m["past"]) if one else _fmt(m["past"], 1), _fmt(m["fps"], 0), _fmt(m["fps_all"], 0)]  # fmt: skip
    row += [_fmt(v, 2) for v in m["stages"]]
    if not one:
        row.append("/".join(",".join(_fmt(v, 1) for v in seed) for seed in m["mpjpe_seeds"]))
        row.append("/".join(",".join(str(int(v)) for v in seed) for seed in m["past_seeds"]))
    return row


def _columns(first: list[str], seeds, shuffles=None) -> list[str]:
    if shuffles is not None and len(shuffles) > 1:
        per_seed = ["MPJPE per seed, per shuffle (mm)", "past 10 deg per seed, per shuffle"]
    else:
        per_seed = ["MPJPE per seed (mm)", "past 10 deg per seed"] if len(seeds) > 1 else []
    return [*first, *FIGURES, *per_seed]


def markdown(columns, rows) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


#: The modules whose code decides what ``mjtrack synth`` writes. A cache of sequences made by
#: other code is stale: one built in an earlier session gave the procedural suite 46.4 mm and
#: 190 frames past 10 degrees where the same tracker gives 53.5 and 300 on today's sequences.
SYNTH_MODULES = ("synth", "motions", "body", "model", "camera", "render", "mocap", "bvh",
                 "retarget", "io", "result", "settings")  # fmt: skip


@functools.cache
def synth_key() -> str:
    """A digest (8 hex digits) of SYNTH_MODULES' code and MuJoCo's version, which name the
    work folder's subfolder of cached sequences."""
    digest = hashlib.sha256(mujoco.__version__.encode())
    for name in SYNTH_MODULES:
        digest.update((Path(__file__).parent / f"{name}.py").read_bytes())
    return digest.hexdigest()[:8]


def _sequence(work: Path, name: str, size: tuple[int, int], frames: int, **kw) -> Path:
    """The cached sequence of these settings, synthesised first where it is not there yet."""
    if kw.get("seed") == 0:
        del kw["seed"]  # (seed 0's folders keep the names they had before seeds)
    tag = "_".join(
        f"{k}{v}" for k, v in sorted(kw.items()) if k not in ("mocap", "skeleton", "motion")
    )
    seq = (
        work
        / f"synth-{synth_key()}"
        / f"{name}_{size[0]}x{size[1]}_{frames}{'_' + tag if tag else ''}"
    )
    if not (seq / "truth.npz").exists():
        synthesise(seq, width=size[0], height=size[1], frames=frames, **kw)
    return seq


def procedural_suite(work: Path, sizes, profiles, frames: int, log=print, seeds=(0,),
                     options=None, shuffles=None):  # fmt: skip
    """The procedural motions' table; ``options``: [track] settings for every run;
    ``shuffles``: each sequence tracked once per ``[track] seed`` of these (see
    :func:`measure_seeds`)."""
    rows = []
    for motion in MOTIONS:
        for size in sizes:
            seqs = [_sequence(work, motion, size, frames, motion=motion, seed=s) for s in seeds]
            for profile in profiles:
                params = (
                    Sequence(seqs[0]).track_settings["params"] if profile == "paper" else profile
                )
                m = measure_seeds(seqs, params, options=options, shuffles=shuffles)
                rows.append(_row(motion, f"{size[0]}x{size[1]}", params, m))
                log(f"# {motion} {size[0]}x{size[1]} {params}: {m['wall']:.1f} s a run")
    return _columns(["motion", "size", "profile"], seeds, shuffles), rows


def mocap_suite(work: Path, clips, sizes, frames: int, log=print, seeds=(0,), options=None,
                shuffles=None):  # fmt: skip
    """The clips' table and the paper's comparisons; ``options``: [track] settings for every
    run (a comparison's own settings on top); ``shuffles`` as :func:`procedural_suite`'s."""
    rows, comparisons = [], []
    for clip, skeleton in clips:
        for size in sizes:
            for condition, kw in CONDITIONS.items():
                seqs = [_sequence(work, clip.stem, size, frames, mocap=clip, skeleton=skeleton,
                                  seed=s, **kw) for s in seeds]  # fmt: skip
                m = measure_seeds(seqs, "full", options=options, shuffles=shuffles)
                rows.append(_row(clip.stem, f"{size[0]}x{size[1]}", condition, m))
                log(f"# {clip.stem} {size[0]}x{size[1]} {condition}: {m['wall']:.1f} s a run")
        seqs = [_sequence(work, clip.stem, sizes[0], frames, mocap=clip, skeleton=skeleton, seed=s)
                for s in seeds]  # fmt: skip
        last = len(Sequence(seqs[0]).frames) - 1
        for name, (variant, direction) in COMPARISONS.items():
            start = last if direction == "backward" else None
            m = measure_seeds(seqs, "full", options={**(options or {}), **variant},
                              direction=direction, start=start, shuffles=shuffles)  # fmt: skip
            comparisons.append(_row(clip.stem, f"{sizes[0][0]}x{sizes[0][1]}", name, m))
            log(f"# {clip.stem} {name}: {m['wall']:.1f} s a run")
    return (
        _columns(["clip", "size", "condition"], seeds, shuffles),
        rows,
        _columns(["clip", "size", "variant"], seeds, shuffles),
        comparisons,
    )


def write_tables(tables: list[tuple[str, list, list]], markdown_path=None, csv_path=None) -> str:
    text = "\n\n".join(f"### {title}\n\n{markdown(cols, rows)}" for title, cols, rows in tables)
    if markdown_path:
        Path(markdown_path).write_text(text + "\n")
    if csv_path:
        with open(csv_path, "w", newline="") as f:
            w = csv.writer(f)
            for title, cols, rows in tables:
                w.writerow([title])
                w.writerows([cols] + rows)
    return text
