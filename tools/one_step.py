"""How much of a run's error each frame's solve makes, and how much builds up: prints a table.

    python tools/one_step.py SEQ                       # the settings' parameters
    python tools/one_step.py SEQ --params full --set symmetry=0 --top 8

For a sequence with ground truth (``truth.npz``, as ``mjtrack synth`` writes), the sequence is
tracked twice, forward from its start frame: as ``mjtrack run`` tracks it, and with every step
started from the truth (the true pose in frame t and, as the prediction, the true velocity from
frame t-1 to t; none on the first step). Per estimated joint the table gives the tracked RMS
error and the one-step RMS and mean error, degrees (mm for the root's slides):

- one-step error near the tracked error: each frame's solve puts the joint wrong by itself (a
  prior pulling it off, an image that misleads, a capture range too small for the motion);
  a one-step mean far from zero is a bias, the same push every frame;
- one-step error small, tracked error large: it drifts (small errors that build up with
  nothing to tie the joint back).

The priors that read the run's history (the far limbs' mirror, the headings) see the one-step
poses there, which lie near the truth.
"""

from __future__ import annotations

import argparse
import sys

import mujoco
import numpy as np

from mjtrack.errors import MjtrackError
from mjtrack.result import estimated_joints, load_npz
from mjtrack.run import run_sequence
from mjtrack.sequence import Sequence
from mjtrack.settings import parse_override
from mjtrack.tracker import Tracker


def from_truth(truth: dict[int, np.ndarray]) -> type[Tracker]:
    """A Tracker whose every step starts from the true pose ``truth[frame]`` (nq,) with the
    true velocity since the frame before as its prediction (none where that frame is not in
    ``truth``, or where the run has no prediction: its first step)."""

    class FromTruth(Tracker):
        def step(self, frame, q_t, images, cameras, prediction, **kw):
            q = truth[frame]
            before = truth.get(frame - 1)
            if prediction is not None and before is not None:
                m = self.model.model
                dq = np.zeros(m.nv)
                mujoco.mj_differentiatePos(m, dq, 1.0, before, q)
                prediction = self.params.velocity(self.model, before, dq)
            else:
                prediction = None
            return super().step(frame, q.copy(), images, cameras, prediction, **kw)

    return FromTruth


def joint_errors(seq: Sequence, result: dict, truth: dict[int, np.ndarray]) -> dict:
    """Per estimated joint (``root_forward`` as ``root_x`` and ``root_y``), the result's
    error in every frame after the first (T - 1,): degrees for hinges, mm for slides."""
    model = seq.model
    m = model.model
    names = estimated_joints(result)
    frames = [int(f) for f in result["frames"]][1:]
    q = result["qpos"][1:]
    qt = np.array([truth[f] for f in frames])
    out = {}
    for name in model.joint_names:
        if name not in names:
            continue
        j = model.joint_id(name)
        adr = m.jnt_qposadr[j]
        scale = 1e3 if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE else 180.0 / np.pi
        out[name] = (q[:, adr] - qt[:, adr]) * scale
    return out


def table(tracked: dict, one_step: dict, model, top: int | None = None) -> str:
    """The Markdown table: tracked RMS, one-step RMS and mean per joint, worst tracked first."""
    rms = {n: float(np.sqrt(np.mean(e**2))) for n, e in tracked.items()}
    order = sorted(rms, key=rms.get, reverse=True)[:top]
    lines = [
        "| joint | tracked RMS | one-step RMS | one-step mean | unit |",
        "|---|---|---|---|---|",
    ]
    m = model.model
    for n in order:
        e = one_step[n]
        slide = m.jnt_type[model.joint_id(n)] == mujoco.mjtJoint.mjJNT_SLIDE
        lines.append(f"| {n} | {rms[n]:.2f} | {np.sqrt(np.mean(e**2)):.2f} | {np.mean(e):+.2f} | "
                     f"{'mm' if slide else 'deg'} |")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seq", help="a sequence folder with truth.npz")
    ap.add_argument("--params", default=None, help="a profile or joints (default: the settings')")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a [track] setting in both runs")  # fmt: skip
    ap.add_argument("--top", type=int, default=None, help="the worst N joints only")
    args = ap.parse_args(argv)
    try:
        # The settings' body as it is: the limb-length fit would track its windows from the
        # truth too, and the two runs would differ in their bodies as well as their steps.
        seq = Sequence(args.seq, track={"fit_limbs": 0})
        if not seq.truth_path().exists():
            raise MjtrackError(f"{seq.truth_path()}: no ground truth (mjtrack synth writes it)")
        t = load_npz(seq.truth_path(), "truth")
        truth = {int(f): q for f, q in zip(t["frames"], t["qpos"], strict=True)}
        missing = [f for f in seq.frames if f not in truth]
        if missing:
            raise MjtrackError(f"{seq.truth_path()}: no true pose for frame {missing[0]}")
        overrides = dict(parse_override(s) for s in args.set)
        errors = {}
        for label, cls in (("tracked", Tracker), ("one step", from_truth(truth))):
            res = run_sequence(seq, params=args.params, options=overrides, direction="forward",
                               tracker_class=cls)  # fmt: skip
            errors[label] = joint_errors(seq, res.arrays, truth)
    except MjtrackError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(table(errors["tracked"], errors["one step"], seq.model, args.top))
    return 0


if __name__ == "__main__":
    sys.exit(main())
