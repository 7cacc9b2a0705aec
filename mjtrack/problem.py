"""One frame pair's least-squares problem: the sample points, the rows of each smoothing
scale, the fixed inputs to the solve (with the priors' energy), and the residuals at an
estimate. The tracker (:mod:`mjtrack.tracker`) builds them each frame and solves them.
"""

from __future__ import annotations

import dataclasses
import functools

import mujoco
import numpy as np

from .camera import Camera
from .jacobian import group_rows, group_slices


@dataclasses.dataclass
class Samples:
    uv: np.ndarray  # (N, 2) pixel positions in the image the templates come from
    bodies: np.ndarray  # (N,) body ids
    local: np.ndarray  # (N, 3) positions in their body frames
    groups: np.ndarray  # (N,) equalisation groups
    depth: np.ndarray  # (N,) camera depth in frame t, m
    kind: np.ndarray  # (N,) 0: frame t's brightness, 1: the start frame's (anchor), 2: outline,
    # 3: contour (a point of the person's outline that the model's nearest outline point must
    # reach), 4: keypoint (a site that must reach a detector's 2-D keypoint)
    target: np.ndarray  # (N, 4) kinds 3 and 4: the pixel (u, v) in frame t+1 to reach and
    # the unit direction (nu, nv) the misfit is measured along; zeros for the others

    @staticmethod
    def empty() -> Samples:
        return Samples(np.zeros((0, 2)), np.zeros(0, int), np.zeros((0, 3)), np.zeros(0, int),
                        np.zeros(0), np.zeros(0, np.int8), np.zeros((0, 4)))  # fmt: skip

    def __len__(self) -> int:
        return len(self.bodies)

    def posed(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The points in the world for the pose in ``data`` (N, 3), m, and their bodies'
        rotation matrices (N, 3, 3)."""
        xmat = data.xmat[self.bodies].reshape(-1, 3, 3)
        return data.xpos[self.bodies] + np.einsum("nij,nj->ni", xmat, self.local), xmat

    def world(self, data: mujoco.MjData, groups: tuple) -> np.ndarray:
        """The points in the world (N, 3), m, as :meth:`posed`, a body at a time:
        ``groups`` is :func:`jacobian.group_rows` of the bodies."""
        out = np.empty((len(self), 3))
        for b, rows in zip(groups[0], group_slices(groups), strict=True):
            out[rows] = self.local[rows] @ data.xmat[b].reshape(3, 3).T + data.xpos[b]
        return out

    def subset(self, idx) -> Samples:
        return Samples(*(getattr(self, f.name)[idx] for f in dataclasses.fields(self)))

    @staticmethod
    def join(a: Samples, b: Samples) -> Samples:
        return Samples(
            *(
                np.concatenate([getattr(a, f.name), getattr(b, f.name)])
                for f in dataclasses.fields(a)
            )
        )


def surface_samples(maps, data, camera, i, j, bodies, *, kind: int, group: int = 0) -> Samples:
    """Samples at grid points (i, j) of ``maps``: the surface points they show on ``bodies``,
    in those bodies' frames; equalised per body (group ``group`` + body id)."""
    uv = maps.pixels(i, j)
    depth = maps.depth[i, j].astype(float)
    points = camera.back_project(uv, depth)
    xmat = data.xmat[bodies].reshape(-1, 3, 3)
    local = np.einsum("nji,nj->ni", xmat, points - data.xpos[bodies])
    return Samples(uv, bodies, local, group + bodies, depth, np.full(len(i), kind, np.int8),
                    np.zeros((len(i), 4)))  # fmt: skip


@dataclasses.dataclass
class Level:
    """The rows of one smoothing scale: coarse scales use every 2nd or 4th sample (blurred
    neighbours say the same), the finest all of them."""

    samples: Samples
    template: np.ndarray  # brightness of the samples where they come from (frame t or start)
    stack1: np.ndarray  # frame t+1 smoothed, with gradients
    eq_w: np.ndarray  # equalising (and anchor) weights
    anchor: np.ndarray  # (N,) bool: anchor rows
    kinds: tuple  # (kind, rows) pairs for the robust scale of each kind of row
    groups: tuple  # jacobian.group_rows of the bodies
    anchor_parts: np.ndarray  # part index of each anchor row, for their gain and offset
    outline: np.ndarray  # (N,) bool: outline rows, which sample the silhouette's distance field
    contour: np.ndarray  # (N,) bool: rows with a target, contour and keypoint rows
    stack_sil: np.ndarray | None  # frame t+1's signed distance to the person, smoothed
    sigma: float  # the smoothing of stack1 (and of the templates), pixels

    @staticmethod
    def layout(samples: Samples, stride: int) -> tuple:
        """Which of ``samples`` a scale with every ``stride``-th of them takes, in what order,
        and what their kinds are: (idx, their Samples, kinds, anchor, anchor_parts, groups),
        as :meth:`make` uses them. Scales of the same stride share it."""
        idx = np.arange(0, len(samples), stride)
        if stride > 1:  # the keypoint rows are few and each says something of its own: all
            idx = np.union1d(idx, np.flatnonzero(samples.kind == 4))  # at every scale
        idx = idx[np.argsort(samples.bodies[idx], kind="stable")]  # a body's rows together
        sub = samples.subset(idx)
        kinds = tuple((k, sub.kind == k) for k in (0, 1, 2, 3, 4) if np.any(sub.kind == k))
        anchor = sub.kind == 1
        parts = np.unique(sub.groups[anchor], return_inverse=True)[1]
        return idx, sub, kinds, anchor, parts, group_rows(sub.bodies)

    @classmethod
    def make(cls, layout: tuple, template, stack1, eq_w, sigma, stack_sil=None):
        """The level of the samples that ``layout`` (:meth:`layout`) takes, with the templates
        and weights (N,) of all the samples."""
        idx, sub, kinds, anchor, parts, groups = layout
        return cls(sub, template[idx], stack1, eq_w[idx], anchor, kinds, groups, parts,
                   sub.kind == 2, sub.kind >= 3, stack_sil, sigma)  # fmt: skip


@dataclasses.dataclass
class Problem:
    """One frame pair's fixed inputs to the solve."""

    q_t: np.ndarray
    basis: np.ndarray
    r: np.ndarray  # prediction: where the iteration starts
    r_prior: np.ndarray  # what the prior pulls toward (the prediction, damped)
    levels: list  # Level per scale, coarse to fine
    cam1: Camera
    prior_c: np.ndarray  # (lambda / sigma)^2, per parameter
    # Pose priors: sum_m c_m (L_m . (q_t + P vel) - b_m)^2, over dofs of hinges and slides.
    pose_L: np.ndarray  # (m, nv)
    pose_b: np.ndarray  # (m,)
    pose_c: np.ndarray  # (m,)
    q_dof: np.ndarray  # (nv,) frame t's joint values in dof order
    # The floor: sum_f c min(0, h_f + J_f . vel)^2 over the feet's points, h_f their height
    # above the floor's lowest allowed level in frame t (m), J_f (f, k) its Jacobian.
    floor_h: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    floor_J: np.ndarray | None = None
    floor_c: float = 0.0
    # Bounds (k,) on the parameter velocity that keep the limited joints in their ranges
    # (None: unbounded, the pose clipped after the step; TrackOptions.ranges).
    vel_lo: np.ndarray | None = None
    vel_hi: np.ndarray | None = None
    # Contact: c (h + J . vel)^2, h the lowest foot point's height above the floor in frame t
    # (m), J (k,) its Jacobian, c already faded with h (see Tracker._contact_row).
    contact_h: float = 0.0
    contact_J: np.ndarray | None = None
    contact_c: float = 0.0

    @functools.cached_property
    def _pose_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pose priors as ``e = LP . vel + e0`` (LP, e0) and their Hessian, once."""
        LP = self.pose_L @ self.basis
        e0 = self.pose_L @ self.q_dof - self.pose_b
        return LP, e0, np.diag(self.prior_c) + LP.T @ (self.pose_c[:, None] * LP)

    def prior(self, vel: np.ndarray, *, gradient: bool = True):
        """Prior energy at ``vel``, its Hessian (k, k) and half-gradient (k,); with
        ``gradient=False`` the energy alone (and None, None), as an evaluation needs it."""
        d = vel - self.r_prior
        LP, e0, H = self._pose_terms
        e = LP @ vel + e0
        energy = float(np.sum(self.prior_c * d * d) + np.sum(self.pose_c * e * e))
        g = self.prior_c * d + LP.T @ (self.pose_c * e) if gradient else None
        if self.floor_c > 0 and len(self.floor_h):
            h = self.floor_h + self.floor_J @ vel
            below = h < 0  # one-sided: only feet through the floor count
            if below.any():
                Jb = self.floor_J[below]
                energy += self.floor_c * float(np.sum(h[below] ** 2))
                if gradient:
                    H = H + self.floor_c * Jb.T @ Jb
                    g = g + self.floor_c * Jb.T @ h[below]
        if self.contact_c > 0 and self.contact_J is not None:
            h = self.contact_h + float(self.contact_J @ vel)  # two-sided: on the floor
            energy += self.contact_c * h * h
            if gradient:
                H = H + self.contact_c * np.outer(self.contact_J, self.contact_J)
                g = g + self.contact_c * self.contact_J * h
        return (energy, H, g) if gradient else (energy, None, None)


@dataclasses.dataclass
class Estimate:
    """The residuals at one estimate."""

    vel: np.ndarray
    objective: float
    loss: float  # robust mean squared difference of the frame-to-frame rows, grey levels^2
    data: float  # robust mean squared difference of all rows (the objective without the prior)
    rho: np.ndarray
    grad: np.ndarray
    valid: np.ndarray
    value: np.ndarray  # brightness of frame t+1 at the moved points
    points: np.ndarray
    mjdata: mujoco.MjData
    scale: np.ndarray  # robust scale per row
    wsum: float
    rows: np.ndarray | None = None
    weights: np.ndarray | None = None
    excess: np.ndarray | None = None  # (k,) how far that system's unbounded step passed the
    # joint ranges (see solve.bounded_step)


def photometric_residual(value, template, g, valid, lo=0.5, hi=2.0):
    """value - (gain * template + offset), with a gain and offset fitted per part.

    The start frame's brightness of a part changes as the part turns to the light; a gain and
    an offset per part (least squares over its rows) absorb that, so the anchor compares the
    pattern rather than the shading. ``g`` is each row's part index (0 to parts - 1).
    """
    w = valid.astype(float)
    n = np.bincount(g, w) + 1e-9
    mt = np.bincount(g, w * template) / n
    mv = np.bincount(g, w * value) / n
    ct = template - mt[g]
    cv = value - mv[g]
    var = np.bincount(g, w * ct * ct) + 1e-9
    cov = np.bincount(g, w * ct * cv)
    gain = np.clip(cov / var, lo, hi)
    return cv - gain[g] * ct
