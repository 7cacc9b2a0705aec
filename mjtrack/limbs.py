"""The limb lengths: fitted to the person from the first frames tracked.

A body 5% longer in the limbs than the model (the bench's "limbs +5%" rows) costs the
tracker 10 to 15 mm MPJPE: the model's knees and elbows sit short of the person's, and the
rows near them pull the pose to make up. The settings give a height; the limbs of the person
of that height are seldom the average's.

The tracker's own brightness residual tells the lengths apart once the limbs have moved a
while: the model's points then follow the person's surface only with the person's lengths.
Over a window of the first ``[track] fit_limbs`` frames (45 by default) the mean residual
of the CMU walk rendered 5% longer is 2.69 / 2.48 / 2.86 grey levels at limbs x1.00 / x1.05
/ x1.10, and of the walk at its own lengths 2.68 / 2.48 / 2.81 at x0.95 / x1.00 / x1.05.
Over 20 frames it is not yet a guide: the walk at its own lengths came out lowest at x0.95
(a shorter model shows fewer pixels near its outline, where the residual is high), hence
MIN_FRAMES. :func:`fit_limb_scale` tracks the window at scales a ``step`` apart until one
is lower than both its neighbours and puts a parabola through the three; where that is the
settings' own lengths, they stand.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

#: The least window, frames, that the fit takes (see the module's docstring).
MIN_FRAMES = 30
#: The scales tried, a step apart from 1, and how far they may go.
STEP = 0.05
LOWEST, HIGHEST = 0.8, 1.25


@dataclasses.dataclass(frozen=True)
class LimbFit:
    """A fitted limb scale.

    Attributes
    ----------
    scale : float
        The limb lengths (upper arm, forearm, hand, thigh, shin) as a factor of the settings'
        body's.
    tried : tuple of (float, float)
        Each scale tracked and its cost (the window's mean residual, grey levels), by scale.
    frames : int
        The frames of the window.
    seconds : float
        The time the fit took, s.
    """

    scale: float
    tried: tuple
    frames: int
    seconds: float = 0.0

    def summary(self) -> str:
        costs = ", ".join(f"x{s:.2f} {c:.3f}" for s, c in self.tried)
        return (f"x{self.scale:.3f} of the settings' body, fitted over {self.frames} frames "
                f"in {self.seconds:.1f} s (mean residual {costs} grey levels)")  # fmt: skip


def fit_limb_scale(cost: Callable[[float], float], frames: int, *, step: float = STEP,
                   lowest: float = LOWEST, highest: float = HIGHEST) -> LimbFit:  # fmt: skip
    """The limb scale of least ``cost``.

    Parameters
    ----------
    cost : callable
        Tracks the window with the limbs scaled by its argument and returns the mean residual
        (grey levels; non-finite where tracking failed: taken as the worst).
    frames : int
        The window's length, frames (for the record).
    step : float
        The spacing of the scales tried: 1 - step, 1, 1 + step, then onwards from the lowest
        end while it stays lowest, within [lowest, highest].

    Returns
    -------
    LimbFit
        The vertex of the parabola through the lowest scale and its two neighbours (within half
        a step of the lowest); the lowest itself where it is at a bound; 1 where 1 is the
        lowest.
    """
    tried: dict[int, float] = {}  # scale in steps from 1 -> cost

    def at(n: int) -> float:
        if n not in tried:
            c = float(cost(round(1.0 + n * step, 6)))
            tried[n] = c if math.isfinite(c) else math.inf
        return tried[n]

    lo_n = math.ceil((lowest - 1.0) / step - 1e-9)
    hi_n = math.floor((highest - 1.0) / step + 1e-9)
    for n in (-1, 0, 1):
        if lo_n <= n <= hi_n:
            at(n)
    while True:
        best = min(tried, key=lambda n: (tried[n], abs(n)))
        nxt = best - 1 if best == min(tried) else best + 1 if best == max(tried) else None
        if nxt is None or not lo_n <= nxt <= hi_n:
            break
        at(nxt)
    scale = 1.0 + best * step
    c0, c1, c2 = tried.get(best - 1), tried[best], tried.get(best + 1)
    # The settings' lengths stand where they fit better than a step shorter and longer: there
    # the parabola is too shallow to place its vertex more closely than the shorter model's
    # bias. (Refined there too, the walks at their own lengths came out at x0.991 to x0.995;
    # the procedural suite, `full`, seeds 0-3 at two row shuffles, went from 44.0 to 48.4 mm
    # summed over its 8 rows, and the mocap rows at their own lengths from 9.7 to 11.9 mm on
    # the CMU jump and from 20.5 to 24.6 on the HDM05 squat, at 320x240.)
    if best != 0 and c0 is not None and c2 is not None and math.isfinite(c0 + c2):
        curve = c0 - 2.0 * c1 + c2
        if curve > 0:
            scale += step * max(-0.5, min(0.5, (c0 - c2) / (2.0 * curve)))
    scales = sorted(tried)
    return LimbFit(round(scale, 4), tuple((1.0 + n * step, tried[n]) for n in scales), frames)
