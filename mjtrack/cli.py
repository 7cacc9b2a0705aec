"""The ``mjtrack`` command line: demo, synth, run, eval, overlay, animate, plot, bench, init,
iou, export.

The project's own errors are printed as ``error: <message>`` (one line) with exit status 2.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from . import __doc__ as _ABOUT
from . import __version__
from .errors import MjtrackError


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT such as 320x240, got {text!r}"
        ) from None
    if not (8 <= w <= 4096 and 8 <= h <= 4096):
        raise argparse.ArgumentTypeError(f"size {text} is not between 8x8 and 4096x4096")
    return w, h


def _sizes(text: str) -> list[tuple[int, int]]:
    return [_size(t) for t in text.split(",")]


def _seeds(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seeds such as 0,1,2,3, got {text!r}") from None
    if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"seeds {text}: each a distinct integer >= 0")
    return seeds


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {v}")
    return v


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line and status 2, like the project's errors
        self.exit(2, f"error: {self.prog}: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="mjtrack",
        # the package's own one-line summary, less its name
        description=_ABOUT.splitlines()[0].partition(": ")[2]
        + " Start with 'mjtrack demo'; 'mjtrack COMMAND -h' for a command.",
    )
    p.add_argument("--version", action="version", version=f"mjtrack {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def quiet(sp):
        sp.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    d = sub.add_parser("demo", help="synthesise a walking sequence, track it, report and render")
    d.add_argument("--out", type=Path, default=Path("mjtrack-demo"), help="output folder")
    d.add_argument("--frames", type=_positive_int, default=90)
    d.add_argument("--size", type=_size, default=(320, 240))
    d.add_argument("--motion", default="walk")
    d.add_argument("--params", default=None, help="profile or joints (default: the motion's)")
    quiet(d)

    s = sub.add_parser("synth", help="write a synthetic sequence folder with ground truth")
    s.add_argument("out", type=Path)
    s.add_argument("--motion", default="walk", help="walk, stairs, chair or corner")
    s.add_argument("--size", type=_size, default=(320, 240))
    s.add_argument("--fps", type=float, default=30.0)
    s.add_argument("--frames", type=_positive_int, default=None,
                   help="frames (default 90; for --mocap, the whole clip)")  # fmt: skip
    s.add_argument("--mocap", type=Path, default=None, help="a .bvh or .amc clip to retarget")
    s.add_argument("--skeleton", type=Path, default=None, help="the .asf skeleton of an .amc clip")
    s.add_argument("--render-scale", type=float, default=1.0,
                   help="render limbs this many times longer than the tracked body")  # fmt: skip
    s.add_argument("--clutter", action="store_true", help="a moving textured object behind")
    s.add_argument("--camera", choices=("follow", "fixed"), default=None,
                   help="a tracking shot or a fixed camera (default: the motion's)")  # fmt: skip
    s.add_argument("--noise", type=float, default=0.0, help="pixel noise sigma, grey levels")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument(
        "--azimuth",
        type=float,
        default=None,
        help="camera azimuth from the right side toward the front, degrees",
    )
    s.add_argument("--distance", type=float, default=3.0, help="camera distance, m")
    s.add_argument("--params", default=None, help="profile the settings name")
    s.add_argument("--vanish", type=int, default=None, metavar="N",
                   help="the person is gone from frame N on (to test lost tracking)")  # fmt: skip
    quiet(s)

    r = sub.add_parser("run", help="track a sequence folder")
    r.add_argument("seq", type=Path)
    r.add_argument("-o", "--output", type=Path, default=None, help="result file (seq/result.npz)")
    r.add_argument("--params", default=None, help="profile or comma-separated joints")
    r.add_argument("--start", type=int, default=None, help="start frame")
    r.add_argument("--direction", choices=("forward", "backward", "both"), default=None)
    r.add_argument("--on-lost", choices=("continue", "stop"), default="continue",
                   help="when tracking is lost: go on (frames marked lost) or stop there")  # fmt: skip
    r.add_argument("--checkpoint-every", type=_positive_int, default=50, metavar="N",
                   help="write a checkpoint every N frames (beside the result)")  # fmt: skip
    r.add_argument("--resume", action="store_true",
                   help="continue from the checkpoint of an interrupted run")  # fmt: skip
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a [track] setting, e.g. --set silhouette=0")  # fmt: skip
    quiet(r)

    e = sub.add_parser("eval", help="accuracy of a result against ground truth")
    e.add_argument("result", type=Path)
    e.add_argument("truth", type=Path)

    o = sub.add_parser("overlay", help="draw the model's outline over the frames")
    o.add_argument("seq", type=Path)
    o.add_argument("--result", type=Path, default=None,
                   help="a result: outline every tracked frame (video, and --sheet)")  # fmt: skip
    o.add_argument("--frame", type=int, default=None, help="without --result: the frame "
                   "to draw the settings' start pose over (default: the start frame)")  # fmt: skip
    o.add_argument("-o", "--output", type=Path, default=None,
                   help="PNG (without --result) or .mp4/.gif (with it)")  # fmt: skip
    o.add_argument("--sheet", type=Path, default=None, help="contact sheet PNG of every Nth frame")
    o.add_argument("--every", type=_positive_int, default=10, help="N for --sheet")
    quiet(o)

    a = sub.add_parser("animate", help="replay a result on the model as MP4 or GIF")
    a.add_argument("result", type=Path)
    a.add_argument("-o", "--output", type=Path, default=None, help="anim.mp4 (or .gif)")
    a.add_argument("--mirror", default="auto", choices=("auto", "half-period", "copy", "none"),
                   help="how the untracked far-side limbs move")  # fmt: skip
    a.add_argument("--view", default="side", choices=("side", "front", "orbit"))
    a.add_argument("--size", type=_size, default=(480, 360))
    quiet(a)

    pl = sub.add_parser("plot", help="plot joint angles, root path, residual, condition number")
    pl.add_argument("result", type=Path)
    pl.add_argument("-o", "--output", type=Path, default=None, help="PNG (beside the result)")
    pl.add_argument("--truth", type=Path, default=None, help="truth.npz to draw beside")
    pl.add_argument("--size", type=_size, default=(1200, 900))

    b = sub.add_parser("bench", help="accuracy and speed on suites of synthetic sequences")
    b.add_argument("--suite", choices=("procedural", "mocap", "all"), default="all")
    b.add_argument("--clips", type=Path, default=None,
                   help="folder of .bvh and .amc/.asf clips (default: ../shared/data/mocap, "
                   "else the procedural suite only)")  # fmt: skip
    b.add_argument("--sizes", type=_sizes, default=[(320, 240), (640, 480)],
                   help="comma-separated WIDTHxHEIGHT (default 320x240,640x480)")  # fmt: skip
    b.add_argument("--profiles", default="paper,full", help="procedural suite: profiles")
    b.add_argument("--frames", type=int, default=None,
                   help="frames per sequence (procedural 300; clips: all, 0)")  # fmt: skip
    b.add_argument("--seeds", type=_seeds, default=(0,),
                   help="comma-separated seeds: each row is the mean over them (default 0)")  # fmt: skip
    b.add_argument("--shuffles", type=_seeds, default=None,
                   help="comma-separated [track] seeds (the choice of sample pixels): each "
                   "sequence is tracked once per shuffle, and each row is the mean over all "
                   "(default: one run, the settings' seed)")  # fmt: skip
    b.add_argument("--work", type=Path, default=Path("mjtrack-bench"), help="sequence cache")
    b.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a [track] setting in every run, e.g. --set ankle_sigma=1.0")  # fmt: skip
    b.add_argument("--markdown", type=Path, default=None)
    b.add_argument("--csv", type=Path, default=None)
    quiet(b)

    it = sub.add_parser("init", help="write the settings of a folder holding just a video or "
                        "frames (fixed camera): find the person, fit the start pose")  # fmt: skip
    it.add_argument("seq", type=Path)
    it.add_argument("--frame", type=int, default=None, help="the start frame (default: where "
                    "the person shows tallest)")  # fmt: skip
    it.add_argument("--fovy", type=float, default=50.0, help="vertical field of view, degrees")
    it.add_argument("--height", type=float, default=1.70, help="the person's height, m")
    it.add_argument("--foreground", choices=("auto", "person", "background"), default="auto",
                    help="how the person's pixels are told: MediaPipe's person segmentation, "
                    "a median background, or auto (the segmentation where MediaPipe is "
                    "installed)")  # fmt: skip
    it.add_argument("--keypoints", choices=("auto", "mediapipe", "none"), default="auto",
                    help="whether MediaPipe's 2-D keypoints tie the model's joints to the "
                    "person (auto: where MediaPipe is installed)")  # fmt: skip

    io_ = sub.add_parser("iou", help="silhouette IoU of a result with the person's pixels "
                         "(as [sequence] foreground tells them)")  # fmt: skip
    io_.add_argument("seq", type=Path)
    io_.add_argument("result", type=Path)
    io_.add_argument("--foreground", choices=("background", "person"), default=None,
                     help="the person's pixels to compare with (default: the settings' "
                     "[sequence] foreground)")  # fmt: skip
    io_.add_argument("--csv", type=Path, default=None,
                     help="also write each frame's IoU and view to this CSV file")  # fmt: skip
    quiet(io_)

    x = sub.add_parser("export", help="write a result as BVH or CSV")
    x.add_argument("result", type=Path)
    x.add_argument("-o", "--output", type=Path, required=True, help="motion.bvh or motion.csv")
    x.add_argument("--format", choices=("bvh", "csv"), default=None, help="default: by suffix")
    x.add_argument("--smooth", type=int, nargs="?", const=9, default=0, metavar="WINDOW",
                   help="Savitzky-Golay filter over WINDOW frames (odd, default 9)")  # fmt: skip
    x.add_argument("--mirror", default="none", choices=("auto", "half-period", "copy", "none"),
                   help="complete the untracked far side first")  # fmt: skip
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    parser = _parser()
    if not argv:  # no command: what the commands are, rather than a one-line complaint
        parser.print_help(sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except MjtrackError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (mjtrack eval ... | head): stop quietly
        _silence_stdout()
        return 141


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that Python's final flush does not fail again."""
    import os

    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (AttributeError, OSError, ValueError):  # not a real file (a test's stand-in)
        pass


def _stream(args):
    return None if getattr(args, "quiet", False) else sys.stderr


def _synth(args) -> int:
    from .motions import MOTIONS
    from .progress import Progress
    from .synth import synthesise

    if args.mocap is None and args.motion not in MOTIONS:
        from .errors import unknown_name

        raise unknown_name("motion", args.motion, MOTIONS, where="--motion")
    if args.skeleton is not None and args.mocap is None:
        raise MjtrackError("--skeleton goes with --mocap CLIP.amc")
    frames = args.frames if args.frames is not None else (0 if args.mocap else 90)
    bar = Progress("synth", frames or 1, _stream(args))
    kw = {} if args.azimuth is None else {"azimuth": args.azimuth}
    synthesise(
        args.out,
        motion=args.motion,
        width=args.size[0],
        height=args.size[1],
        fps=args.fps,
        frames=frames,
        noise=args.noise,
        seed=args.seed,
        distance=args.distance,
        profile=args.params,
        vanish=args.vanish,
        mocap=args.mocap,
        skeleton=args.skeleton,
        render_scale=args.render_scale,
        clutter=args.clutter,
        camera=args.camera,
        progress=lambda n: bar.update(n),
        **kw,
    )
    bar.close()
    print(f"wrote {args.out}")
    return 0


def _track(seq_path: Path, out: Path, *, stream=None, overrides=None, **kw):
    """Track a sequence and write the result (also when interrupted: a partial result)."""
    from .progress import Progress
    from .run import run_sequence, write_result
    from .sequence import Sequence

    seq = Sequence(seq_path, track=overrides)
    bars: dict[str, Progress] = {}  # each begun at its first step: the fit's, then the track's

    def progress(label: str):
        def update(done: int, total: int) -> None:
            if label not in bars:
                for bar in bars.values():  # the one before is done
                    bar.close()
                bars.clear()
                bars[label] = Progress(label, total, stream)
            bars[label].update(done, total)

        return update

    warnings = []
    res = run_sequence(seq, warn=warnings.append, on_progress=progress("track"),
                       on_fit_progress=progress("fit limbs"), **kw)  # fmt: skip
    for bar in bars.values():
        bar.close()
    write_result(out, res.arrays)
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    return seq, res


def _summary(res) -> str:
    from .result import throughput

    a = res.arrays
    ms = a["ms"][1:]
    status = a["status"]
    counts = {s: int(np.sum(status == s)) for s in ("ok", "degraded", "lost")}
    stage = np.median(a["stage_ms"][1:], axis=0) if len(ms) else np.zeros(4)
    lost = np.flatnonzero(status == "lost")
    lines = [
        f"frames tracked       {len(a['frames'])} ({', '.join(f'{v} {k}' for k, v in counts.items())})",
        f"parameters           {len(a['param_names'])}: {', '.join(a['param_names'])}",
        f"speed                {1000 / np.median(ms):.1f} frames/s (median {np.median(ms):.1f} ms/frame),"
        f" {throughput(ms):.1f} over all frames (slowest {np.max(ms):.0f} ms)"
        if len(ms)
        else "speed                -",
        "stages (median ms)   "
        + ", ".join(f"{n} {v:.2f}" for n, v in zip(a["stage_names"], stage, strict=True)),
    ]
    if res.limbs is not None:
        lines.append(f"limb lengths         {res.limbs.summary()}")
    if len(lost):
        lines.append(f"tracking lost from frame {a['frames'][lost[0]]}"
                     + (" (stopped there)" if bool(a["partial"]) else ""))  # fmt: skip
    return "\n".join(lines)


def _run(args) -> int:
    from .settings import parse_override

    out = args.output or args.seq / "result.npz"
    checkpoint = out.with_name(out.stem + ".checkpoint.npz")
    overrides = dict(parse_override(s) for s in args.set)
    seq, res = _track(args.seq, out, params=args.params, start=args.start, overrides=overrides,
                      direction=args.direction, on_lost=args.on_lost, checkpoint=checkpoint,
                      checkpoint_every=args.checkpoint_every, resume=args.resume,
                      stream=_stream(args))  # fmt: skip
    print(_summary(res))
    if res.track.partial and not any(lg.status == "lost" for lg in res.track.logs):
        print(f"error: interrupted: wrote a partial result ({len(res.track.frames)} frames) to "
              f"{out}; mjtrack run {args.seq} --resume continues", file=sys.stderr)  # fmt: skip
        return 130
    checkpoint.unlink(missing_ok=True)
    print(f"wrote {out}")
    return 0


def _eval(args) -> int:
    from .evaluate import evaluate
    from .result import load_npz, model_of

    result = load_npz(args.result, "result")
    truth = load_npz(args.truth, "truth")
    print(evaluate(model_of(result), result, truth).summary())
    return 0


def _overlay(args) -> int:
    from .io import write_image
    from .overlay import STATUS_COLOURS, draw_outline
    from .sequence import Sequence

    seq = Sequence(args.seq)
    if args.result is None:
        frame = seq.start if args.frame is None else args.frame
        if frame not in seq.frames:
            raise MjtrackError(
                f"--frame {frame}: not a frame of {seq.folder} "
                f"(frames {seq.frames[0]} to {seq.frames[-1]})"
            )
        if args.sheet is not None:
            raise MjtrackError("--sheet needs --result")
        img = draw_outline(seq.source.read(frame), seq.model, seq.q0, seq.camera_at(frame))
        out = args.output or seq.folder / f"overlay_{frame:06d}.png"
        write_image(out, img)
        print(f"wrote {out} (the start pose of {seq.settings_path.name} over frame {frame})")
        return 0
    from .camera import Camera
    from .progress import Progress
    from .result import load_npz, model_of
    from .video import contact_sheet, write_video

    res = load_npz(args.result, "result")
    model = model_of(res)
    frames = [int(f) for f in res["frames"]]
    missing = [f for f in frames if f not in seq.frames]
    if missing:
        raise MjtrackError(f"{args.result}: frame {missing[0]} is not in {seq.folder}")
    w, h = (int(v) for v in res["camera_size"])
    focal = float(res["camera_focal"])
    status = [str(s) for s in res["status"]]

    def drawn(i):  # (the outline coloured by the frame's status, as the plot marks it)
        cam = Camera(w, h, focal, res["camera_pos"][i], res["camera_rot"][i])
        return draw_outline(seq.source.read(frames[i]), model, res["qpos"][i], cam,
                            bodies=res["bodies"],
                            colour=STATUS_COLOURS.get(status[i], STATUS_COLOURS["ok"]))  # fmt: skip

    bar = Progress("overlay", len(frames), _stream(args))

    def video_frames():
        for i in range(len(frames)):
            yield drawn(i)
            bar.update()

    out = args.output or args.result.with_name(args.result.stem + "_overlay.mp4")
    n = write_video(out, video_frames(), float(res["fps"]))
    bar.close()
    print(f"wrote {out} ({n} frames)")
    if args.sheet is not None:
        picks = list(range(0, len(frames), args.every))
        sheet = contact_sheet(
            [drawn(i) for i in picks],
            labels=[f"frame {frames[i]}" + ("" if status[i] == "ok" else f", {status[i]}")
                    for i in picks],
        )  # fmt: skip
        write_image(args.sheet, sheet)
        print(f"wrote {args.sheet} ({len(picks)} frames, every {args.every})")
    return 0


def _animate(args) -> int:
    from .animate import animate
    from .progress import Progress
    from .result import load_npz

    res = load_npz(args.result, "result")
    out = args.output or args.result.with_name(args.result.stem + "_anim.mp4")
    bar = Progress("animate", len(res["frames"]), _stream(args))
    n, mode = animate(res, out, mirror=args.mirror, view=args.view, width=args.size[0],
                      height=args.size[1], progress=bar.update)  # fmt: skip
    bar.close()
    print(f"mirror: {mode}")
    print(f"wrote {out} ({n} frames, {n / float(res['fps']):.2f} s)")
    return 0


def _plot(args) -> int:
    from .plot import plot_result
    from .result import load_npz

    res = load_npz(args.result, "result")
    truth = load_npz(args.truth, "truth") if args.truth else None
    out = args.output or args.result.with_suffix(".png")
    plot_result(res, out, truth=truth, width=args.size[0], height=args.size[1])
    print(f"wrote {out}")
    return 0


def _bench(args) -> int:
    from . import bench
    from .settings import parse_override

    overrides = dict(parse_override(s) for s in args.set)
    if args.shuffles is not None and "seed" in overrides:
        raise MjtrackError("--shuffles and --set seed= both choose the sample pixels: give one")
    # said in each table's title: "(--set a=1 --set b=2 --shuffles 0,1)"
    said = [f"--set {s}" for s in args.set]
    if args.shuffles is not None:
        said.append("--shuffles " + ",".join(map(str, args.shuffles)))
    setting = " ({})".format(" ".join(said)) if said else ""
    sizes = args.sizes
    log = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    args.work.mkdir(parents=True, exist_ok=True)
    tables = []
    if args.suite in ("procedural", "all"):
        cols, rows = bench.procedural_suite(args.work, sizes, args.profiles.split(","),
                                            args.frames or 300, log=log, seeds=args.seeds,
                                            options=overrides, shuffles=args.shuffles)  # fmt: skip
        tables.append(("procedural motions" + setting, cols, rows))
    if args.suite in ("mocap", "all"):
        clips = bench.clips_in(args.clips) if args.clips else bench.default_clips()
        if not clips:
            if args.suite == "mocap":
                raise MjtrackError(
                    f"--clips {args.clips or '../shared/data/mocap'}: no clips there"
                )
            log("# no motion capture clips (../shared/data/mocap is absent): procedural only")
        else:
            cols, rows, ccols, crows = bench.mocap_suite(
                args.work, clips, sizes, args.frames or 0, log=log, seeds=args.seeds,
                options=overrides, shuffles=args.shuffles)  # fmt: skip
            tables.append(("motion capture clips, full profile" + setting, cols, rows))
            tables.append(("the paper's comparisons (clean, full profile)" + setting, ccols,
                           crows))  # fmt: skip
    print(bench.write_tables(tables, args.markdown, args.csv))
    return 0


def _init(args) -> int:
    from . import person
    from .init import initialise
    from .settings import SETTINGS_FILE

    if (args.seq / SETTINGS_FILE).exists():
        raise MjtrackError(f"{args.seq / SETTINGS_FILE}: already there; remove it to set up again")
    out = initialise(args.seq, frame=args.frame, fovy=args.fovy, height=args.height,
                     foreground=args.foreground, keypoints=args.keypoints)  # fmt: skip
    s = out["settings"]["sequence"]
    print(f"foreground           {s['foreground']}" + (
        " (MediaPipe's person segmentation)" if s["foreground"] == "person"
        else " (a median background)"))  # fmt: skip
    print(f"keypoints            {s['keypoints']}" + (
        " (MediaPipe's 2-D keypoints)" if s["keypoints"] == "mediapipe"
        else "" if person.available() else f" (for MediaPipe's: {person.INSTALL_HINT})"))  # fmt: skip
    print(f"start frame {out['frame']}: silhouette fit IoU {out['iou']:.3f}")
    overlay = args.seq / f"init_{out['frame']:06d}.png"
    print(f"wrote {args.seq / SETTINGS_FILE} and {overlay}")
    return 0


def _iou(args) -> int:
    from .background import silhouette_iou
    from .io import check_folder, write_text
    from .progress import Progress
    from .result import load_npz
    from .sequence import Sequence

    res = load_npz(args.result, "result")
    if args.csv is not None:
        check_folder(args.csv)  # before the work
    bar = Progress("iou", len(res["frames"]), _stream(args))
    seq = Sequence(args.seq, foreground=args.foreground)
    scores = silhouette_iou(seq, res, progress=bar.update)
    bar.close()
    print(scores.summary())
    if args.csv is not None:
        write_text(args.csv, scores.csv())
        print(f"wrote {args.csv} ({len(scores.frames)} frames)")
    return 0


def _export(args) -> int:
    from .export import export
    from .result import load_npz

    res = load_npz(args.result, "result")
    fmt = export(res, args.output, fmt=args.format, smooth_window=args.smooth, mirror=args.mirror)
    smoothed = f", smoothed over {args.smooth} frames" if args.smooth else ""
    print(
        f"wrote {args.output} ({fmt.upper()}, {len(res['frames'])} frames at {float(res['fps']):g} fps{smoothed})"
    )
    return 0


def _demo(args) -> int:
    import shutil

    from .evaluate import evaluate
    from .io import write_image
    from .overlay import draw_outline
    from .result import load_npz, model_of

    out: Path = args.out
    seq_dir = out / "seq"
    if seq_dir.exists():
        shutil.rmtree(seq_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    _synth(
        argparse.Namespace(
            out=seq_dir,
            motion=args.motion,
            size=args.size,
            fps=30.0,
            frames=args.frames,
            noise=0.0,
            seed=0,
            azimuth=None,
            distance=3.0,
            params=args.params,
            quiet=args.quiet,
            vanish=None,
            mocap=None,
            skeleton=None,
            render_scale=1.0,
            clutter=False,
            camera=None,
        )
    )
    print(
        f"synthesised {args.frames} frames of '{args.motion}' in {time.perf_counter() - t0:.1f} s"
    )
    result_path = out / "result.npz"
    seq, res = _track(seq_dir, result_path, stream=_stream(args))
    print(_summary(res))
    ev = evaluate(model_of(res.arrays), res.arrays, load_npz(seq.truth_path(), "truth"))
    print(ev.summary())
    # A contact sheet of the tracked parts' outline over six frames.
    a = res.arrays
    picks = list(range(0, len(a["frames"]), max(1, len(a["frames"]) // 6)))[:6]
    tiles = [
        draw_outline(
            seq.source.read(int(a["frames"][i])),
            seq.model,
            a["qpos"][i],
            seq.camera_at(int(a["frames"][i])),
            bodies=a["bodies"],
        )
        for i in picks
    ]
    rows = [np.hstack(tiles[i : i + 3]) for i in range(0, len(tiles) - len(tiles) % 3 or 1, 3)]
    sheet = np.vstack(rows) if len(tiles) >= 3 else np.hstack(tiles)
    write_image(out / "overlay_sheet.png", sheet)
    print(f"wrote {result_path} and {out / 'overlay_sheet.png'}")
    return 0


_COMMANDS = {
    "demo": _demo,
    "synth": _synth,
    "run": _run,
    "eval": _eval,
    "overlay": _overlay,
    "animate": _animate,
    "plot": _plot,
    "export": _export,
    "bench": _bench,
    "iou": _iou,
    "init": _init,
}

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
