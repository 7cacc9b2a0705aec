"""Make the example outputs in renders/ (small files, shown in the README).

    python tools/make_renders.py

Synthesises a 90-frame walk, tracks it with the paper's six parameters and with all 27
(`full`), and keeps: the tracked outline over the frames (contact sheets), the re-animation of
the six-parameter result with the far side mirrored half a period (GIF), and a plot of the
series against the truth.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import cv2

from mjtrack.cli import main as mjtrack

RENDERS = Path(__file__).resolve().parents[1] / "renders"


def run(*argv: str) -> None:
    status = mjtrack(list(argv))
    if status:
        raise SystemExit(status)


def to_jpeg(png: Path, out: Path) -> None:
    cv2.imwrite(str(out), cv2.imread(str(png)), [cv2.IMWRITE_JPEG_QUALITY, 85])


def main() -> int:
    RENDERS.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        seq = Path(tmp) / "walk"
        run("synth", str(seq), "--motion", "walk", "--frames", "90", "-q")
        for params in ("walk", "full"):
            result = Path(tmp) / f"{params}.npz"
            run("run", str(seq), "-o", str(result), "--params", params, "-q")
            sheet = Path(tmp) / f"{params}_sheet.png"
            run("overlay", str(seq), "--result", str(result), "-o", str(Path(tmp) / "o.mp4"),
                "--sheet", str(sheet), "--every", "15", "-q")  # fmt: skip
            to_jpeg(sheet, RENDERS / f"overlay_sheet_{params}.jpg")
        result = Path(tmp) / "walk.npz"
        run("animate", str(result), "-o", str(RENDERS / "animation.gif"), "--size", "240x180", "-q")
        run("plot", str(result), "-o", str(RENDERS / "plot.png"), "--truth", str(seq / "truth.npz"),
            "--size", "1000x750")  # fmt: skip
    for p in sorted(RENDERS.iterdir()):
        print(f"{p.relative_to(RENDERS.parent)}  {p.stat().st_size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
