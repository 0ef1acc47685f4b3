"""The ``scandet`` command line: one console script, one sub-command per verb.

Exit status: 0 on success, 2 on bad input with a one-line reason on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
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
        if value <= 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}")
        return value

    return parse


def _resolution(text: str) -> tuple[float, float]:
    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number or a pair of numbers: {text!r}") from None
    if len(values) not in (1, 2) or min(values) <= 0:
        raise argparse.ArgumentTypeError(f"expected one or two positive degrees, got {text!r}")
    return (values[0], values[-1])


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


def _openapi(args: argparse.Namespace) -> int:
    from app.openapi_export import render_openapi_yaml

    text = render_openapi_yaml()
    if args.out == "-":
        sys.stdout.write(text)
    else:
        Path(args.out).write_text(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    from models.scan.bearing_angle import Direction

    parser = argparse.ArgumentParser(
        prog="scandet", description="Detection for indoor 3-D laser scans and RGB-D frames."
    )
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")

    serve = verbs.add_parser("serve", help="run the HTTP service")
    serve.add_argument("--host", default=None, help="bind address (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="port (default 8000)")
    serve.add_argument("--data-dir", default=None, help="SQLite file and blobs (default ./data)")
    serve.set_defaults(handler=_serve)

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
    experiment.add_argument("name", help="realism, fig4b")
    experiment.add_argument("--out", required=True, help="folder for NAME.json and plots")
    experiment.add_argument(
        "--reduced", action="store_true", help="a smaller, faster run (also SCANDET_CI_REDUCED=1)"
    )
    experiment.add_argument("--quiet", action="store_true", help="no summary on stdout")
    experiment.set_defaults(handler=_experiment)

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
