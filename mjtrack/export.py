"""``mjtrack export``: a result as BVH (Blender, game engines) or CSV, optionally smoothed."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from .bvh import model_bvh
from .errors import MjtrackError
from .io import write_text
from .model import HINGE, BodyModel

FORMATS = ("bvh", "csv")


def savgol_coefficients(window: int, order: int) -> np.ndarray:
    """Savitzky-Golay smoothing weights (window,) for the centre of an odd window."""
    if window % 2 == 0 or window < 3:
        raise MjtrackError(f"--smooth: the window must be odd and at least 3, not {window}")
    if not 0 <= order < window:
        raise MjtrackError(f"--smooth: the polynomial order must be below the window ({window})")
    half = window // 2
    x = np.arange(-half, half + 1, dtype=float)
    V = np.vander(x, order + 1, increasing=True)
    return np.linalg.pinv(V)[0]


def smooth(series: np.ndarray, window: int = 9, order: int = 2) -> np.ndarray:
    """Savitzky-Golay filter along time of a (T, n) series; the ends fit their own polynomial."""
    series = np.asarray(series, float)
    T = len(series)
    if T < window:
        return series.copy()
    half = window // 2
    w = savgol_coefficients(window, order)
    out = np.empty_like(series)
    for j in range(series.shape[1]):
        out[half : T - half, j] = np.convolve(series[:, j], w[::-1], mode="valid")
    x = np.arange(window, dtype=float)
    for lo, idx in ((0, range(half)), (T - window, range(T - half, T))):
        fit = np.polynomial.polynomial.polyfit(x, series[lo : lo + window], order)
        for i in idx:
            out[i] = np.polynomial.polynomial.polyval(i - lo, fit)
    return out


def export(result: dict, out: str | Path, *, fmt: str | None = None, smooth_window: int = 0,
           mirror: str = "none") -> str:  # fmt: skip
    """Write the result's pose series as BVH or CSV; returns the format written.

    Parameters
    ----------
    result : dict
        A result file's arrays.
    out : path
        The file; its suffix gives the format unless ``fmt`` does.
    fmt : {"bvh", "csv"}, optional
    smooth_window : int
        Savitzky-Golay window in frames (odd); 0 for no smoothing.
    mirror : str
        Complete the untracked far side as ``mjtrack animate`` does ("none" by default).
    """
    out = Path(out)
    fmt = fmt or out.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise MjtrackError(f"{out}: export as .bvh or .csv (or give --format), not {fmt!r}")
    model = BodyModel(str(result["model_xml"]), source="model_xml of the result")
    qpos = np.asarray(result["qpos"], float)
    if mirror != "none":
        from .animate import completed_series

        qpos, _, _ = completed_series(model, result, mirror)
    if smooth_window:
        qpos = smooth(qpos, smooth_window)
    fps = float(result["fps"])
    if fmt == "bvh":
        write_text(out, model_bvh(model, qpos, fps))
    else:
        write_text(out, series_csv(model, qpos, np.asarray(result["frames"]), fps))
    return fmt


def series_csv(model: BodyModel, qpos: np.ndarray, frames: np.ndarray, fps: float) -> str:
    """CSV: frame, time (s), then every joint (degrees for hinges, m for slides)."""
    m = model.model
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    kinds = [int(m.jnt_type[j]) for j in range(m.njnt)]
    header = ["frame", "time_s"] + [
        f"{n}_deg" if k == HINGE else f"{n}_m"
        for n, k in zip(model.joint_names, kinds, strict=True)
    ]
    w.writerow(header)
    for f, q in zip(frames, qpos, strict=True):
        vals = [math.degrees(q[m.jnt_qposadr[j]]) if kinds[j] == HINGE else q[m.jnt_qposadr[j]]
                for j in range(m.njnt)]  # fmt: skip
        w.writerow([int(f), f"{f / fps:.6f}"] + [f"{v:.6f}" for v in vals])
    return buf.getvalue()
