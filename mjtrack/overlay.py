"""The model's outline drawn over a frame (the paper's Figs. 6 and 7)."""

from __future__ import annotations

import numpy as np

from .camera import Camera
from .maps import RaycastMaps
from .model import BodyModel


def outline_mask(body: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels of the region map on the model's outline or between two parts."""
    edge = np.zeros(body.shape, bool)
    diff_v = body[1:] != body[:-1]
    diff_h = body[:, 1:] != body[:, :-1]
    edge[1:] |= diff_v & (body[1:] >= 0)
    edge[:-1] |= diff_v & (body[:-1] >= 0)
    edge[:, 1:] |= diff_h & (body[:, 1:] >= 0)
    edge[:, :-1] |= diff_h & (body[:, :-1] >= 0)
    return edge


#: The outline's colour (RGB) for each frame status; ``mjtrack plot`` marks the frames in
#: these colours too: a degraded frame orange, a lost one red.
STATUS_COLOURS = {"ok": (255, 255, 255), "degraded": (255, 165, 0), "lost": (255, 0, 0)}


def draw_outline(
    image: np.ndarray,
    model: BodyModel,
    qpos: np.ndarray,
    camera: Camera,
    *,
    colour=(255, 255, 255),
    bodies=None,
) -> np.ndarray:
    """An RGB copy of ``image`` with the outline of the model posed at ``qpos`` drawn on it.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) ndarray
        The frame (grey or RGB, 8 or 16 bit).
    model : BodyModel
    qpos : (nq,) ndarray
        The pose, rad and m.
    camera : Camera
    colour : RGB triple
    bodies : sequence of str, optional
        Draw only these parts (a result's tracked bodies); all by default.
    """
    img = np.asarray(image)
    if img.dtype == np.uint16:
        img = (img / 257).astype(np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    img = np.ascontiguousarray(img[..., :3]).copy()
    body = RaycastMaps(model)(model.kinematics(qpos), camera).body
    if bodies is not None:
        keep = [model.body_names.index(b) for b in bodies]
        body = np.where(np.isin(body, keep), body, -1)
    img[outline_mask(body)] = colour
    return img
