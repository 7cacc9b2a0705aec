"""Make the example outputs in renders/ (small files, shown in the README).

    python tools/make_renders.py

Synthesises a 90-frame walk, tracks it with the paper's six parameters and with all 27
(`full`), and keeps: the tracked outline over the frames (contact sheets), the re-animation of
the six-parameter result with the far side mirrored half a period (GIF), and a plot of the
series against the truth. Where the shared real clips (``../shared/data/video``) and MediaPipe
(``pip install -e '.[person]'``) are there, also tracks both clips from ``mjtrack init`` and
keeps their outline sheets; otherwise it says so and leaves those renders as they are.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import cv2

from mjtrack.cli import main as mjtrack

RENDERS = Path(__file__).resolve().parents[1] / "renders"
VIDEO = Path(__file__).resolve().parents[2] / "shared" / "data" / "video"
#: The shared real clips: (name in renders/, file, every how many frames on the sheet).
REAL = (("real_walk", "sports2d_demo4_walk_turn_back_side_view.mp4", 30),
        ("real_run", "sports2d_demo3_run_side_view.mp4", 3))  # fmt: skip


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
    real_clips()
    for p in sorted(RENDERS.iterdir()):
        print(f"{p.relative_to(RENDERS.parent)}  {p.stat().st_size / 1e3:.0f} kB")
    return 0


def real_clips() -> None:
    """The shared real clips from init's automatic start: the outline every few frames."""
    from mjtrack import person

    if not person.available() or not VIDEO.is_dir():
        print(f"real clips skipped: they need MediaPipe ({person.INSTALL_HINT}) and {VIDEO}")
        return
    for name, video, every in REAL:
        with tempfile.TemporaryDirectory() as tmp:
            seq = Path(tmp)
            (seq / video).symlink_to(VIDEO / video)
            run("init", str(seq))
            run("run", str(seq), "-q")
            sheet = seq / "sheet.png"
            run("overlay", str(seq), "--result", str(seq / "result.npz"), "-o",
                str(seq / "o.mp4"), "--sheet", str(sheet), "--every", str(every), "-q")  # fmt: skip
            image = cv2.imread(str(sheet))
            scale = 1200 / image.shape[1]  # (the walk's 720p frames make a large sheet)
            if scale < 1:
                image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
            cv2.imwrite(str(RENDERS / f"overlay_sheet_{name}.jpg"), image,
                        [cv2.IMWRITE_JPEG_QUALITY, 85])  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
