"""The person's pixels in a fixed-camera sequence: a background model and foreground masks.

The background is the per-pixel median of frames spread over the sequence (a person who moves
is somewhere else in most of them); a pixel is foreground where a frame differs from it by more
than a threshold tied to the background's own noise, unless it is the background in shadow:
somewhat darker, of the same chromaticity (the test of Horprasert et al. 1999 and Cucchiara et
al. 2003, in its simplest form). Masks are cleaned with a morphological opening and closing and
kept to their large connected parts.
"""

from __future__ import annotations

import dataclasses
import functools

import cv2
import numpy as np

from .errors import MjtrackError
from .overlay import outline_mask


@dataclasses.dataclass(frozen=True)
class Background:
    """A median background image (H, W, 3) float32 and the noise level of its frames."""

    image: np.ndarray
    noise: float

    @classmethod
    def from_frames(cls, read, indices, *, samples: int = 40) -> Background:
        """The median of up to ``samples`` frames spread over ``indices``.

        Parameters
        ----------
        read : callable
            Frame index to an RGB (or grey) image array.
        indices : sequence of int
            The frames of the sequence.
        """
        indices = list(indices)
        if len(indices) < 3:
            raise MjtrackError("a background model needs at least 3 frames")
        picks = np.unique(np.linspace(0, len(indices) - 1, min(samples, len(indices))).astype(int))
        frames = [np.asarray(read(indices[i])) for i in picks]
        if all(f.dtype == np.uint8 for f in frames):
            image, noise = _median_uint8(frames)
        else:
            stack = np.stack([float_rgb(f) for f in frames])
            image = np.median(stack, axis=0).astype(np.float32)
            # The background's noise: the median absolute deviation about the median.
            noise = float(1.4826 * np.median(np.abs(stack - image[None]).max(axis=3)))
        return cls(image, max(noise, 1.0))

    def mask(
        self,
        frame: np.ndarray,
        *,
        k: float = 6.0,
        min_area: float = 0.002,
        shadow: tuple[float, float] = (0.65, 0.96),
        chroma: float = 0.025,
    ) -> np.ndarray:
        """Foreground (H, W) bool of one frame.

        Parameters
        ----------
        k : float
            A pixel is foreground where some channel differs by more than ``k`` times the noise
            (and at least 6 grey levels).
        min_area : float
            Connected parts smaller than this fraction of the image are dropped.
        shadow : (low, high)
            A pixel whose brightness is this fraction of the background's, with the same
            chromaticity (within ``chroma``), is background in shadow; ``None`` for no test.
        """
        rgb = np.ascontiguousarray(float_rgb(frame))
        d = cv2.absdiff(rgb, self.image)
        fg = np.maximum(np.maximum(d[..., 0], d[..., 1]), d[..., 2]) > max(k * self.noise, 6.0)
        if shadow is not None and fg.any():
            # The shadow test, on the foreground's pixels only (a small part of the frame).
            idx = np.flatnonzero(fg)
            px = rgb.reshape(-1, 3)[idx]
            bg = self.image.reshape(-1, 3)[idx]
            total, bg_total = px.sum(axis=1) + 1e-3, bg.sum(axis=1) + 1e-3
            ratio = total / bg_total
            shift = np.abs(px / total[:, None] - bg / bg_total[:, None]).max(axis=1)
            dim = (ratio > shadow[0]) & (ratio < shadow[1]) & (shift < chroma)
            if dim.any():
                grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
                same = self._same_texture(grey).reshape(-1)[idx]
                fg.reshape(-1)[idx[dim & same]] = False
        fg = fg.astype(np.uint8)
        # The opening removes specks but must keep limbs a few pixels wide: its size grows
        # with the image (3 pixels at 320x240, 5 at 720p).
        size = max(3, int(round(min(fg.shape) / 150)) | 1)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
        fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, kernel)
        fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, kernel, iterations=2)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(fg, connectivity=8)
        keep = np.zeros(n, bool)
        keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= min_area * fg.size
        return keep[labels]

    @functools.cached_property
    def _grey_windows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The background in grey, its local means and variances (see _same_texture)."""
        b = cv2.cvtColor(np.ascontiguousarray(self.image), cv2.COLOR_RGB2GRAY)
        mb = self._box(b)
        return b, mb, np.maximum(self._box(b * b) - mb * mb, 0)

    def _box(self, x: np.ndarray) -> np.ndarray:
        size = max(5, int(round(min(x.shape) / 60)) | 1)
        return cv2.boxFilter(x, cv2.CV_32F, (size, size))

    def _same_texture(self, grey: np.ndarray) -> np.ndarray:
        """Where a frame's local pattern is the background's (a shadow keeps the texture it
        falls on; a person in front hides it): normalised correlation of windows a little
        wider than the opening, or both windows flat."""
        b, mb, vb = self._grey_windows
        mg = self._box(grey)
        vg = np.maximum(self._box(grey * grey) - mg * mg, 0)
        ncc = (self._box(grey * b) - mg * mb) / np.sqrt(vg * vb + 1e-6)
        flat = (2 * self.noise) ** 2
        # A flat window stays flat in shadow, with its variance scaled by the dimming.
        return (ncc > 0.5) | ((vb < flat) & (vg < flat))


def _median_uint8(frames: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """:meth:`Background.from_frames`'s median image and noise of 8-bit frames, the same
    numbers as ``np.median`` gives on their floats, in integer arithmetic: a partial sort of
    each pixel's samples, and a histogram for the deviations' median (the shared 720p walk's
    40 frames: 2.6 s instead of 6.2).

    The two middle samples a and b (equal for an odd count) give the median (a + b) / 2, and
    each deviation |x - (a + b) / 2| is a whole number of halves, 0 to 510."""
    stack = np.stack([_as_rgb(f) for f in frames], axis=-1)  # (H, W, 3, n): samples last
    n = stack.shape[-1]
    lo, hi = (n - 1) // 2, n // 2
    part = np.partition(stack, (lo, hi), axis=-1)
    twice = part[..., lo].astype(np.int16) + part[..., hi]  # 2 x the median
    image = (twice / np.float32(2)).astype(np.float32)
    dev2 = np.abs(2 * stack.astype(np.int16) - twice[..., None]).max(axis=2)  # (H, W, n)
    counts = np.cumsum(np.bincount(dev2.ravel(), minlength=511))
    total = int(counts[-1])
    a, b = np.searchsorted(counts, [(total - 1) // 2 + 1, total // 2 + 1])
    mad = np.float32((int(a) + int(b)) / 4)  # the middle two deviations' mean, in grey levels
    return image, float(1.4826 * mad)


def _as_rgb(image: np.ndarray) -> np.ndarray:
    """A frame (H, W), (H, W, 3) or (H, W, 4) as RGB (H, W, 3), of its own dtype."""
    if image.ndim == 2:
        return np.repeat(image[..., None], 3, axis=2)
    return image[..., :3]


def float_rgb(image: np.ndarray) -> np.ndarray:
    """An image (H, W, 3) float32 in 0-255 from RGB, RGBA or grey frames, 8 or 16 bit."""
    a = np.asarray(image)
    if a.dtype == np.uint16:
        a = a / 257.0
    return _as_rgb(a.astype(np.float32))


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two masks (1 where both are empty)."""
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0


def outline_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance (pixels) between the outlines of masks ``a`` and ``b`` (H, W), both ways.

    Each outline pixel (a mask pixel with a 4-neighbour outside it, as
    :func:`overlay.outline_mask` draws it; the image's edge is not an outline) is taken at its
    distance to the other mask's outline; the mean over both outlines. 0 for equal masks, NaN where
    either is empty. Unlike the IoU's loss, it does not shrink as the person grows: a disc
    grown by k pixels is k pixels away at any radius.
    """
    if not a.any() or not b.any():
        return float("nan")
    la, lb = (outline_mask(np.where(m, 0, -1)) for m in (a, b))
    to_a = cv2.distanceTransform((~la).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    to_b = cv2.distanceTransform((~lb).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return float((to_b[la].sum() + to_a[lb].sum()) / (la.sum() + lb.sum()))


#: The 4-neighbourhood, as OpenCV's structuring element.
_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)


def pixel_cost(mask: np.ndarray) -> float:
    """What a pixel of outline error all round costs in IoU for ``mask`` (H, W): 1 less the
    IoU of the mask with itself grown by a pixel (NaN where empty). A small person's IoU
    falls fast: the shared run's masks (185 pixels tall) lose about 0.09 a pixel, the
    walk's (376 tall) 0.04."""
    if not mask.any():
        return float("nan")
    grown = cv2.dilate(mask.astype(np.uint8), _CROSS).astype(bool)
    return 1.0 - iou(mask, grown)


#: How much of the person a frame shows (:class:`SilhouetteScores` ``view``).
OUT_OF_VIEW, PARTLY_IN_VIEW, IN_VIEW = 0, 1, 2


@dataclasses.dataclass(frozen=True)
class SilhouetteScores:
    """Per-frame silhouette IoU of a result.

    Attributes
    ----------
    frames : (T,) ndarray of int
    iou : (T,) ndarray
        IoU of the model's silhouette with the person's pixels (1 where both are empty).
    view : (T,) ndarray of int
        IN_VIEW where the person shows whole, PARTLY_IN_VIEW where their pixels touch the
        image's edge, OUT_OF_VIEW where there are none.
    outline : (T,) ndarray
        Mean distance between the two outlines, pixels (:func:`outline_distance`; NaN where
        either silhouette is empty).
    pixel_cost : (T,) ndarray
        The IoU a pixel of outline error all round costs at the person's size in the frame
        (:func:`pixel_cost`; NaN where there is no person).
    """

    frames: np.ndarray
    iou: np.ndarray
    view: np.ndarray
    outline: np.ndarray
    pixel_cost: np.ndarray

    def csv(self) -> str:
        """One line per frame: ``frame,iou,view,outline_px`` (view: "in", "partly" or "out";
        outline_px empty where either silhouette is)."""
        names = {IN_VIEW: "in", PARTLY_IN_VIEW: "partly", OUT_OF_VIEW: "out"}
        lines = ["frame,iou,view,outline_px"] + [
            f"{int(f)},{u:.4f},{names[int(v)]},{'' if np.isnan(d) else f'{d:.2f}'}"
            for f, u, v, d in zip(self.frames, self.iou, self.view, self.outline, strict=True)
        ]
        return "\n".join(lines) + "\n"

    def summary(self) -> str:
        """What ``mjtrack iou`` prints."""
        lines = []
        whole = self.view == IN_VIEW
        if whole.any():
            f, u = self.frames[whole], self.iou[whole]
            low = f[u < 0.6]
            d = self.outline[whole]
            lines += [
                f"person in view       {len(f)} frames ({f[0]} to {f[-1]})",
                f"silhouette IoU       mean {u.mean():.3f}, min {u.min():.3f} "
                f"(frame {int(f[np.argmin(u)])})",
                f"frames under 0.6     {len(low)}"
                + (f": {', '.join(map(str, low[:20]))}" if len(low) else ""),
            ]
            if np.isfinite(d).any():  # (NaN where the model is out of the image)
                lines.append(
                    f"outline distance     mean {np.nanmean(d):.2f} px, max {np.nanmax(d):.2f} "
                    f"(frame {int(f[np.nanargmax(d)])}); a pixel of it all round costs "
                    f"{np.median(self.pixel_cost[whole]):.3f} IoU here (median frame)"
                )
        else:
            lines.append("person in view       no frame shows the whole person")
        part = self.view == PARTLY_IN_VIEW
        if part.any():
            lines.append(f"partly in view       {int(part.sum())} frames, IoU mean "
                         f"{self.iou[part].mean():.3f}, min {self.iou[part].min():.3f}")  # fmt: skip
        lines.append(f"out of view          {int(np.sum(self.view == OUT_OF_VIEW))} frames")
        return "\n".join(lines)


def silhouette_iou(seq, result: dict, *, progress=None) -> SilhouetteScores:
    """Per-frame IoU of the result's projected model with the sequence's foreground.

    The foreground is the sequence's (:meth:`Sequence.masks`): the median background, for a
    fixed camera, or the learned person segmentation.
    """
    from .camera import Camera
    from .maps import RaycastMaps
    from .result import model_of

    if not seq.has_masks:
        raise MjtrackError(
            f"{seq.settings_path}: the camera moves; silhouette IoU needs a fixed one "
            '(or [sequence] foreground = "person")'
        )
    masks = seq.masks()
    model = model_of(result)
    maps = RaycastMaps(model)
    w, h = (int(v) for v in result["camera_size"])
    frames = np.asarray(result["frames"], dtype=np.int64)
    out, outline, cost = (np.empty(len(frames)) for _ in range(3))
    view = np.empty(len(frames), np.int64)
    for i, f in enumerate(frames):
        cam = Camera(
            w, h, float(result["camera_focal"]), result["camera_pos"][i], result["camera_rot"][i]
        )
        silhouette = maps(model.kinematics(result["qpos"][i]), cam).body >= 0
        mask = masks(int(f))
        out[i] = iou(silhouette, mask)
        outline[i] = outline_distance(silhouette, mask)
        cost[i] = pixel_cost(mask)
        edge = mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any()
        view[i] = OUT_OF_VIEW if not mask.any() else PARTLY_IN_VIEW if edge else IN_VIEW
        if progress is not None:
            progress(i + 1)
    return SilhouetteScores(frames, out, view, outline, cost)
