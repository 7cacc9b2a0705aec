"""Moving background beside the model: the rows it would drag.

A brightness row near the model's outline sees, through the smoothing, some of the background
beside the body. Where that background is still (a fixed camera, a plain scene), its
brightness does not change and the row still measures the body's motion. Where something
moves behind the person (a door, a passer-by, the bench's cluttered background), the row
measures that motion as well, and the model follows it: on the CMU jump with a textured board
passing behind the person (320x240), the arms swung up by 105 degrees and the root slid 0.3 m
along the line of sight as the board's edge crossed the back.

:func:`near_moving_background` finds the rows within reach of such a change: background
pixels (farther from the model than the body itself can have moved) whose brightness changes
between the two frames by more than still-scene noise.
"""

from __future__ import annotations

import cv2
import numpy as np

from .maps import Maps

#: Least change of smoothed brightness that counts as moving background, grey levels.
CHANGE_MIN = 4.0
#: ... and least multiple of the lower quartile of the change over the background near the
#: model: a change of the camera's gain, or flicker, raises every pixel alike, while a mover
#: behind the person may fill most of that background (so not the median).
CHANGE_QUARTILE = 4.0


def near_moving_background(
    uv: np.ndarray,
    maps: Maps,
    e0: np.ndarray,
    e1: np.ndarray,
    *,
    gap: float,
    reach: float,
    step: int = 1,
) -> np.ndarray:
    """Which pixels lie within reach of background that moves between two frames.

    Parameters
    ----------
    uv : (N, 2) ndarray
        Pixels (column, row) of the rows, in frame t.
    maps : Maps
        The model's region map in frame t.
    e0, e1 : (H, W) ndarray
        Frames t and t+1, smoothed (grey levels).
    gap : float
        Pixels nearer the model than this are not background: the body may have moved there
        (its predicted motion, and the smoothing's spread), pixels.
    reach : float
        A row is near moving background when such a pixel lies within ``gap + reach`` of it,
        pixels (about twice the smoothing sigma: how far the smoothing carries a change).
    step : int
        Look at every ``step``-th pixel of the images (they are smoothed: about half the
        sigma); the gap and the reach widen by ``step - 1`` for the coarser grid.

    Returns
    -------
    (N,) ndarray of bool
    """
    near = np.zeros(len(uv), bool)
    seen = maps.body >= 0
    rows, cols = np.flatnonzero(seen.any(axis=1)), np.flatnonzero(seen.any(axis=0))
    if len(rows) == 0 or len(uv) == 0:
        return near
    body = seen[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]  # the model's box on the grid
    h, w = body.shape
    H, W = e0.shape
    s = maps.stride
    # The pixel of the box's first grid point's corner.
    top, left = maps.v0 + rows[0] * s - s // 2, maps.u0 + cols[0] * s - s // 2
    margin = int(np.ceil(gap + reach)) + step
    y0, y1 = max(top - margin, 0), min(top + h * s + margin, H)
    x0, x1 = max(left - margin, 0), min(left + w * s + margin, W)
    if y1 <= y0 or x1 <= x0:
        return near
    # The crop's pixels (every step-th) and the grid point nearest each.
    ys, xs = np.arange(y0, y1, step), np.arange(x0, x1, step)
    gi = np.floor((ys - top) / s).astype(int)
    gj = np.floor((xs - left) / s).astype(int)
    oki, okj = (gi >= 0) & (gi < h), (gj >= 0) & (gj < w)
    model = np.zeros((len(ys), len(xs)), np.uint8)
    model[np.ix_(oki, okj)] = body[np.ix_(gi[oki], gj[okj])]
    away = cv2.distanceTransform(1 - model, cv2.DIST_L2, 3) * step > gap + step - 1
    if not away.any():
        return near
    change = np.abs(e1[y0:y1:step, x0:x1:step] - e0[y0:y1:step, x0:x1:step])
    threshold = max(CHANGE_MIN, CHANGE_QUARTILE * float(np.percentile(change[away], 25)))
    moving = away & (change > threshold)
    if not moving.any():
        return near
    dist = cv2.distanceTransform((~moving).astype(np.uint8), cv2.DIST_L2, 3) * step
    u = np.round((np.nan_to_num(uv[:, 0], nan=-1e9) - x0) / step)
    v = np.round((np.nan_to_num(uv[:, 1], nan=-1e9) - y0) / step)
    inside = (u >= 0) & (u < len(xs)) & (v >= 0) & (v < len(ys))
    near[inside] = dist[v[inside].astype(int), u[inside].astype(int)] <= gap + reach + step - 1
    return near
