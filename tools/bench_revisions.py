"""Speed of two git revisions on the same sequences, measured in one run: prints a Markdown table.

    python tools/bench_revisions.py 00d1a95 HEAD SEQ [SEQ ...]            # the profile `full`
    python tools/bench_revisions.py main HEAD SEQ --params walk --repeat 2

Each revision's package is exported (``git archive``) to a scratch folder, and each sequence is
tracked by one revision and then the other, one process at a time (with ``--repeat``, the order
alternates), so that both see the machine alike. A row gives frames per second at the median
frame and over all frames (the median of the repeats), their ratio, and whether the two
revisions gave the same poses bit for bit.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from mjtrack.result import throughput

ROOT = Path(__file__).resolve().parents[1]
EXPORTED = ("mjtrack", "mjcf", "pyproject.toml")


def export(revision: str, dest: Path) -> Path:
    """The package of ``revision`` in ``dest`` (``git archive`` of the repository's files)."""
    dest.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision, *EXPORTED],
                             capture_output=True)  # fmt: skip
    if archive.returncode != 0:
        raise SystemExit(f"error: git archive {revision}: {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    # Started in dest, Python imports dest's package ahead of an installed one: check that.
    where = subprocess.run([sys.executable, "-c", "import mjtrack; print(mjtrack.__file__)"],
                           cwd=dest, capture_output=True, text=True).stdout.strip()  # fmt: skip
    if not Path(where).is_relative_to(dest.resolve()):
        raise SystemExit(f"error: {revision}: Python imports mjtrack from {where}, not {dest}")
    return dest


def track(package: Path, seq: Path, params: str, out: Path) -> dict:
    """Track ``seq`` with the package in ``package`` (started there, so that it is the one
    imported); the frames per second and the poses."""
    argv = [sys.executable, "-m", "mjtrack.cli", "run", str(seq.resolve()), "--params", params,
            "-q", "-o", str(out)]  # fmt: skip
    done = subprocess.run(argv, cwd=package, capture_output=True, text=True)
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise SystemExit(f"error: {seq}: {package.name} failed: {tail}")
    with np.load(out) as r:
        ms, qpos = r["ms"], r["qpos"]
    return {"median": 1000.0 / float(np.median(ms)), "all": throughput(ms), "qpos": qpos}


def table(rows: list[dict], old: str, new: str) -> str:
    """The Markdown table of ``rows`` (sequence, each revision's figures, same)."""
    lines = [f"| sequence | {old} fps (median / all) | {new} fps (median / all) | "
             "ratio (all) | same poses |", "|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        a, b = r["old"], r["new"]
        lines.append(f"| {r['sequence']} | {a['median']:.1f} / {a['all']:.1f} | "
                     f"{b['median']:.1f} / {b['all']:.1f} | {b['all'] / a['all']:.2f} | "
                     f"{'yes' if r['same'] else 'no'} |")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("old", help="a git revision (the baseline)")
    p.add_argument("new", help="a git revision")
    p.add_argument("sequences", nargs="+", type=Path, help="sequence folders")
    p.add_argument("--params", default="full", help="a profile or a list of joints")
    p.add_argument("--repeat", type=int, default=1, help="runs of each revision per sequence")
    args = p.parse_args(argv)
    for seq in args.sequences:
        if not (seq / "sequence.toml").is_file():
            raise SystemExit(f"error: {seq}: not a sequence folder (no sequence.toml)")
    with tempfile.TemporaryDirectory(prefix="mjtrack-revs-") as tmp:
        tmp = Path(tmp)
        packages = {"old": export(args.old, tmp / "old"), "new": export(args.new, tmp / "new")}
        rows = []
        for seq in args.sequences:
            runs = {"old": [], "new": []}
            for i in range(args.repeat):
                for which in ("old", "new") if i % 2 == 0 else ("new", "old"):
                    out = tmp / f"{which}.npz"
                    runs[which].append(track(packages[which], seq, args.params, out))
                    print(f"# {seq.name} {getattr(args, which)}: "
                          f"{runs[which][-1]['all']:.1f} frames/s", file=sys.stderr)  # fmt: skip
            row = {"sequence": seq.name}
            for which, rs in runs.items():
                row[which] = {k: float(np.median([r[k] for r in rs])) for k in ("median", "all")}
            row["same"] = all(np.array_equal(a["qpos"], b["qpos"])
                              for a, b in zip(runs["old"], runs["new"], strict=True))  # fmt: skip
            rows.append(row)
    print(table(rows, args.old, args.new))
    return 0


if __name__ == "__main__":
    sys.exit(main())
