"""Make the example outputs in renders/ (small files, shown in the README).

    python tools/make_renders.py

Runs the demo (a synthetic walk, tracked with the paper's six parameters, and with `full`) in a
scratch folder and keeps its contact sheets of the tracked outline.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import cv2

from mjtrack.cli import main as mjtrack

RENDERS = Path(__file__).resolve().parents[1] / "renders"


def main() -> int:
    RENDERS.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for params in ("walk", "full"):
            out = Path(tmp) / params
            status = mjtrack(
                ["demo", "--out", str(out), "--frames", "90", "--params", params, "-q"]
            )
            if status:
                return status
            img = cv2.imread(str(out / "overlay_sheet.png"))
            cv2.imwrite(str(RENDERS / f"demo_{params}_overlay_sheet.jpg"), img,
                        [cv2.IMWRITE_JPEG_QUALITY, 85])  # fmt: skip
    for p in sorted(RENDERS.iterdir()):
        print(f"{p.relative_to(RENDERS.parent)}  {p.stat().st_size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
