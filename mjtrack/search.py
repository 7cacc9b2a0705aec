"""The searches that bring a limb back to the person, by the start frame's print.

Frame-to-frame rows hold a limb where the model has it: a knee that comes out from behind the
other leg, or a leg caught on a staircase's pattern, stays wrong. The start frame's print of
the limb (its anchor points, see :meth:`mjtrack.tracker.Tracker.set_reference`) tells where it
is: these methods search a joint (or a hip and knee together) for where frame t+1 shows the
print best, and solve the frame again from there.

:class:`LimbSearch` is a part of :class:`mjtrack.tracker.Tracker` (a mixin): its methods use
the tracker's state (the anchor ``_ref``, the model, ``_moved``, ``_seen_at_poses``,
``_solve_scale``) and keep their own (``_was_hidden``, ``_leg_wait``, ``_leg_fails``,
``_leg_off``, ``_legs_off``), which :meth:`Tracker.begin` resets.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .camera import Camera
from .images import bilinear
from .problem import Estimate, Level, Problem, Samples

#: A knee or elbow comes back into view when its link is less hidden than REAPPEAR[1] in
#: frame t (by the model's pose) and was more hidden than REAPPEAR[0] in some frame since it
#: was last under REAPPEAR[1] (a shin may come out over several frames).
REAPPEAR = (0.5, 0.4)
#: The re-acquisition search (see LimbSearch._reacquire): offsets up to this (rad) either side,
#: in REACQUIRE_STEP steps; an angle more than a step away must show the link's start-frame
#: print with a correlation higher by REACQUIRE_GAIN than the current angle and its
#: neighbours, and at least REACQUIRE_NCC, on at least REACQUIRE_POINTS points, at the scale
#: REACQUIRE_LEVEL (-1: the finest; the print's correlation peaks sharply, and at the
#: coarsest scale the corner walk gained nothing).
REACQUIRE_RANGE = 0.7
REACQUIRE_STEP = 0.07
REACQUIRE_GAIN = 0.2
REACQUIRE_NCC = 0.5
REACQUIRE_POINTS = 15
REACQUIRE_LEVEL = -1
#: A leg whose start-frame print correlates below LIMB_LOST with frame t+1 where the model has
#: it has slipped off the person: its hip flexion and knee are searched over their ranges,
#: LIMB_STEP apart, the LIMB_CANDIDATES best refined, for where the print correlates at least
#: LIMB_FOUND, and LIMB_GAIN more than around the current pose (see LimbSearch._find_limbs) ...
LIMB_LOST = 0.4
LIMB_FOUND = 0.8
LIMB_GAIN = 0.3
LIMB_STEP = math.radians(10.0)
LIMB_CANDIDATES = 4
#: ... where at least this share of the points the start frame saw of it are seen. A leg's
#: print is scored by the lower of two correlations, the thigh's and the shin's with the foot
#: (each over its own points): pooled, a thigh that fits hid a shin that did not. The CMU run
#: with clutter at 320x240 held its near knee at its range's end, 140 degrees, for 14 frames
#: while the true one went from 110 to 26: the pooled print near the model's pose correlated
#: 0.57-0.74 (the thigh's 0.77-0.91, the shin's -0.3 to 0.1), so the leg was "kept" without a
#: search (MPJPE 51.8 mm; scored apart, 29.6). The mean of the two was not enough: a shin
#: folded back 60 degrees over a textured scene still correlated 0.27, beside the thigh's 1.
LIMB_SEEN = 0.5
#: A leg searched for in vain is searched for again in every frame up to LIMB_PATIENCE (s)
#: after the first vain search of a row: a leg caught on a staircase's pattern may show its
#: print again only a few frames on, once the person's leg has moved clear of the other
#: (the stairs at 320x240, seed 2: frames past 10 degrees 68 -> 28 against LIMB_WAIT from
#: the first). From then on, once every LIMB_WAIT (s): the leg is still where the print does
#: not show, and a search costs 0.1-0.5 s.
LIMB_PATIENCE = 0.5
LIMB_WAIT = 0.1


class LimbSearch:
    """The re-acquisition of links back in view and the search for legs off the person."""

    def _print_match(self, q: np.ndarray, ref: Samples, camera: Camera, stack, values,
                     parts: np.ndarray | None = None) -> tuple[float, int]:  # fmt: skip
        """How well frame t+1 (``stack``, smoothed) shows the start frame's print ``values``
        (N,) of the anchor points ``ref`` (a subset of ``self._ref``) at pose ``q``: their
        normalised cross-correlation over the points the camera sees there, and how many it
        sees. With ``parts`` (N,) int, the lowest of each part's own correlation, over the
        parts the camera sees REACQUIRE_POINTS points of (-1 where it sees none so)."""
        return self._print_matches([q], ref, camera, stack, values, parts)[0]

    def _print_matches(self, qs, ref: Samples, camera: Camera, stack, values,
                       parts: np.ndarray | None = None) -> list[tuple[float, int]]:  # fmt: skip
        """:meth:`_print_match` at each pose of ``qs`` (C, nq), all at once (a search scores
        dozens of poses): the correlation and the count of seen points of each pose."""
        uvs, ok = self._seen_at_poses(ref, np.asarray(qs), camera)
        n = ok.sum(axis=1)
        ok &= (n >= REACQUIRE_POINTS)[:, None]  # (too few seen: -1, not scored)
        pose, point = np.nonzero(ok)
        if not len(pose):
            return [(-1.0, int(k)) for k in n]
        a, b = values[point], bilinear(stack, uvs[pose, point])[0][:, 0]
        # One correlation per pose and part, from sums over each (pose, part) group.
        n_parts = 1 if parts is None else int(parts.max()) + 1
        group = pose * n_parts + (0 if parts is None else parts[point])
        size = len(qs) * n_parts
        count = np.bincount(group, minlength=size)
        with np.errstate(invalid="ignore"):  # (an empty group: not scored)
            da = a - (np.bincount(group, a, size) / count)[group]
            db = b - (np.bincount(group, b, size) / count)[group]
        ab, aa, bb = (np.bincount(group, x, size) for x in (da * db, da * da, db * db))
        ncc = (ab / (np.sqrt(aa * bb) + 1e-9)).reshape(-1, n_parts)
        ncc[(count < REACQUIRE_POINTS).reshape(-1, n_parts)] = np.inf
        best = ncc.min(axis=1)
        return [
            (float(x) if np.isfinite(x) else -1.0, int(k)) for x, k in zip(best, n, strict=True)
        ]

    def _print_values(self, sigma: float) -> np.ndarray:
        """The start frame's print (N,) at the anchor points, smoothed by ``sigma``."""
        uv = self._ref.uv.astype(int)
        return self._stack("ref", self._ref_image, sigma)[uv[:, 1], uv[:, 0], 0]

    def _back_in_view(self, hidden: np.ndarray) -> np.ndarray:
        """(nbody,) bool: the bodies that come back into view in this frame (see REAPPEAR),
        given how hidden each is, (nbody,); called once a frame."""
        back = self._was_hidden & (hidden < REAPPEAR[1])
        self._was_hidden = (self._was_hidden | (hidden > REAPPEAR[0])) & ~back
        return back

    def _reacquire(self, p: Problem, cur: Estimate, params: np.ndarray) -> tuple[Estimate, int]:
        """Find links that come back into view where the start frame's appearance says.

        While a link is hidden (a far shin behind the near one), nothing in the image moves
        it, and it comes out where the person's is not. There the frame-to-frame rows cannot
        put it right: their templates are sampled where the model is, so they hold it there.
        For each of ``params`` (the angles of the links that came back), try offsets on a grid
        and score each by how well frame t+1 shows the start frame's print of the link and
        the links below it, at scale REACQUIRE_LEVEL, over the points the camera sees there (see
        :meth:`_print_match`). Where one beats the current angle and its neighbours by
        REACQUIRE_GAIN in correlation, solve again from it, without the frame-t rows of the
        moved links.
        Returns ``cur`` itself (and 0 iterations) when no link moved.
        """
        lvr = p.levels[REACQUIRE_LEVEL]
        ref_values = self._print_values(lvr.sigma)
        vel = cur.vel.copy()
        moved = []
        grid = np.arange(-REACQUIRE_RANGE, REACQUIRE_RANGE + 1e-9, REACQUIRE_STEP)
        for i in params:
            bodies = self._subtree[self._param_body[i]]
            rows = np.flatnonzero(np.isin(self._ref.bodies, bodies))
            if len(rows) < REACQUIRE_POINTS:  # the start frame hardly showed it
                continue
            ref, values = self._ref.subset(rows), ref_values[rows]
            qs = []
            for off in grid:
                trial = vel.copy()
                trial[i] += off
                qs.append(self._moved(p.q_t, trial))
                self.model.clip_to_range(qs[-1])
            matches = self._print_matches(qs, ref, p.cam1, lvr.stack1, values)
            # The print's correlation peaks sharply: a step or so off is the solve's to mend.
            scores = np.array([ncc for ncc, _ in matches])
            near = np.abs(grid) <= 1.5 * REACQUIRE_STEP
            best = int(np.argmax(np.where(near, -np.inf, scores)))
            if scores[best] > max(scores[near].max() + REACQUIRE_GAIN, REACQUIRE_NCC):
                vel[i] += grid[best]
                moved.extend(bodies)
        if not moved:
            return cur, 0
        return self._solve_moved(p, cur, vel, moved)

    def _solve_moved(self, p: Problem, cur: Estimate, vel: np.ndarray, moved: list):
        """Solve again from parameter velocity ``vel``, where links (bodies ``moved``) were
        put elsewhere than ``cur`` had them: without their frame-t rows, whose templates were
        sampled where the model had them."""
        levels = []
        for lv in p.levels:
            frame_rows = (lv.samples.kind == 0) & np.isin(lv.samples.bodies, moved)
            levels.append(dataclasses.replace(lv, eq_w=np.where(frame_rows, 0.0, lv.eq_w)))
        r_prior = np.where(vel != cur.vel, vel, p.r_prior)
        p = dataclasses.replace(p, levels=levels, r=vel, r_prior=r_prior)
        return self._coarse_to_fine(p, vel, None)

    def _find_limbs(self, p: Problem, cur: Estimate) -> tuple[Estimate, int]:
        """Find legs that have slipped off the person.

        Once a leg is off the person (caught on a staircase's pattern, say), the frame-to-frame
        rows hold it there: their templates are sampled where the model has it. It may then
        rest at its joints' range ends for the rest of the run. The start frame's print tells:
        where the model has the leg, frame t+1 does not show it (a correlation under
        LIMB_LOST at the coarsest scale, see :meth:`_print_match`). Then the hip's flexion
        and the knee are searched over their ranges, LIMB_STEP apart, scored by the print of
        the thigh and that of the links below it (the lower of the two correlations, see
        LIMB_SEEN) at the coarsest scale. The LIMB_CANDIDATES best are
        refined there (a third of the step) and then at the finest scale, where the print
        peaks sharply (a ninth). Where the best shows it with a correlation of LIMB_FOUND,
        and LIMB_GAIN more than the pose a ninth of a step or two from the current one does,
        the frame is solved again from there (see :meth:`_solve_moved`).

        A leg whose print shows neither where the model has it (at the finest scale either)
        nor anywhere the search looked is counted in ``_legs_off``: the frame is degraded.
        A leg searched for in vain is not searched for again for LIMB_WAIT (it keeps its
        last search's verdict meanwhile).

        Not once the body has turned by ``tracker.ANCHOR_TURN`` since the anchor's reference
        frame: the camera then sees the print from another side. (Arms were tried too: a far arm beside
        the trunk shows the trunk's print as well as its own, and went astray.)
        Returns ``cur`` itself (and 0 iterations) when no leg moved.
        """
        if self._turned_away(p.q_t):
            return cur, 0
        values = {lv.sigma: self._print_values(lv.sigma) for lv in (p.levels[0], p.levels[-1])}
        vel = cur.vel.copy()
        moved = []
        for k, (upper, middle) in enumerate(self._limb_pairs):
            bodies = self._subtree[self._param_body[upper]]
            rows = np.flatnonzero(np.isin(self._ref.bodies, bodies))
            if len(rows) < REACQUIRE_POINTS:
                continue
            if self._leg_wait[k] > 0:  # searched in vain lately
                self._leg_wait[k] -= 1
                self._legs_off += int(self._leg_off[k])
                continue
            found, how = self._search_leg(p, vel, (upper, middle), rows, values)
            self._leg_off[k] = how == "off"  # off the person, and nowhere better
            self._legs_off += int(self._leg_off[k])
            if how in ("off", "kept"):  # searched in vain: see LIMB_PATIENCE
                if self._leg_fails[k] >= round(LIMB_PATIENCE * self.fps):
                    self._leg_wait[k] = round(LIMB_WAIT * self.fps)
                self._leg_fails[k] += 1
            else:
                self._leg_fails[k] = 0
            if found is not None:
                vel[[upper, middle]] = found
                moved.extend(bodies)
        if not moved:
            return cur, 0
        return self._solve_moved(p, cur, vel, moved)

    def _search_leg(self, p: Problem, vel: np.ndarray, pair: tuple[int, int], rows, values):
        """The velocities (2,) of parameters ``pair`` (hip flexion, knee) that put the leg
        where its print (anchor ``rows``) shows (see :meth:`_find_limbs`), or None; and how:
        "on" (it shows where the model has the leg: no search), "found", "kept" (searched;
        it shows best near the current pose, at the finest scale) or "off" (searched; it
        shows neither there nor anywhere: the leg is off the person). ``values``: the print at
        each level's smoothing, by sigma."""
        m = self.model.model
        coarse, fine = p.levels[0], p.levels[-1]
        need = max(REACQUIRE_POINTS, LIMB_SEEN * len(rows))
        jnts = [int(m.dof_jntid[self.params._dofs[i]]) for i in pair]
        lo, hi = m.jnt_range[jnts, 0], m.jnt_range[jnts, 1]
        base = p.q_t[m.jnt_qposadr[jnts]]  # (hinges: a step moves them by vel)
        ref = self._ref.subset(rows)
        values = {sigma: v[rows] for sigma, v in values.items()}
        # The thigh (0) and the shin with the foot (1) are scored apart (see LIMB_SEEN).
        parts = np.isin(ref.bodies, self._subtree[self._param_body[pair[1]]]).astype(int)

        def pose(angles) -> np.ndarray:
            trial = vel.copy()
            if angles is not None:
                trial[list(pair)] = np.asarray(angles) - base
            return self._moved(p.q_t, trial)

        def scores(candidates, lv: Level = coarse) -> list[tuple[float, float, float]]:
            """(correlation, or -1 where too little is seen; a; b) for each of the
            ``candidates`` (a, b), the hip's and the knee's angles, scored at once."""
            matches = self._print_matches([pose(ab) for ab in candidates], ref, p.cam1,
                                          lv.stack1, values[lv.sigma], parts)  # fmt: skip
            return [((ncc if n >= need else -1.0), a, b)
                    for (ncc, n), (a, b) in zip(matches, candidates, strict=True)]  # fmt: skip

        def score(a: float, b: float, lv: Level = coarse) -> tuple[float, float, float]:
            return scores([(a, b)], lv)[0]

        def around(best, step: float, lv: Level = coarse):
            near = step * np.arange(-2, 3)
            return max([best, *scores([(a, b) for a in np.clip(best[1] + near, lo[0], hi[0])
                                       for b in np.clip(best[2] + near, lo[1], hi[1])], lv)])  # fmt: skip

        now, n = self._print_match(pose(None), ref, p.cam1, coarse.stack1, values[coarse.sigma],
                                   parts)  # fmt: skip
        if n < need or now >= LIMB_LOST:
            return None, "on"
        # How well the finest scale shows the print near the current pose (which may be a
        # little off only). Where it shows it better than 1 - LIMB_GAIN, no pose can show it
        # LIMB_GAIN better (a correlation is at most 1): the search could only keep the leg,
        # so it is not made.
        step = LIMB_STEP / 9
        centre = score(*(base + vel[list(pair)]), fine)
        if centre[0] + LIMB_GAIN > 1.0:  # (then so is the best near it: not searched round)
            return None, "kept"
        fine_now = around(centre, step, fine)[0]
        if fine_now + LIMB_GAIN > 1.0:
            return None, "kept"
        grid = [np.arange(lo[k], hi[k] + 1e-9, LIMB_STEP) for k in range(2)]
        ranked = sorted(scores([(a, b) for a in grid[0] for b in grid[1]]), reverse=True)
        # The few best at the coarsest scale, each refined there and then at the finest,
        # where the print's correlation peaks sharply.
        best = max(around(score(*around(c, LIMB_STEP / 3)[1:], fine), step, fine)
                   for c in ranked[:LIMB_CANDIDATES])  # fmt: skip
        if best[0] >= max(LIMB_FOUND, fine_now + LIMB_GAIN):
            return np.array(best[1:]) - base, "found"
        return None, ("off" if fine_now < LIMB_LOST else "kept")
