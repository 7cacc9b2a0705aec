"""Rows that tie the model to the person's pixels, where they are known (real video: a
fixed camera's foreground, or MediaPipe's person masks and keypoints).

Brightness rows follow the texture from frame to frame, and nothing there says where the
person is: a model that slipped stays slipped. These rows say it in absolute terms each frame:
outline rows draw the model's outline onto the person's (the signed distance to the person's
mask, sampled where the model's outline points move), contour rows draw the person's outline
to the model's nearest outline point, keypoint rows draw the model's sites to a detector's 2-D
keypoints. After the solve, the silhouette refinement nudges the pose to the best overlap.

:class:`PersonRows` is a part of :class:`mjtrack.tracker.Tracker` (a mixin): its methods use the
tracker's state (``masks``, ``keypoints``, the model, the options, ``_maps_at``, ``_warp``).
"""

from __future__ import annotations

import dataclasses

import cv2
import mujoco
import numpy as np

from .camera import Camera
from .maps import MovedMaps
from .person import SEEN as KEYPOINT_SEEN  # (a detector keypoint counts from this confidence)
from .problem import Samples, surface_samples

#: The keypoint rows' robust scale is at least this, pixels. Most keypoints of a frame land
#: within a pixel or two of their sites, so their median misfit says little of how far a
#: detector may be off: without the floor, a limb 20-40 pixels from its keypoints (a
#: runner's forearm on the trunk) had its rows weighed down to a fifth.
KEYPOINT_SCALE = 20.0
#: A limb's keypoints are taken the other way round where that misses the model's limbs by
#: less than this fraction of the miss the detector's labels give (see PersonRows._keypoint_targets).
KEYPOINT_SWAP = 0.7
#: Grid step (pixels) of the silhouette refinement's overlap score.
REFINE_STRIDE = 3
#: Distances from the person's pixels count up to this, pixels.
REFINE_REACH = 100.0


class PersonRows:
    """The outline, contour and keypoint rows, and the silhouette refinement."""

    def _overlap(self, q: np.ndarray, camera: Camera, frame: int) -> float:
        """IoU of the model's silhouette at ``q`` with the person's pixels in ``frame``: the
        support where the person's pixels are known (see FrameLog.support)."""
        maps = self._maps_at(self.model.kinematics(q, self._data_n), camera)
        inter, union, _ = _grid_overlap(maps, self.masks(frame))
        return inter / union if union > 0 else 0.0

    def _outline(self, maps, data: mujoco.MjData, camera: Camera, frame: int) -> Samples:
        """Points on the model's outline in frame t (silhouette rows, kind 2)."""
        fg = maps.body >= 0
        if min(fg.shape) < 3:
            return Samples.empty()
        edge = fg.copy()
        edge[1:-1, 1:-1] &= ~(fg[:-2, 1:-1] & fg[2:, 1:-1] & fg[1:-1, :-2] & fg[1:-1, 2:])
        # Twice the rows' number: the contour rows look for nearest points among all of them.
        i, j = self._some(*np.nonzero(edge), 2 * self.options.silhouette_samples, (frame, 3))
        bodies = maps.body[i, j].astype(int)
        return surface_samples(maps, data, camera, i, j, bodies, kind=2, group=3_000_000)

    def _contour(self, outline: Samples, uv1: np.ndarray, mask: np.ndarray, frame: int):
        """Kind-3 rows: points of the person's outline in frame t+1, each tied to the model's
        nearest outline point (``uv1``: the outline points projected there at the predicted
        pose). With the outline rows, which draw the model's outline onto the person's, they
        make a two-sided chamfer: a limb that has left the model's silhouette pulls it over."""
        h, w = mask.shape
        m8 = mask.astype(np.uint8)
        edge = m8 - cv2.erode(m8, np.ones((3, 3), np.uint8))
        pi, pj = self._some(*np.nonzero(edge), self.options.silhouette_samples, (frame, 4))
        ok = np.all(np.isfinite(uv1), axis=1)
        ou = np.clip(np.round(uv1[:, 0]), 0, w - 1).astype(int)
        ov = np.clip(np.round(uv1[:, 1]), 0, h - 1).astype(int)
        if not ok.any() or not len(pi):
            return Samples.empty()
        seeds = np.ones((h, w), np.uint8)
        seeds[ov[ok], ou[ok]] = 0
        dist, labels = cv2.distanceTransformWithLabels(seeds, cv2.DIST_L2, 5,
                                                       labelType=cv2.DIST_LABEL_PIXEL)  # fmt: skip
        owner = np.full(labels.max() + 1, -1)
        owner[labels[ov[ok], ou[ok]]] = np.flatnonzero(ok)
        idx = owner[labels[pi, pj]]
        reach = 0.1 * max(h, w)  # farther than this, the outline point is not the person's
        keep = (idx >= 0) & (dist[pi, pj] >= 1.0) & (dist[pi, pj] < reach)
        idx, pi, pj = idx[keep], pi[keep], pj[keep]
        target = np.stack([pj, pi], axis=1).astype(float)
        direction = uv1[idx] - target
        direction /= np.linalg.norm(direction, axis=1, keepdims=True) + 1e-12
        sub = outline.subset(idx)
        return dataclasses.replace(sub, kind=np.full(len(idx), 3, np.int8),
                                   groups=sub.groups + 1_000_000,
                                   target=np.concatenate([target, direction], axis=1))  # fmt: skip

    @property
    def _silhouettes(self) -> bool:
        """The person's pixels are known and their rows asked for."""
        return self.masks is not None and self.options.silhouette > 0

    def _silhouette_rows(self, samples, maps, d, cameras, q_t, r, sigmas, frames, key):
        """Outline and contour rows for frames (t, t+1), the smoothed distance fields they
        sample, and each row's weight for being on the person (brightness rows off the person
        count ``off_person``; the new rows are appended with weight 1).

        An outline point is a grid point just inside the model's outline: on average
        (stride + 1) / 2 pixels in, where the person's field is that much below 0 when the two
        agree (the caller's templates); a contour row's misfit is 0 then.
        """
        o = self.options
        cam0, cam1 = cameras
        frame, f1 = frames
        on_person = np.ones(len(samples))
        rows = samples.kind == 0
        inside = self.masks(frame)[samples.uv[rows, 1].astype(int), samples.uv[rows, 0].astype(int)]
        on_person[rows] = np.where(inside, 1.0, o.off_person)
        outline = self._outline(maps, d, cam0, frame)
        if not len(outline):
            return Samples.empty(), [None] * len(sigmas), on_person
        field = self._distance_field(key, f1)
        stacks = [self._stack(("sil", key), field, s) for s in sigmas]
        _, predicted = self._warp(q_t, r, outline)
        contour = self._contour(outline, cam1.project(predicted), self.masks(f1), frame)
        # Rows on the tracked bodies only: an untracked limb cannot follow its outline.
        mine = np.flatnonzero(np.isin(outline.bodies, self.params.bodies))
        if len(mine) > o.silhouette_samples:
            mine = mine[np.linspace(0, len(mine) - 1, o.silhouette_samples).astype(int)]
        contour = contour.subset(np.isin(contour.bodies, self.params.bodies))
        extra = Samples.join(outline.subset(mine), contour)
        return extra, stacks, np.concatenate([on_person, np.ones(len(extra))])

    def _keypoint_targets(self, uv: np.ndarray, frame: int) -> tuple[np.ndarray, np.ndarray]:
        """The sites with a keypoint in ``frame`` (indices, on the tracked bodies) and their
        keypoints (S', 3: u, v, confidence), for the model's sites projected at ``uv``
        (S, 2).

        A detector that sees a person in profile often swaps their left and right legs as
        they cross: a limb's keypoints below the shoulder or hip are taken the other way
        round where that lies nearer the model's two limbs at ``uv`` by a clear margin
        (KEYPOINT_SWAP), judged on all the limb's keypoints seen. Where the model cannot tell
        (its two arms hang alike), the detector's labels stand.
        """
        points = np.array(self.keypoints(frame), dtype=float)
        m = self.model.model
        ok = np.isfinite(points).all(axis=1) & (points[:, 2] >= KEYPOINT_SEEN)

        def miss(sites, labels):  # pixels from the sites to the keypoints labelled so, seen
            return np.where(ok[labels], np.linalg.norm(uv[sites] - points[labels, :2], axis=1), 0)

        for left, right in self._limb_sites:
            if not (ok[left] | ok[right]).any():
                continue
            kept = np.sum(miss(left, left)) + np.sum(miss(right, right))
            swapped = np.sum(miss(right, left)) + np.sum(miss(left, right))
            if swapped < KEYPOINT_SWAP * kept:
                points[left], points[right] = points[right].copy(), points[left].copy()
                ok[left], ok[right] = ok[right].copy(), ok[left].copy()
        tracked = np.isin(m.site_bodyid, self.params.bodies)
        use = np.flatnonzero(ok & tracked & np.isfinite(uv).all(axis=1))
        return use, points[use]

    def _keypoint_rows(self, d: mujoco.MjData, q_t, r, cameras: tuple, frame: int):
        """Kind-4 rows: each site with a keypoint in ``frame`` (t+1) drawn to it, a row across
        and a row down, weighted by the keypoint's confidence; and those weights. The
        left-right test (:meth:`_keypoint_targets`) is made at the predicted pose (``q_t``
        moved by ``r``)."""
        camera0, camera = cameras
        _, moved = self._warp(q_t, r, self._site_samples)
        use, points = self._keypoint_targets(camera.project(moved), frame)
        if not len(use):
            return Samples.empty(), np.zeros(0)
        sub = self._site_samples.subset(np.repeat(use, 2))
        direction = np.tile(np.eye(2), (len(use), 1))
        target = np.concatenate([np.repeat(points[:, :2], 2, axis=0), direction], axis=1)
        pc = sub.posed(d)[0]  # the sites in frame t
        sub = dataclasses.replace(sub, uv=camera0.project(pc), depth=camera0.to_camera(pc)[:, 2],
                                  target=target)  # fmt: skip
        return sub, np.repeat(points[:, 2], 2)

    def _distance_field(self, key, frame: int) -> np.ndarray:
        """Signed distance (grey-level units) to the person's outline in ``frame``:
        positive outside the person, negative inside, clipped; cached under ``key``."""
        ck = ("field", key)
        if ck not in self._stack_cache:
            mask = self.masks(frame).astype(np.uint8)
            outside = cv2.distanceTransform(1 - mask, cv2.DIST_L2, 3)
            inside = cv2.distanceTransform(mask, cv2.DIST_L2, 3)
            # Inside the person, the nearest edge need not be where the model's outline
            # belongs (an arm in front of the chest): the field is flat past 3 pixels in.
            field = np.clip(outside - inside, -3, 30) * self.options.silhouette_gain
            self._stack_cache[ck] = field.astype(np.float32)
        return self._stack_cache[ck]

    def _refine(self, q: np.ndarray, camera: Camera, frame: int) -> np.ndarray:
        """Polish the pose on the person's silhouette: a coordinate search over the tracked
        joints and the root's position on the overlap score of ``mjtrack init`` (IoU less a
        distance term), in small steps (``refine`` passes).

        The brightness rows see a plain limb only at its edges; the silhouette says where the
        whole limb is. The step is kept only where the score improves.
        """
        o = self.options
        score = self._silhouette_score(camera, frame)
        d = self._data_n
        d.qpos[:] = q
        mujoco.mj_kinematics(self.model.model, d)  # poses only: the rays need no more
        best = score(self._rays(d, camera, REFINE_STRIDE))
        # Each trial moves one joint: rays are cast again only where its links project.
        moved = MovedMaps(self._rays, d, camera, REFINE_STRIDE)
        every = np.flatnonzero(self.model.body_geom_mask)
        for scale in (1.0, 0.5)[: o.refine]:  # one pass over the coordinates per step size
            for (a, step), geoms in zip(self._refine_coords, self._refine_geoms, strict=True):
                for sign in (1.0, -1.0):
                    trial = q.copy()
                    trial[a] += sign * step * scale
                    self.model.clip_to_range(trial)
                    d.qpos[:] = trial
                    mujoco.mj_kinematics(self.model.model, d)
                    changed = np.flatnonzero(trial != q)
                    s = score(moved(d, geoms if set(changed) <= {a} else every))
                    if s > best + 1e-4:
                        q, best = trial, s
                        moved.accept()
                        break
        return q

    def _silhouette_score(self, camera: Camera, frame: int):
        """score(maps): IoU of the model's silhouette on ``maps`` (a grid of every
        ``REFINE_STRIDE``-th pixel) with the person's pixels, less 0.02 x the mean distance,
        pixels, of the model's pixels from the person's."""
        mask = self.masks(frame)
        key = ("to_mask", frame)
        if key not in self._stack_cache:
            to = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
            self._stack_cache[key] = np.minimum(to, REFINE_REACH)
        to_mask = self._stack_cache[key]
        area = float(mask.sum())
        if area == 0:  # nobody to fit to
            return lambda maps: 0.0

        def score(maps):
            fg = maps.body >= 0
            if not fg.any():
                return -1e9
            inter, union, at = _grid_overlap(maps, mask, area)
            return inter / max(union, 1.0) - 0.02 * to_mask[at][fg].mean()

        return score


def _grid_overlap(maps, mask: np.ndarray, area: float | None = None):
    """How the model's silhouette on the maps' grid (each point standing for stride^2 pixels)
    overlaps a mask (H, W) of bool: the pixels they share, the pixels of their union, and the
    grid points' index into the mask (``mask[at]`` is the mask on the grid). ``area`` is the
    mask's pixel count, when known."""
    fg = maps.body >= 0
    h, w = fg.shape
    v = np.clip(maps.v0 + np.arange(h) * maps.stride, 0, mask.shape[0] - 1)
    u = np.clip(maps.u0 + np.arange(w) * maps.stride, 0, mask.shape[1] - 1)
    at = np.ix_(v, u)
    inter = float(np.sum(fg & mask[at])) * maps.stride**2
    area = float(mask.sum()) if area is None else area
    return inter, float(fg.sum()) * maps.stride**2 + area - inter, at
