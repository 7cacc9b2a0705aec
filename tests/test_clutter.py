"""Rows near moving background (mjtrack.clutter)."""

import cv2
import numpy as np

from mjtrack.clutter import near_moving_background
from mjtrack.maps import Maps

H, W = 120, 160


def _texture(seed: int, shape=(H, W)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.uniform(0, 255, shape).astype(np.float32), (0, 0), 2.0) * 3 - 255


def _person(stride: int = 1) -> tuple[Maps, np.ndarray]:
    """A 30 x 60 pixel 'body' at columns 60-89, rows 30-89, on a map grid of ``stride``."""
    mask = np.zeros((H, W), bool)
    mask[30:90, 60:90] = True
    u0 = v0 = stride // 2
    grid = mask[v0::stride, u0::stride]
    body = np.where(grid, 1, -1).astype(np.int16)
    depth = np.where(grid, 3.0, np.inf).astype(np.float32)
    return Maps(body, depth, u0, v0, stride), mask


def _rows() -> dict[str, np.ndarray]:
    """Pixels of the body: at its left and right edges, and in its middle."""
    v = np.arange(35, 85, 5, dtype=float)
    return {
        "left": np.stack([np.full_like(v, 61.0), v], axis=1),
        "middle": np.stack([np.full_like(v, 75.0), v], axis=1),
        "right": np.stack([np.full_like(v, 88.0), v], axis=1),
    }


def _frames(board_shift: int, *, noise: float = 0.0, gain: float = 0.0):
    """Frames t and t+1: a still textured scene and body, with a textured board to the right of
    the body (columns 92-131) that moves ``board_shift`` pixels between the frames."""
    _, mask = _person()
    scene, board = _texture(0), _texture(1, (H, W + 40))
    e = []
    for shift in (0, board_shift):
        img = scene.copy()
        img[20:100, 92:132] = board[20:100, 92 + shift : 132 + shift]
        img[mask] = _texture(2)[mask]
        e.append(img)
    rng = np.random.default_rng(3)
    e1 = e[1] + gain + rng.normal(0, noise, (H, W)).astype(np.float32)
    return [cv2.GaussianBlur(x, (0, 0), 1.5) for x in (e[0], e1)]


def test_rows_beside_a_moving_board_are_near_moving_background_and_the_others_are_not():
    e0, e1 = _frames(4)
    for stride, step in ((1, 1), (2, 1), (1, 2), (2, 3)):  # map grids, and image steps
        maps, _ = _person(stride)
        near = {k: near_moving_background(uv, maps, e0, e1, gap=2.0, reach=3.0, step=step)
                for k, uv in _rows().items()}  # fmt: skip
        assert near["right"].all(), (stride, step)
        assert not near["left"].any() and not near["middle"].any(), (stride, step)


def test_a_still_scene_has_no_moving_background_despite_noise_and_a_change_of_gain():
    maps, _ = _person()
    e0, e1 = _frames(0, noise=2.0, gain=12.0)
    for uv in _rows().values():
        assert not near_moving_background(uv, maps, e0, e1, gap=2.0, reach=3.0).any()


def test_a_change_within_the_gap_is_the_body_s_own_motion():
    """The board's left edge is 2 pixels from the body: within a gap of 12 pixels, only its
    far part counts, which is out of reach of the body's rows."""
    maps, _ = _person()
    e0, e1 = _frames(4)
    uv = _rows()["right"]
    assert near_moving_background(uv, maps, e0, e1, gap=2.0, reach=3.0).all()
    assert not near_moving_background(uv, maps, e0, e1, gap=45.0, reach=3.0).any()


def test_rows_off_the_image_or_at_nan_are_not_near_and_an_empty_map_gives_none():
    maps, _ = _person()
    e0, e1 = _frames(4)
    uv = np.array([[-5.0, 50.0], [np.nan, 50.0], [88.0, 500.0], [88.0, 50.0]])
    assert near_moving_background(uv, maps, e0, e1, gap=2.0, reach=3.0).tolist() == [
        False, False, False, True,
    ]  # fmt: skip
    empty = Maps(np.zeros((0, 0), np.int16), np.zeros((0, 0), np.float32))
    assert not near_moving_background(uv, empty, e0, e1, gap=2.0, reach=3.0).any()
