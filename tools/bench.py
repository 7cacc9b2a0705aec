"""Accuracy and speed of the tracker on the synthetic motions: prints a Markdown table.

For each motion, image size and profile: synthesise the sequence (cached in --work), track it,
compare with the truth, and time the stages. Medians are over the frames of one run, so the
figures of one table are comparable with each other.

    python tools/bench.py                      # 4 motions x 320x240, 640x480 x paper profile, full
    python tools/bench.py --frames 90 --sizes 320x240 --profiles paper
    python tools/bench.py --csv bench.csv --markdown bench.md
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from mjtrack.evaluate import evaluate
from mjtrack.motions import MOTIONS
from mjtrack.result import load_npz
from mjtrack.run import run_sequence
from mjtrack.sequence import Sequence
from mjtrack.synth import synthesise
from mjtrack.tracker import STAGES

COLUMNS = ["motion", "size", "profile", "params", "frames", "joint RMSE (deg)", "root (mm)",
           "MPJPE (mm)", "past 10 deg", "fps"] + [f"{s} (ms)" for s in STAGES]  # fmt: skip


def bench_one(work: Path, motion: str, size: tuple[int, int], profile: str, frames: int, options):
    seq_dir = work / f"{motion}_{size[0]}x{size[1]}_{frames}"
    if not (seq_dir / "truth.npz").exists():
        synthesise(seq_dir, motion=motion, width=size[0], height=size[1], frames=frames)
    seq = Sequence(seq_dir)
    params = seq.track_settings["params"] if profile == "paper" else profile
    t0 = time.perf_counter()
    res = run_sequence(seq, params=params, options=options)
    wall = time.perf_counter() - t0
    ev = evaluate(seq.model, res.arrays, load_npz(seq.truth_path(), "truth"))
    stage = np.median(res.arrays["stage_ms"][1:], axis=0)
    ms = res.arrays["ms"][1:]
    return [motion, f"{size[0]}x{size[1]}", params, len(res.params), ev.frames,
            f"{ev.joint_rmse:.2f}", f"{ev.root_error:.1f}", f"{ev.mpjpe:.1f}", len(ev.past_bound),
            f"{1000 / np.median(ms):.0f}"] + [f"{v:.2f}" for v in stage], wall  # fmt: skip


def markdown(rows) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--motions", default=",".join(MOTIONS))
    p.add_argument("--sizes", default="320x240,640x480")
    p.add_argument("--profiles", default="paper,full", help="paper (the motion's), full, side, ...")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--work", type=Path, default=Path("/tmp/mjtrack-bench"), help="sequence cache")
    p.add_argument("--option", action="append", default=[], help="tracker option key=value")
    p.add_argument("--csv", type=Path)
    p.add_argument("--markdown", type=Path)
    args = p.parse_args(argv)
    options = {}
    for kv in args.option:
        k, v = kv.split("=", 1)
        options[k] = {"true": True, "false": False}.get(v.lower(), None)
        if options[k] is None:
            options[k] = float(v) if "." in v or "e" in v else int(v)
    args.work.mkdir(parents=True, exist_ok=True)
    rows = []
    for motion in args.motions.split(","):
        for size in args.sizes.split(","):
            w, h = (int(x) for x in size.split("x"))
            for profile in args.profiles.split(","):
                row, wall = bench_one(args.work, motion, (w, h), profile, args.frames, options)
                rows.append(row)
                print(f"# {motion} {size} {profile}: {wall:.1f} s", file=sys.stderr)
    table = markdown(rows)
    print(table)
    if args.markdown:
        args.markdown.write_text(table + "\n")
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            csv.writer(f).writerows([COLUMNS] + rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
