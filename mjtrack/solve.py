"""The least-squares step: row weights, the prior toward the prediction, the condition number.

The step ``s`` minimises ``sum_i w_i (a_i s + rho_i)^2 + sum_j c_j (d_j + s_j)^2`` where rho is
the brightness difference at the current estimate and d the current offset from the prediction:
the paper's regularised normal equations (29, 30), with ``W^T W = diag(c)``, written for an
iterated estimate. Row weights combine the equalised constraints (5.1) and robust (Huber) weights.
"""

from __future__ import annotations

import numpy as np

#: MAD to standard deviation for Gaussian noise.
_MAD = 1.4826


def robust_scale(residual: np.ndarray, floor: float = 0.5) -> float:
    """A robust standard deviation of the residuals (median absolute deviation), at least floor."""
    if residual.size == 0:
        return floor
    return max(_MAD * float(np.median(np.abs(residual - np.median(residual)))), floor)


def huber_weights(residual: np.ndarray, scale: float, k: float = 1.345) -> np.ndarray:
    """Huber IRLS weights: 1 within ``k * scale``, falling as 1/|r| beyond."""
    if k <= 0:
        return np.ones_like(residual)
    a = np.abs(residual) / (k * scale)
    return np.where(a <= 1.0, 1.0, 1.0 / np.maximum(a, 1e-12))


def equalising_weights(groups: np.ndarray) -> np.ndarray:
    """Row weights that give every group (body) the same total weight, mean weight 1 (5.1)."""
    _, inverse, counts = np.unique(groups, return_inverse=True, return_counts=True)
    w = 1.0 / counts[inverse]
    return w * (len(w) / w.sum())


def solve_step(
    A: np.ndarray,
    rho: np.ndarray,
    w: np.ndarray,
    H: np.ndarray,
    g: np.ndarray,
    free: np.ndarray | None = None,
) -> np.ndarray:
    """The regularised Gauss-Newton step.

    Minimises ``sum_i w_i (a_i s + rho_i)^2 + E(s)`` where the prior energy ``E`` has Hessian
    ``2 H`` and gradient ``2 g`` at s = 0.

    Parameters
    ----------
    A : (N, k) ndarray
        Rows G J.
    rho : (N,) ndarray
        Brightness differences E(t+1) at the moved point minus E(t) at the pixel.
    w : (N,) ndarray
        Row weights (the square of the paper's H).
    H : (k, k) ndarray
        Prior Hessian (half): for the prior toward the prediction ``diag(lambda / sigma)^2``.
    g : (k,) ndarray
        Prior half-gradient at the current estimate.
    free : (k,) ndarray of bool, optional
        Parameters allowed to change; the others keep a zero step.

    Returns
    -------
    (k,) ndarray
        The step s.
    """
    k = A.shape[1]
    s = np.zeros(k)
    idx = np.arange(k) if free is None else np.flatnonzero(free)
    if idx.size == 0:
        return s
    Af = A if free is None else A[:, idx]
    Aw = Af * w[:, None]
    N = Af.T @ Aw + (H if free is None else H[np.ix_(idx, idx)])
    rhs = -(Aw.T @ rho) - g[idx]
    # A tiny ridge keeps parameters with no support (hidden parts, zero prior) at zero step.
    N.flat[:: len(idx) + 1] += 1e-9 * (np.trace(N) / len(idx) + 1e-12)
    try:
        s[idx] = np.linalg.solve(N, rhs)
    except np.linalg.LinAlgError:
        s[idx] = np.linalg.lstsq(N, rhs, rcond=1e-12)[0]
    return s


def bounded_step(
    A: np.ndarray,
    rho: np.ndarray,
    w: np.ndarray,
    H: np.ndarray,
    g: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    free: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`solve_step` with ``lo <= s <= hi`` (k,), the joint ranges as bounds on the step.

    An active set, as an inverse-kinematics solver keeps its joint limits (mink's
    ``ConfigurationLimit``): the parameters whose step passes a bound are held at it and the
    others solved again with them fixed, until none passes. The rest then make up for a joint
    held at its limit, which clipping the unbounded step afterwards would not.

    Returns
    -------
    s : (k,) ndarray
        The step.
    excess : (k,) ndarray
        How far past its bounds the unbounded step went (rad or m; 0 within them): how hard
        the rows push against a limit.
    """
    k = A.shape[1]
    free = np.ones(k, bool) if free is None else np.asarray(free, bool)
    s = solve_step(A, rho, w, H, g, free)
    excess = np.maximum(0.0, np.maximum(lo - s, s - hi))
    held = np.zeros(k, bool)
    for _ in range(k):
        out = free & ~held & ((s < lo) | (s > hi))
        if not out.any():
            break
        held |= out
        fixed = np.where(held, np.clip(s, lo, hi), 0.0)
        s = solve_step(A, rho + A @ fixed, w, H, g + H @ fixed, free & ~held) + fixed
    return s, excess


def condition_number(A: np.ndarray, w: np.ndarray, scale: np.ndarray) -> tuple[float, np.ndarray]:
    """Condition number of the weighted rows with parameters scaled by their expected size.

    Parameters
    ----------
    A : (N, k) ndarray
    w : (N,) ndarray
        Row weights.
    scale : (k,) ndarray
        Expected size of each parameter (sigma), so rotations and translations compare.

    Returns
    -------
    cond : float
        Ratio of the largest to the smallest singular value (inf if rank deficient).
    weakest : (k,) ndarray
        Unit direction of the smallest singular value: which parameters are redundant.
    """
    B = A * np.sqrt(w)[:, None] * scale[None, :]
    evals, evecs = np.linalg.eigh(B.T @ B)
    lo, hi = max(evals[0], 0.0), evals[-1]
    cond = float(np.sqrt(hi / lo)) if lo > 0 and hi > 0 else float("inf")
    return cond, evecs[:, 0]
