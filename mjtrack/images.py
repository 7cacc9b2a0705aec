"""Images: grey conversion, smoothing scaled to the limbs, gradients, sub-pixel sampling."""

from __future__ import annotations

import cv2
import numpy as np

from .errors import MjtrackError


def to_gray(image: np.ndarray, *, where: str = "image") -> np.ndarray:
    """Grey levels (H, W) float32 in [0, 255] from a grey, RGB or RGBA image of 8 or 16 bits.

    Parameters
    ----------
    image : (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) ndarray
        uint8, uint16 or float (float is taken as [0, 1] if its maximum is at most 1).
    """
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.dtype == np.uint16:
        a = a.astype(np.float32) / 257.0
    elif a.dtype == np.uint8:
        a = a.astype(np.float32)
    elif np.issubdtype(a.dtype, np.floating):
        a = a.astype(np.float32)
        if a.size and np.nanmax(a) <= 1.0:
            a = a * 255.0
    else:
        raise MjtrackError(
            f"{where}: pixel type {a.dtype} is not supported (uint8, uint16 or float)"
        )
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = a[..., :3] @ np.array([0.299, 0.587, 0.114], np.float32)
    elif a.ndim != 2:
        raise MjtrackError(f"{where}: image of shape {a.shape} is not grey, RGB or RGBA")
    if not np.all(np.isfinite(a)):
        raise MjtrackError(f"{where}: image has non-finite pixel values")
    return np.ascontiguousarray(a, np.float32)


def smoothed_stack(gray: np.ndarray, sigma: float) -> np.ndarray:
    """The image smoothed by a Gaussian of ``sigma`` pixels and its x and y gradients.

    Returns
    -------
    (H, W, 3) ndarray of float32
        Channels: brightness E, dE/du and dE/dv (grey levels per pixel), central differences.
    """
    e = cv2.GaussianBlur(gray, (0, 0), sigma, borderType=cv2.BORDER_REFLECT) if sigma > 0 else gray
    e = np.asarray(e, np.float32)
    gx = cv2.Sobel(e, cv2.CV_32F, 1, 0, ksize=1, scale=0.5, borderType=cv2.BORDER_REFLECT)
    gy = cv2.Sobel(e, cv2.CV_32F, 0, 1, ksize=1, scale=0.5, borderType=cv2.BORDER_REFLECT)
    return cv2.merge([e, gx, gy])  # one interleaving pass (np.dstack takes twice as long)


#: The columns of bilinear's maps where it samples 2**15 points or more.
REMAP_COLUMNS = 1024


def bilinear(stack: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sample an (H, W, C) stack at sub-pixel points ``uv`` (N, 2) = (column, row).

    Returns
    -------
    values : (N, C) ndarray
        Bilinear samples; zero where not valid.
    valid : (N,) ndarray of bool
        True where the point lies inside the image (and is finite).
    """
    H, W = stack.shape[:2]
    u, v = uv[:, 0], uv[:, 1]
    # (A comparison with NaN is false: NaN points are not valid either.)
    valid = (u >= 0) & (v >= 0) & (u <= W - 1) & (v <= H - 1)
    every = bool(valid.all())
    n = len(u)
    # OpenCV's remap interpolates all channels in one pass (fixed-point weights, 1/32 pixel),
    # into maps of fewer than 2**15 rows: many points go in rows of REMAP_COLUMNS.
    cols = 1 if n < 2**15 else REMAP_COLUMNS
    pad = -n % cols
    mapx = (u if every else np.where(valid, u, 0.0)).astype(np.float32)
    mapy = (v if every else np.where(valid, v, 0.0)).astype(np.float32)
    if pad:
        mapx, mapy = np.pad(mapx, (0, pad)), np.pad(mapy, (0, pad))
    out = cv2.remap(stack, mapx.reshape(-1, cols), mapy.reshape(-1, cols), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)  # fmt: skip
    out = out.reshape(n + pad, -1)[:n].astype(np.float64)
    if not every:
        out[~valid] = 0.0
    return out, valid
