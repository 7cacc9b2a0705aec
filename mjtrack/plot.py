"""``mjtrack plot``: the tracked series, the residual, the condition number and the image's
support of the model (matplotlib)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import MjtrackError
from .io import atomic_path
from .model import HINGE, BodyModel
from .overlay import STATUS_COLOURS


def plot_result(result: dict, out: str | Path, *, truth: dict | None = None,
                width: int = 1200, height: int = 900) -> None:  # fmt: skip
    """Write a PNG of joint angles, root path, residual, condition number and support over
    time; frames tracked "degraded" are marked orange, "lost" red.

    Parameters
    ----------
    result, truth : dict
        Result and (optional) truth file arrays; the truth is drawn dashed beside the result.
    out : path
        The PNG.
    width, height : int
        Image size, pixels.
    """
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise MjtrackError(f"{out}: write .png, not {out.suffix or 'a name without a suffix'}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model = BodyModel(str(result["model_xml"]), source="model_xml of the result")
    m = model.model
    fps = float(result["fps"])
    frames = np.asarray(result["frames"])
    t = frames / fps
    params = {str(p) for p in result["param_names"]}
    hinges = [
        n for n in model.joint_names if n in params and m.jnt_type[model.joint_id(n)] == HINGE
    ]
    dpi = 100
    fig, axes = plt.subplots(5, 1, figsize=(width / dpi, height / dpi), dpi=dpi, sharex=True,
                             gridspec_kw={"height_ratios": [3, 2, 1, 1, 1]})  # fmt: skip
    truth_at = None
    if truth is not None:
        common, ri, ti = np.intersect1d(frames, truth["frames"], return_indices=True)
        truth_at = (t[ri], truth["qpos"][ti])
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, name in enumerate(hinges[:12]):
        a = m.jnt_qposadr[model.joint_id(name)]
        c = colours[i % len(colours)]
        axes[0].plot(t, np.degrees(result["qpos"][:, a]), color=c, lw=1.2, label=name)
        if truth_at is not None:
            axes[0].plot(truth_at[0], np.degrees(truth_at[1][:, a]), color=c, lw=0.8, ls="--")
    axes[0].set_ylabel("joint angle (deg)")
    if hinges:
        axes[0].legend(fontsize=7, ncol=3, loc="upper right")
    title = "tracked (solid)" + (" and truth (dashed)" if truth is not None else "")
    axes[0].set_title(f"{title}: {len(params)} parameters, {len(frames)} frames at {fps:g} fps")
    for k, name in enumerate(("root_x", "root_y", "root_z")):
        if name in model.joint_names:
            a = m.jnt_qposadr[model.joint_id(name)]
            c = colours[k]
            axes[1].plot(t, result["qpos"][:, a], color=c, lw=1.2, label=name)
            if truth_at is not None:
                axes[1].plot(truth_at[0], truth_at[1][:, a], color=c, lw=0.8, ls="--")
    axes[1].set_ylabel("root position (m)")
    axes[1].legend(fontsize=7, loc="upper left")
    axes[2].plot(t, result["residual"], color="k", lw=1)
    axes[2].set_ylabel("residual (grey)")
    cond = np.where(np.isfinite(result["cond"]), result["cond"], np.nan)
    finite = cond[np.isfinite(cond)]
    narrow = finite.size and finite.max() < 10 * finite.min()  # within a decade: no log axis
    (axes[3].plot if narrow else axes[3].semilogy)(t, cond, color="tab:red", lw=1)
    axes[3].set_ylabel("condition no.")
    # How well the image supports the model (FrameLog.support): the silhouette IoU where the
    # person's pixels are known, else the start frame's print correlation; none where lost
    # (a model gone out of view with the person "fits" an empty mask).
    status = np.asarray(result["status"])
    support = np.where(status == "lost", np.nan, np.asarray(result["support"], dtype=float))
    axes[4].plot(t, support, color="tab:green", lw=1)
    axes[4].set_ylim(0.0, 1.05)
    axes[4].set_ylabel("support")
    axes[4].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        for name in ("degraded", "lost"):  # (in the overlay's colours)
            colour = tuple(c / 255 for c in STATUS_COLOURS[name])
            for tt in t[status == name]:
                ax.axvline(tt, color=colour, alpha=0.15, lw=2)
    fig.tight_layout()
    with atomic_path(out, ".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
