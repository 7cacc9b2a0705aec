"""Left-right symmetry of human motion: the gait period, and the mirror of one side's joints.

The paper's re-animation (Section 6.4) replays the tracked side's limbs on the other side,
shifted by half a period for walking and unshifted for standing up. The tracker uses the same
knowledge as a prior for limbs the camera does not see, and ``mjtrack animate`` to complete a
one-sided result.
"""

from __future__ import annotations

import numpy as np

from .body import far_side

#: gait_period takes the shortest lag whose autocorrelation peak is at least this fraction of
#: the highest peak's (not the highest: that is as often twice the period).
FUNDAMENTAL = 0.85


def gait_period(series: np.ndarray, *, min_lag: int, max_lag: int, threshold: float = 0.5):
    """The period of a roughly periodic series, by its autocorrelation, or None.

    Parameters
    ----------
    series : (T,) or (T, n) ndarray
        Samples at a fixed rate (columns are summed into one autocorrelation).
    min_lag, max_lag : int
        The range of periods to look in, samples.
    threshold : float
        The normalised autocorrelation the peak must reach.

    Returns
    -------
    float or None
        The period in samples (refined between samples by a parabola through the peak).
    """
    x = np.asarray(series, float)
    if x.ndim == 1:
        x = x[:, None]
    T = len(x)
    max_lag = min(max_lag, int(T / 1.2))
    if max_lag <= min_lag + 1:
        return None
    x = x - x.mean(axis=0)
    energy = float(np.sum(x * x))
    if energy <= 1e-12:
        return None
    lags = np.arange(min_lag - 1, max_lag + 2)
    ac = np.array([np.sum(x[lag:] * x[: T - lag]) / energy * T / (T - lag) for lag in lags])
    # The peaks inside the range (a lag at its ends may be on a slope); of those that reach
    # the threshold, the shortest within FUNDAMENTAL of the highest: a periodic series peaks
    # again at twice its period, as high give or take noise, and the longer lags' fewer
    # products make their peaks the noisier.
    inner = ac[1:-1]
    peaks = [
        i for i in range(1, len(inner) - 1)
        if inner[i] >= max(inner[i - 1], inner[i + 1], threshold)
    ]  # fmt: skip
    if not peaks:
        return None
    top = max(inner[i] for i in peaks)
    i = next(i for i in peaks if inner[i] >= FUNDAMENTAL * top)
    a, b, c = ac[i], ac[i + 1], ac[i + 2]
    denom = a - 2 * b + c
    shift = 0.5 * (a - c) / denom if abs(denom) > 1e-12 else 0.0
    return float(lags[i + 1] + np.clip(shift, -0.5, 0.5))


def joint_pairs(joint_names, near: str) -> list[tuple[str, str]]:
    """(far joint, near joint) pairs of the two sides, e.g. ("left_knee", "right_knee")."""
    far = far_side(near)
    names = set(joint_names)
    return [
        (n, near + n[len(far) :])
        for n in joint_names
        if n.startswith(f"{far}_") and near + n[len(far) :] in names
    ]


def shifted(series: np.ndarray, t: float) -> np.ndarray:
    """Linear interpolation of a (T, ...) series at fractional index ``t`` (clamped)."""
    t = float(np.clip(t, 0, len(series) - 1))
    i = min(int(t), len(series) - 2) if len(series) > 1 else 0
    f = t - i
    if len(series) == 1:
        return series[0]
    return (1 - f) * series[i] + f * series[i + 1]


MIRROR_MODES = ("auto", "half-period", "copy", "none")
#: Below this mean horizontal root speed (m/s) a body stays in place (see :func:`in_place`).
IN_PLACE_SPEED = 0.3


def in_place(root_xy: np.ndarray, fps: float) -> bool:
    """Whether a body stays in place (stands up, squats, jumps) rather than walks or runs.

    Such a body moves its two sides alike, where a walker moves them half a period apart: the
    choice ``mirror = "auto"`` makes.

    Parameters
    ----------
    root_xy : (T, 2) ndarray
        The root's horizontal position, m.
    fps : float
    """
    if len(root_xy) < 2:
        return True
    path = np.linalg.norm(np.diff(root_xy, axis=0), axis=1).sum()
    return bool(path * fps / (len(root_xy) - 1) < IN_PLACE_SPEED)


def complete_sides(
    joint_names, qpos_adr, qpos: np.ndarray, estimated, near: str, mode: str, fps: float
) -> tuple[np.ndarray, str, float | None]:
    """Fill the far side's joints that were not estimated from the near side's (Section 6.4).

    Parameters
    ----------
    joint_names : sequence of str
    qpos_adr : mapping of joint name to its qpos index
    qpos : (T, nq) ndarray
        The series, rad and m.
    estimated : collection of str
        Joints whose values were estimated (these are kept).
    near : {"left", "right"}
        The tracked (camera) side.
    mode : {"auto", "half-period", "copy", "none"}
        "half-period": the far side replays the near side half a gait period later (walking);
        "copy": it moves alike (standing up); "auto": copy when the body stays in place
        (:func:`in_place`), else half-period when the near side's series is periodic, else
        copy.
    fps : float

    Returns
    -------
    qpos : (T, nq) ndarray
        The completed series.
    mode : str
        The mode used ("half-period", "copy" or "none").
    period : float or None
        The gait period, s, when half-period.
    """
    if mode not in MIRROR_MODES:
        from .errors import unknown_name

        raise unknown_name("mirror mode", mode, MIRROR_MODES, where="--mirror")
    out = np.array(qpos, float, copy=True)
    pairs = [
        (f, n) for f, n in joint_pairs(joint_names, near) if f not in estimated and n in estimated
    ]
    if mode == "none" or not pairs:
        return out, "none", None
    near_series = out[:, [qpos_adr[n] for _, n in pairs]]
    period = None
    root = [qpos_adr[n] for n in ("root_x", "root_y") if n in qpos_adr]
    if mode == "auto" and len(root) == 2 and in_place(out[:, root], fps):
        mode = "copy"
    if mode in ("auto", "half-period"):
        period = gait_period(near_series, min_lag=max(2, int(0.4 * fps)), max_lag=int(2.5 * fps))
        if period is None and mode == "half-period":
            from .errors import MjtrackError

            raise MjtrackError("--mirror half-period: the tracked limbs' motion shows no period")
    used = "half-period" if period else "copy"
    T = len(out)
    for far, near_name in pairs:
        src = out[:, qpos_adr[near_name]]
        if used == "copy":
            out[:, qpos_adr[far]] = src
        else:
            # far(t) = near(t - P/2), reaching half a period the other way at the start.
            t = np.arange(T, dtype=float)
            lagged = np.where(t - period / 2 >= 0, t - period / 2, t + period / 2)
            out[:, qpos_adr[far]] = np.interp(lagged, np.arange(T), src)
    return out, used, (period / fps if period else None)
