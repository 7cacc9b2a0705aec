"""Peak memory of `mjtrack run` against sequence length: prints a Markdown table.

    python tools/bench_memory.py                 # 300 and 3000 frames (synthesised, cached)
    python tools/bench_memory.py --frames 300,1000 --work /tmp/mjtrack-mem

Each run is a fresh process measured by /usr/bin/time -v (maximum resident set size); frames are
streamed from disk, so the peak should not grow with the length beyond the result arrays.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path


def peak_rss_mb(argv: list[str]) -> tuple[float, float]:
    t0 = time.perf_counter()
    out = subprocess.run(["/usr/bin/time", "-v", *argv], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"error: {' '.join(argv)} failed: {out.stderr.strip().splitlines()[-1]}")
    kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", out.stderr).group(1))
    return kb / 1024, wall


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", default="300,3000")
    p.add_argument("--work", type=Path, default=Path("/tmp/mjtrack-mem"))
    args = p.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in (int(x) for x in args.frames.split(",")):
        seq = args.work / f"walk{n}"
        if not (seq / "truth.npz").exists():
            subprocess.run([sys.executable, "-m", "mjtrack.cli", "synth", str(seq), "--frames",
                            str(n), "-q"], check=True, capture_output=True)  # fmt: skip
        mb, wall = peak_rss_mb([sys.executable, "-m", "mjtrack.cli", "run", str(seq), "-o",
                                str(args.work / f"r{n}.npz"), "-q"])  # fmt: skip
        rows.append((n, mb, wall, n / wall))
    print("| frames | peak RSS (MB) | wall (s) | frames/s overall |")
    print("|---|---|---|---|")
    for n, mb, wall, fps in rows:
        print(f"| {n} | {mb:.0f} | {wall:.1f} | {fps:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
