"""The ``scandet`` command line: one console script, one sub-command per verb.

Exit status: 0 on success, 2 on bad input with a one-line reason on stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from pathlib import Path

EXIT_BAD_INPUT = 2


class BadInput(Exception):
    """A user error: reported as one line on stderr with exit status 2."""


def _convert(args: argparse.Namespace) -> int:
    from app.convert import convert_scan

    summary = convert_scan(
        Path(args.scan),
        Path(args.out),
        direction=args.direction,
        fill=not args.no_fill,
        reader_options=_reader_options(args),
    )
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"{args.scan}: {summary['n_beam']}x{summary['n_rot']} image, "
            f"{summary['valid_fraction']:.1%} valid, {summary['points']} points, "
            f"holes filled in {summary['hole_fill_passes']} passes, "
            f"BA {summary['direction']} -> {args.out}"
        )
    return 0


#: Which reader options each scan format takes (CLI option name -> reader keyword).
_READER_OPTIONS = {
    ".npz": {},
    ".3d": {"n_beam": "n_beam", "min_range": "min_range", "max_range": "max_range"},
    ".ply": {
        "resolution_deg": "resolution_deg",
        "up_axis": "up_axis",
        "forward_axis": "forward_axis",
        "max_range": "max_range",
    },
}
_READER_OPTIONS[".pcd"] = _READER_OPTIONS[".ply"]


def _reader_options(args: argparse.Namespace) -> dict:
    """The reader keywords given on the command line; an option that the scan's format
    does not take is an error rather than silently ignored."""
    accepted = _READER_OPTIONS.get(Path(args.scan).suffix.lower(), {})
    options = {}
    for name in ("n_beam", "min_range", "max_range", "resolution_deg", "up_axis", "forward_axis"):
        value = getattr(args, name)
        if value is None:
            continue
        if name not in accepted:
            flag = "--" + name.replace("_", "-")
            raise BadInput(f"{flag} does not apply to {Path(args.scan).suffix or 'this'} scans")
        options[accepted[name]] = value
    return options


def _positive(kind: type) -> Callable[[str], float]:
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a {kind.__name__}: {text!r}") from None
        if not 0 < value < math.inf:
            raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
        return value

    return parse


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return value


def _resolution(text: str) -> tuple[float, float]:
    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number or a pair of numbers: {text!r}") from None
    if len(values) not in (1, 2) or min(values) <= 0:
        raise argparse.ArgumentTypeError(f"expected one or two positive degrees, got {text!r}")
    return (values[0], values[-1])


def _worker(args: argparse.Namespace) -> int:
    from workers.pool import run_worker

    if args.nthreads < 1:
        raise BadInput(f"--nthreads must be at least 1, got {args.nthreads}")
    run_worker(args.scheduler, args.nthreads)
    return 0


def _serve(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from app.server import serve
    from app.settings import Settings

    overrides = {"host": args.host, "port": args.port, "data_dir": args.data_dir}
    try:
        settings = Settings(**{k: v for k, v in overrides.items() if v is not None})
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(map(str, e['loc'])) or 'settings'}: {e['msg']}"
            for e in exc.errors()
            if e["type"] != "default_factory_not_called"  # follows from another error
        )
        raise BadInput(f"invalid settings (SCANDET_* or options): {problems}") from None
    serve(settings)
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from models.sim.laser_dataset import check_difficult
    from models.sim.presets import PRESETS, generate

    preset = PRESETS.get(args.preset)
    if preset is None:
        raise BadInput(f"unknown preset {args.preset!r}; expected one of {sorted(PRESETS)}")
    if preset.sensor != args.sensor:
        raise BadInput(f"preset {args.preset!r} is for the {preset.sensor}, not the {args.sensor}")
    options = {}
    if args.frames_per_view is not None:
        if args.preset != "fusion":
            raise BadInput("--frames-per-view applies to the fusion preset only")
        options["frames_per_view"] = args.frames_per_view
    if args.difficult is not None:
        if preset.sensor != "laser":
            raise BadInput("--difficult applies to the laser presets only")
        try:
            check_difficult(args.difficult)
        except ValueError as exc:
            raise BadInput(f"--difficult: {exc}") from None
        if args.difficult:  # 0 flags nothing: the default dataset, bytes and all
            options["difficult"] = args.difficult
    total = preset.default_scenes if args.scenes is None else args.scenes
    with tqdm(total=total, unit="sample", disable=args.quiet or None, desc=args.preset) as bar:
        manifest = generate(
            args.preset,
            Path(args.out),
            args.seed,
            args.scenes,
            args.workers,
            bar.update,
            **options,
        )
    if not args.quiet:
        print(json.dumps(manifest))
    return 0


def _render(args: argparse.Namespace) -> int:
    import cv2

    from models.dataset.contact_sheet import contact_sheet

    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".jpg", ".jpeg"):
        raise BadInput(f"--out {out}: write the contact sheet as .png or .jpg")
    sheet = contact_sheet(Path(args.dir), columns=args.columns, limit=args.limit)
    if not cv2.imwrite(str(out), sheet):
        raise BadInput(f"cannot write {out}")
    return 0


def _experiment(args: argparse.Namespace) -> int:
    import os

    from workers.experiments import EXPERIMENTS

    run = EXPERIMENTS.get(args.name)
    if run is None:
        raise BadInput(f"unknown experiment {args.name!r}; expected one of {sorted(EXPERIMENTS)}")
    reduced = args.reduced or os.environ.get("SCANDET_CI_REDUCED") == "1"
    report = run(Path(args.out), reduced)
    if not args.quiet:
        print(json.dumps(report))
    return 0


def _views(text: str) -> int:
    value = _positive(int)(text)
    if value < 2:
        raise argparse.ArgumentTypeError("a multiview detector needs at least 2 views")
    return value


def _band(text: str) -> tuple[float, float]:
    try:
        low, high = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH scores, got {text!r}") from None
    if low > high:
        raise argparse.ArgumentTypeError(f"LOW must not exceed HIGH, got {text!r}")
    return (low, high)


def _fraction(closed: bool, with_zero: bool = False):
    """A number in (0, 1), or (0, 1] when ``closed``; 0 is allowed too ``with_zero``."""
    interval = ("[0" if with_zero else "(0") + (", 1]" if closed else ", 1)")

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        low_ok = value >= 0.0 if with_zero else value > 0.0
        if not (low_ok and (value < 1.0 or (closed and value == 1.0))):
            raise argparse.ArgumentTypeError(f"expected a number in {interval}, got {text!r}")
        return value

    return parse


@contextmanager
def _stage_bars(quiet: bool):
    """A :data:`models.progress.Progress` that draws one progress bar per stage on
    stderr (none when ``quiet`` or stderr is not a terminal)."""
    from tqdm import tqdm

    current = {}

    def report(stage: str, done: int, total: int) -> None:
        if current.get("stage") != stage or done < current["bar"].n:  # a new stage
            if "bar" in current:
                current["bar"].close()
            current["bar"] = tqdm(total=total, desc=stage, disable=quiet or None)
            current["stage"] = stage
        bar = current["bar"]
        bar.update(done - bar.n)

    try:
        yield report
    finally:
        if "bar" in current:
            current["bar"].close()


def _train(args: argparse.Namespace) -> int:
    from models.detection.detector import DetectionSettings
    from workers.detectors import train_detector

    options = {
        key: getattr(args, key)
        for key in (
            "n_fragments",
            "n_rounds",
            "n_thresholds",
            "search",
            "learning_rate",
            "n_members",
            "probes",
            "bootstrap_rounds",
            "mask_radius",
            "use_range",
            "use_height",
        )
        if getattr(args, key) is not None
    }
    given = {
        "threshold": args.threshold,
        "score_sigma": args.score_sigma,
        "mirror_average": args.mirror_average,
    }
    settings = DetectionSettings(
        low_confidence=args.low_confidence,
        **{key: value for key, value in given.items() if value is not None},
    )
    reclassify = None
    if args.reclassify:
        reclassify = {
            "n_rounds": args.reclassify_rounds,
            "majority_share": args.rus,
            "base": args.reclassify_base,
            "precision": args.precision,
            "features": args.reclassify_features,
        }
    with _stage_bars(args.quiet) as progress:
        summary = train_detector(
            Path(args.dataset),
            Path(args.out),
            split=args.split,
            classes=tuple(args.classes.split(",")),
            n_views=args.views,
            image_kind=args.image,
            seed=args.seed,
            settings=settings,
            reclassify=reclassify,
            calibrate=args.calibrate,
            mirror_scans=args.mirror_scans,
            progress=progress,
            **options,
        )
    if args.json:
        print(json.dumps(summary))
    elif not args.quiet:
        training = summary["training"]
        members = training["n_members"]
        ensemble = f"({members} members of {training['n_rounds']}) " if members > 1 else ""
        print(
            f"{args.out}: {len(summary['labels'])} labels ({', '.join(summary['classes'])}"
            f"{f', {args.views} views' if args.views else ''}), {summary['n_rounds']} rounds "
            f"{ensemble}on {summary['n_fragments']} fragments"
            f"{f' and {n} probes' if (n := summary.get('n_probes')) else ''}, "
            f"{training['dataset']['names']} scans ({training['dataset']['split']})"
            f"{' and their mirror images' if training['mirror_scans'] else ''}, "
            f"{summary['seconds']} s"
        )
        if summary["reclassification"] is not None:
            stages = summary["reclassification"]["classes"]
            windows = (f"{name} {c['window'][0]}x{c['window'][1]}" for name, c in stages.items())
            print("reclassifiers: " + ", ".join(windows))
        if summary["calibration"] is not None:
            print("scores calibrated per (class, pyramid level)")
    return 0


def _add_detection_options(parser: argparse.ArgumentParser) -> None:
    """``detect`` / ``evaluate``'s run options: ``--threshold``, ``--no-reclassify``,
    ``--uncalibrated``, ``--keep-rejected`` and ``--skip-gate range|height``
    (repeatable: run a trained detector without it)."""
    from models.detection.detector import GATES

    parser.add_argument("--threshold", type=_finite, default=None, help="override the model's")
    parser.add_argument(
        "--no-reclassify", dest="reclassify", action="store_false", help="voting stage only"
    )
    parser.add_argument(
        "--uncalibrated",
        dest="calibrated",
        action="store_false",
        help="rank by the voting score even if the model is calibrated (train --calibrate)",
    )
    parser.add_argument(
        "--keep-rejected",
        action="store_true",
        help="keep the boxes the second stage rejects, as stage 'rejected', scored below "
        "every kept box (docs/RECLASSIFICATION.md)",
    )
    parser.add_argument(
        "--max-detections",
        type=_positive(int),
        default=None,
        help="pass at most this many of the voting stage's best boxes on (default: the "
        "model's, 3000)",
    )
    parser.add_argument(
        "--skip-gate",
        dest="skip_gates",
        action="append",
        choices=GATES,
        default=[],
        help="do not apply this gate of the model (repeatable; docs/DETECTION.md)",
    )


def _detection_options(args: argparse.Namespace):
    """``detect`` / ``evaluate``'s run options (:func:`_add_detection_options`) as
    :class:`~workers.detectors.DetectionOptions`."""
    from workers.detectors import DetectionOptions

    return DetectionOptions.of(args)


def _detect(args: argparse.Namespace) -> int:
    from workers.detectors import detect_files

    scans = [Path(s) for s in args.scans]
    options = _detection_options(args)
    results = detect_files(Path(args.model), scans, segment=args.segment, options=options)
    for result in results:
        if args.json:
            print(json.dumps(result))
            continue
        shown = result["detections"][: args.top]
        more = len(result["detections"]) - len(shown)
        print(
            f"{result['scan']}: {len(result['detections'])} detections"
            + (f" (the best {len(shown)}; --json for all)" if more else "")
        )
        for d in shown:
            box = " ".join(f"{v:.0f}" for v in d["box"])
            view = "" if d["view"] is None else f" view {d['view']}"
            points = f"  {d['points']} points" if "points" in d else ""
            print(f"  {d['label']:<8} {d['score']:8.3f}  [{box}]{view}  {d['stage']}{points}")
    return 0


def _segment(args: argparse.Namespace) -> int:
    from models.rgbd.frame import floor_plane_from_pose, read_frame
    from models.rgbd.segmentation import SegmentationSettings
    from workers.recognizers import segmentation_result

    frame = read_frame(args.frame)
    plane = None
    if args.pose is not None:
        height, pitch, roll = args.pose
        plane = floor_plane_from_pose({"height_m": height, "pitch_deg": pitch, "roll_deg": roll})
    settings = SegmentationSettings(cell_m=args.cell, max_range_m=args.max_range)
    result = segmentation_result(frame, plane, settings)
    if args.json:
        print(json.dumps(result))
        return 0
    hypotheses = result["hypotheses"]
    elapsed_ms = result["timings_ms"]["segment"]
    print(f"{args.frame}: {len(hypotheses)} object hypotheses ({elapsed_ms} ms)")
    for index, hypothesis in enumerate(hypotheses):
        box = hypothesis["box3d"]
        centre = " ".join(f"{v:.2f}" for v in box["center"])
        extent = " ".join(f"{v:.2f}" for v in box["extent"])
        print(
            f"  {index:2d}  {hypothesis['n_points']:7d} points  centre [{centre}] m  "
            f"size [{extent}] m"
        )
    return 0


def _recognition_settings(args: argparse.Namespace):
    from models.rgbd.recognition import RecognitionSettings

    return RecognitionSettings(
        modalities=tuple(m.strip() for m in args.modalities.split(",") if m.strip()),
        n_words=args.words,
        surflet_pairs=args.pairs,
        hidden=args.hidden,
        rejection_threshold=args.rejection,
        min_match_iou=args.min_match_iou,
        seed=args.seed,
    )


def _train_recognizer(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from workers.recognizers import train_recognizer

    settings = _recognition_settings(args)
    with tqdm(unit="frame", disable=args.quiet or None, desc="describe") as bar:
        summary = train_recognizer(
            Path(args.dataset), Path(args.out), args.split, settings, args.workers, bar.update
        )
    if args.json:
        print(json.dumps(summary))
    elif not args.quiet:
        counts = ", ".join(f"{c} {n}" for c, n in summary["training"]["examples"].items())
        dataset = summary["training"]["dataset"]
        print(
            f"{args.out}: {'+'.join(summary['modalities'])} on {dataset['frames']} frames "
            f"({dataset['split']}): {counts}; {len(summary['left_out'])} objects not "
            f"segmented; {summary['seconds']} s"
        )
    return 0


def _recognize(args: argparse.Namespace) -> int:
    from workers.recognizers import recognize_files

    for result in recognize_files(Path(args.model), [Path(f) for f in args.frames], args.threshold):
        if args.json:
            print(json.dumps(result))
            continue
        hypotheses = result["hypotheses"]
        print(f"{result['frame']}: {len(hypotheses)} object hypotheses")
        for index, h in enumerate(hypotheses):
            best = max(h["probabilities"], key=h["probabilities"].get)
            label = h["label"] if h["label"] is not None else f"rejected ({best}?)"
            box = " ".join(str(v) for v in h["box"])
            print(f"  {index:2d}  {label:<20} {h['score']:.3f}  [{box}]  {h['n_points']} points")
    return 0


def _evaluate_recognizer(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from workers.recognizers import evaluate_recognizer

    with tqdm(unit="frame", disable=args.quiet or None, desc="evaluate") as bar:
        report = evaluate_recognizer(
            Path(args.model),
            Path(args.dataset),
            Path(args.out),
            args.split,
            args.workers,
            bar.update,
        )
    if not args.quiet:
        accepted = report["accuracy_accepted"]
        print(
            f"accuracy {report['accuracy']:.3f} on {report['n_objects']} objects "
            f"({len(report['left_out'])} not segmented); at threshold "
            f"{report['rejection_threshold']}: {report['accepted']:.0%} accepted, "
            f"{'-' if accepted is None else f'{accepted:.3f}'} right -> {args.out}"
        )
    return 0


def _ap(value) -> str:
    return "-" if value is None else f"{value:.3f}"


def _evaluate(args: argparse.Namespace) -> int:
    from workers.detectors import evaluate_detector

    with _stage_bars(args.quiet) as progress:
        report = evaluate_detector(
            Path(args.model),
            Path(args.dataset),
            Path(args.out),
            args.split,
            progress,
            protocol=args.protocol,
            options=_detection_options(args),
        )
    if not args.quiet:
        aps = ", ".join(f"{name} {_ap(c['ap'])}" for name, c in report["classes"].items())
        images = report["dataset"]["images"]
        print(f"mAP {_ap(report['map'])} ({aps}) on {images} scans, {args.protocol} -> {args.out}")
    return 0


def _openapi(args: argparse.Namespace) -> int:
    from app.openapi_export import render_openapi_yaml

    text = render_openapi_yaml()
    if args.out == "-":
        sys.stdout.write(text)
    else:
        Path(args.out).write_text(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    from models.detection.images import IMAGE_KINDS
    from models.detection.training import DEFAULT_CLASSES
    from models.reclassify.cascade import CASCADE_DEFAULTS
    from models.rgbd.segmentation import SegmentationSettings
    from models.scan.bearing_angle import Direction
    from workers.detectors import PROTOCOLS

    parser = argparse.ArgumentParser(
        prog="scandet", description="Detection for indoor 3-D laser scans and RGB-D frames."
    )
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")

    serve = verbs.add_parser("serve", help="run the HTTP service")
    serve.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="port (default 8000)")
    serve.add_argument("--data-dir", default=None, help="SQLite file and blobs (default ./data)")
    serve.set_defaults(handler=_serve)

    worker = verbs.add_parser(
        "worker", help="join a Dask cluster as a worker for the service's tasks"
    )
    worker.add_argument("scheduler", help="the scheduler's address, e.g. tcp://scheduler:8786")
    worker.add_argument(
        "--nthreads", type=int, default=1, help="tasks run at once (default 1; one per core)"
    )
    worker.set_defaults(handler=_worker)

    convert = verbs.add_parser(
        "convert",
        help="polar scan -> BA, depth, mask, reflectance images and points",
        description="Write ba.png, ba.npy, depth.png (uint16 mm), depth.npy (float32 m), "
        "mask.png, reflectance.png (if the scan has it) and points.ply into --out.",
    )
    convert.add_argument("scan", help="a .npz scan, a 3DTK .3d scan, or a .ply/.pcd cloud")
    convert.add_argument("--out", required=True, help="output folder (created)")
    convert.add_argument(
        "--direction",
        choices=[d.value for d in Direction],
        default=Direction.vertical.value,
        help="BA neighbour: vertical = along the scan line (the paper's BA image)",
    )
    convert.add_argument(
        "--no-fill", action="store_true", help="keep holes (NaN) instead of 5x5 median filling"
    )
    convert.add_argument("--json", action="store_true", help="print the summary as JSON")
    cloud = convert.add_argument_group("point clouds (.ply/.pcd) and .3d scans")
    cloud.add_argument(
        "--resolution-deg",
        type=_resolution,
        default=None,
        metavar="DEG[,DEG]",
        help="polar grid cell size: one value, or theta,phi (default 0.5)",
    )
    cloud.add_argument(
        "--up-axis",
        default=None,
        help="the cloud's up axis (default +z; --up-axis=-y for a camera)",
    )
    cloud.add_argument(
        "--forward-axis",
        default=None,
        help="the cloud's forward axis (default +y; +z for a camera)",
    )
    cloud.add_argument(
        "--max-range", type=_positive(float), default=None, help="metres; farther = no return"
    )
    cloud.add_argument(
        "--min-range", type=_positive(float), default=None, help=".3d: metres; nearer = no return"
    )
    cloud.add_argument(
        "--n-beam", type=_positive(int), default=None, help=".3d: beams per scan line"
    )
    convert.set_defaults(handler=_convert)

    simulate = verbs.add_parser(
        "simulate", help="generate a synthetic dataset (scans or RGB-D frames with truth)"
    )
    simulate.add_argument("sensor", choices=["laser", "rgbd"])
    simulate.add_argument("--preset", required=True, help="dut3d, dut3d-multiview, fusion")
    simulate.add_argument("--out", required=True, help="output folder (created)")
    simulate.add_argument("--seed", type=int, default=0, help="same seed, same bytes")
    simulate.add_argument(
        "--scenes",
        type=_positive(int),
        default=None,
        help="number of samples (default: the preset's)",
    )
    simulate.add_argument("--workers", type=_positive(int), default=2, help="processes")
    simulate.add_argument(
        "--frames-per-view",
        type=_positive(int),
        default=None,
        help="fusion: frames per object and view (default 4; the paper took 100)",
    )
    simulate.add_argument(
        "--difficult",
        type=float,
        default=None,
        metavar="SEEN",
        help="laser: flag objects difficult (LabelMe flag) when less than SEEN of them is "
        "visible or more than 1 - SEEN lies outside the field of view (e.g. 0.5; default "
        "and 0: no flags)",
    )
    simulate.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    simulate.set_defaults(handler=_simulate)

    render = verbs.add_parser("render", help="contact sheet of a dataset folder's images")
    render.add_argument("dir", help="dataset folder: NAME.json beside NAME.npz or NAME.color.png")
    render.add_argument("--out", required=True, help="PNG to write")
    render.add_argument("--columns", type=_positive(int), default=4)
    render.add_argument("--limit", type=_positive(int), default=24, help="items at most")
    render.set_defaults(handler=_render)

    experiment = verbs.add_parser(
        "experiment", help="reproduce a table or figure; results and plots into --out"
    )
    experiment.add_argument("name", help="an experiment of docs/EXPERIMENTS.md, e.g. fig4b")
    experiment.add_argument("--out", required=True, help="folder for NAME.json and plots")
    experiment.add_argument(
        "--reduced", action="store_true", help="a smaller, faster run (also SCANDET_CI_REDUCED=1)"
    )
    experiment.add_argument("--quiet", action="store_true", help="no summary on stdout")
    experiment.set_defaults(handler=_experiment)

    train = verbs.add_parser(
        "train",
        help="train a detector on a dataset folder; writes MODEL.npz + MODEL.json",
        description="Fragments + JointBoost (paper 000) on the BA images of a dataset "
        "folder (NAME.npz + LabelMe NAME.json). Defaults are the paper's (2400 "
        "fragments, 150 rounds, 400 thresholds, exhaustive subset search) plus the "
        "additions of docs/DETECTION.md (range and height gates, ...).",
    )
    train.add_argument("dataset", help="dataset folder")
    train.add_argument("--out", required=True, help="MODEL.npz to write (+ MODEL.json)")
    train.add_argument(
        "--split", default=None, help="SPLIT.txt of names (default train if present; all)"
    )
    train.add_argument(
        "--classes", default=",".join(DEFAULT_CLASSES), help="comma-separated labels to learn"
    )
    train.add_argument(
        "--search",
        choices=["exhaustive", "best_first", "naive_best_first", "pair_best_first", "none"],
        default=None,
        help="shared-stump subset search (none = no sharing; default exhaustive)",
    )
    train.add_argument("--rounds", dest="n_rounds", type=_positive(int), default=None)
    train.add_argument("--thresholds", dest="n_thresholds", type=_positive(int), default=None)
    train.add_argument(
        "--learning-rate",
        dest="learning_rate",
        type=_fraction(closed=True),
        default=None,
        help="JointBoost shrinkage in (0, 1] (default 1, the paper's; 0.25 with --rounds 600 "
        "generalises better, docs/DETECTION.md)",
    )
    train.add_argument("--fragments", dest="n_fragments", type=_positive(int), default=None)
    train.add_argument(
        "--members",
        dest="n_members",
        type=_positive(int),
        default=None,
        help="an ensemble: train this many JointBoost models, each with its own fragments "
        "and negatives, and score their mean (default 1; 3 adds ~0.03 cropped mAP at 3x "
        "the fit and detection time, docs/DETECTION.md)",
    )
    train.add_argument(
        "--probes",
        action="store_true",
        default=None,
        help="add metric probes (height above the floor, depth steps at fixed offsets) to "
        "the fragments; needs a depth or height channel (--image bearing_angle+depth+height, "
        "docs/DETECTION.md)",
    )
    train.add_argument(
        "--bootstrap",
        dest="bootstrap_rounds",
        type=int,
        default=None,
        help="hard-negative mining rounds (default 0: it did not help, docs/DETECTION.md)",
    )
    train.add_argument(
        "--mask-radius",
        dest="mask_radius",
        type=int,
        default=None,
        help="each fragment votes through a (2 m + 1) square mask (default 0: a delta)",
    )
    train.add_argument(
        "--views", type=_views, default=None, help="multiview: view groups per class (12, 6, 4, 2)"
    )
    train.add_argument(
        "--image",
        choices=IMAGE_KINDS,
        default="bearing_angle",
        help="the scan image to detect on: the paper's BA, depth, both as two channels, or "
        "both with the height above the floor (for --probes)",
    )
    train.add_argument(
        "--no-range-gate",
        dest="use_range",
        action="store_false",
        default=None,
        help="no scale-from-range gate (docs/DETECTION.md)",
    )
    train.add_argument(
        "--no-height-gate",
        dest="use_height",
        action="store_false",
        default=None,
        help="no height-above-floor gate (default on; docs/DETECTION.md)",
    )
    train.add_argument(
        "--threshold",
        type=_finite,
        default=None,
        help="peak threshold on the (smoothed) voting score (default -2)",
    )
    train.add_argument(
        "--score-sigma",
        type=_finite,
        default=None,
        metavar="PX",
        help="Gaussian smoothing of the score maps before peaks are taken, px at the "
        "normalised scale (default 1.5; 0: none; docs/DETECTION.md)",
    )
    train.add_argument(
        "--mirror-average",
        action="store_true",
        default=None,
        help="score each map as the mean of the image's and its mirror image's (twice the "
        "voting stage's work; detectors without views; docs/DETECTION.md)",
    )
    train.add_argument(
        "--mirror-scans",
        action="store_true",
        help="train every stage on each scan and its mirror image as well (twice the "
        "examples and the training time; the service's default; docs/DETECTION.md)",
    )
    train.add_argument(
        "--low-confidence",
        type=_band,
        default=None,
        metavar="LOW,HIGH",
        help="scores flagged low_confidence for classes without a reclassifier "
        "(the reclassifiers' own band is learned, docs/RECLASSIFICATION.md)",
    )
    train.add_argument(
        "--no-reclassify",
        dest="reclassify",
        action="store_false",
        help="voting stage only (no HOG-LBP / RUS-SMOTEboost reclassifiers)",
    )
    train.add_argument(
        "--reclassify-rounds",
        type=_positive(int),
        default=CASCADE_DEFAULTS["n_rounds"],
        help="RUS-SMOTEboost rounds per class (default %(default)s)",
    )
    train.add_argument(
        "--rus",
        type=_fraction(closed=False),
        default=CASCADE_DEFAULTS["majority_share"],
        help="share of negatives after undersampling, 0.75/0.8/0.9 = 3:1/4:1/9:1 "
        "(default %(default)s)",
    )
    train.add_argument(
        "--reclassify-base",
        choices=["logistic", "linear_svm", "tree"],
        default=CASCADE_DEFAULTS["base"],
    )
    train.add_argument(
        "--reclassify-features",
        choices=["hog_lbp", "hog_lbp_means"],
        default=CASCADE_DEFAULTS["features"],
        help="the paper's HOG-LBP, or with each cell's mean BA (or depth) (default "
        "%(default)s, docs/RECLASSIFICATION.md)",
    )
    train.add_argument(
        "--precision",
        type=_fraction(closed=True),
        default=CASCADE_DEFAULTS["precision"],
        help="training precision above which voting boxes skip the reclassifier "
        "(default %(default)s)",
    )
    train.add_argument(
        "--calibrate",
        action="store_true",
        help="rank detections by a per-(class, pyramid level) calibrated log-odds fitted on "
        "the training scans (whole-scan AP up, one more detection pass at fit time; "
        "docs/DETECTION.md)",
    )
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--json", action="store_true", help="print the summary as JSON")
    train.add_argument("--quiet", action="store_true")
    train.set_defaults(handler=_train)

    detect = verbs.add_parser("detect", help="run a detector on scans")
    detect.add_argument("model", help="MODEL.npz written by scandet train")
    detect.add_argument("scans", nargs="+", metavar="SCAN", help=".npz, .3d, .ply or .pcd")
    detect.add_argument("--json", action="store_true", help="one JSON result per scan per line")
    detect.add_argument(
        "--no-segment",
        dest="segment",
        action="store_false",
        help="no foreground points / mask / box3d per detection",
    )
    detect.add_argument(
        "--top", type=_positive(int), default=20, help="detections listed per scan (not --json)"
    )
    _add_detection_options(detect)
    detect.set_defaults(handler=_detect)

    evaluate = verbs.add_parser(
        "evaluate", help="precision-recall / AP of a detector on a dataset folder"
    )
    evaluate.add_argument("model", help="MODEL.npz written by scandet train")
    evaluate.add_argument("dataset", help="dataset folder")
    evaluate.add_argument("--out", required=True, help="folder for report.json and pr.png")
    evaluate.add_argument(
        "--split", default=None, help="SPLIT.txt of names (default test if present; all)"
    )
    evaluate.add_argument(
        "--protocol",
        choices=PROTOCOLS,
        default="full",
        help="full: whole scans, multiscale; cropped: the paper's per-object crops at one "
        "scale; cropped_gated: those crops with the model's gates (docs/DETECTION.md)",
    )
    _add_detection_options(evaluate)
    evaluate.add_argument("--quiet", action="store_true", help="no progress or summary")
    evaluate.set_defaults(handler=_evaluate)

    segment = verbs.add_parser(
        "segment", help="object hypotheses of an RGB-D frame (floor removal, region growing)"
    )
    segment.add_argument(
        "frame", help="the frame: NAME (or one of its files) of NAME.depth.png + .intrinsics.json"
    )
    segment.add_argument(
        "--pose",
        type=float,
        nargs=3,
        metavar=("HEIGHT_M", "PITCH_DEG", "ROLL_DEG"),
        help="the camera's pose over the floor (default: NAME.pose.json)",
    )
    segment.add_argument(
        "--cell",
        type=float,
        default=SegmentationSettings.cell_m,
        help="region-growing grid cell, m (default %(default)s)",
    )
    segment.add_argument(
        "--max-range",
        type=float,
        default=SegmentationSettings.max_range_m,
        help="ignore points farther, m (default %(default)s)",
    )
    segment.add_argument("--json", action="store_true", help="print DESIGN.md's JSON")
    segment.set_defaults(handler=_segment)

    from models.rgbd.recognition import RecognitionSettings

    recognition = RecognitionSettings()  # the defaults the options show
    recognizer_options = argparse.ArgumentParser(add_help=False)
    recognizer_options.add_argument(
        "--split", default=None, help="SPLIT.txt of the dataset, or 'all' (default as listed)"
    )
    recognizer_options.add_argument("--workers", type=_positive(int), default=1, help="processes")
    recognizer_options.add_argument("--quiet", action="store_true", help="no progress or summary")

    train_recognizer = verbs.add_parser(
        "train-recognizer",
        parents=[recognizer_options],
        help="train an RGB-D recognizer (paper 001) on annotated frames",
        description="Segment each annotated frame, describe the hypothesis of each "
        "annotated object (SIFT and hue bags of words, surflet histogram) and fit the "
        "rejecting K-50-N perceptron. The split defaults to train.txt when present.",
    )
    train_recognizer.add_argument("dataset", help="folder of frames + LabelMe NAME.json")
    train_recognizer.add_argument("--out", required=True, help="MODEL.npz to write (+ MODEL.json)")
    train_recognizer.add_argument(
        "--modalities",
        default=",".join(recognition.modalities),
        help="comma-separated: sift, hue, surflet",
    )
    train_recognizer.add_argument(
        "--words", type=_positive(int), default=recognition.n_words, help="words per vocabulary"
    )
    train_recognizer.add_argument(
        "--pairs",
        type=_positive(int),
        default=recognition.surflet_pairs,
        help="surflet pairs per object",
    )
    train_recognizer.add_argument(
        "--hidden", type=_positive(int), default=recognition.hidden, help="hidden units"
    )
    train_recognizer.add_argument(
        "--rejection",
        type=_fraction(closed=True, with_zero=True),
        default=recognition.rejection_threshold,
        help="rejection threshold",
    )
    train_recognizer.add_argument(
        "--min-match-iou",
        type=_fraction(closed=True, with_zero=True),
        default=recognition.min_match_iou,
        help="box IoU an annotated object needs with its segment to be a training example",
    )
    train_recognizer.add_argument("--seed", type=int, default=0)
    train_recognizer.add_argument("--json", action="store_true", help="print the summary as JSON")
    train_recognizer.set_defaults(handler=_train_recognizer)

    recognize = verbs.add_parser("recognize", help="segment RGB-D frames and recognise objects")
    recognize.add_argument("model", help="recognizer .npz")
    recognize.add_argument("frames", nargs="+", help="frames: NAME or any of its files")
    recognize.add_argument(
        "--threshold",
        type=_fraction(closed=True, with_zero=True),
        default=None,
        help="override the rejection threshold",
    )
    recognize.add_argument("--json", action="store_true", help="one JSON result per frame per line")
    recognize.set_defaults(handler=_recognize)

    evaluate_recognizer = verbs.add_parser(
        "evaluate-recognizer",
        parents=[recognizer_options],
        help="recognition and rejection ratios of a recognizer on annotated frames",
    )
    evaluate_recognizer.add_argument("model", help="recognizer .npz")
    evaluate_recognizer.add_argument("dataset", help="folder of frames + LabelMe NAME.json")
    evaluate_recognizer.add_argument(
        "--out", required=True, help="folder for report.json and rejection.png"
    )
    evaluate_recognizer.set_defaults(handler=_evaluate_recognizer)

    openapi = verbs.add_parser("openapi", help="print or write the service's OpenAPI YAML")
    openapi.add_argument("--out", default="-", help="file to write (default stdout)")
    openapi.set_defaults(handler=_openapi)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from models.scan.polar import ScanValidationError

    args = build_parser().parse_args(argv)
    handler: Callable[[argparse.Namespace], int] = args.handler
    try:
        return handler(args)
    except (BadInput, ScanValidationError, ValueError, OSError) as exc:
        # OSError covers unreadable inputs and unwritable outputs (missing file, no
        # permission, --out naming a file).
        print(f"scandet {args.verb}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
