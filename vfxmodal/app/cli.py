"""The ``vfxmodal`` command line: a thin layer over the public API.

Progress and warnings go to stderr; ``--json`` output alone goes to stdout. A user mistake ends
with one ``vfxmodal: error: ...`` line and exit status 2, and leaves no partial output behind. A
bug (an exception that is not a :class:`VfxmodalError`) ends with one ``vfxmodal: internal error``
line and status 3; ``--debug`` adds the traceback of either.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import sys

import numpy as np

from vfxmodal import __version__
from vfxmodal.errors import ParameterError, SelectionError, VfxmodalError

log = logging.getLogger("vfxmodal")


def _positive(name: str, kind=float):
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not v > 0:
            raise argparse.ArgumentTypeError(f"expected a positive value, got {text!r}")
        return v

    return parse


def _nonneg(name: str):
    def parse(text: str):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if v < 0:
            raise argparse.ArgumentTypeError(f"expected a value >= 0, got {text!r}")
        return v

    return parse


def _add_plate_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("plate", help="video file (mp4/mov/avi) or image sequence (plate.####.png, plate.%%04d.exr)")
    p.add_argument("--fps", type=_positive("--fps"), help="capture frame rate in Hz (overrides the container's)")
    p.add_argument("--frames", help="frame range to analyse, e.g. 1001-1200 (video frames count from 1)")
    p.add_argument("--roi", help="region of interest X,Y,W,H in plate pixels")
    p.add_argument("--downscale", type=_positive("--downscale"), default=1.0, help="shrink factor >= 1 (default 1)")
    p.add_argument(
        "--mask",
        action="append",
        help="PNG the size of the plate, white where the object is (default: the whole frame); given several "
        "times, one per object, or a label image (0 background, 1..N): each object gets its own modes, on it alone",
    )


class _Parser(argparse.ArgumentParser):
    """argparse with the CLI's one-line errors: ``vfxmodal: error: --fps: expected a positive value, got
    '0' (vfxmodal modes --help)``, exit status 2, instead of the usage block and argparse's prefix."""

    def error(self, message: str):
        message = message.removeprefix("argument ")
        print(f"vfxmodal: error: {message} ({self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    from vfxmodal.math.defaults import DEFAULT_COUNT, DEFAULT_PROMINENCE_DB, DEFAULT_SIGMA

    parser = _Parser(
        prog="vfxmodal",
        description="Image-space modal bases from video: extract an object's vibration modes from footage.",
    )
    parser.add_argument("--version", action="version", version=f"vfxmodal {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="only warnings and errors on stderr")
    parser.add_argument("--debug", action="store_true", help="print the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    m = sub.add_parser(
        "modes",
        help="extract modes from a plate into a mode file (multi-part EXR)",
        description="Extract an image-space modal basis from a plate.",
    )
    _add_plate_args(m)
    m.add_argument("--fmin", type=_nonneg("--fmin"), help="lowest frequency to search, Hz")
    m.add_argument("--fmax", type=_positive("--fmax"), help="highest frequency to search, Hz (default Nyquist)")
    pick = m.add_mutually_exclusive_group()
    pick.add_argument(
        "--count",
        type=_positive("--count", int),
        default=DEFAULT_COUNT,
        help=f"modes to pick automatically ({DEFAULT_COUNT})",
    )
    pick.add_argument("--freqs", help="explicit frequencies and ranges, e.g. 64,128 or 60-70,120 (Hz)")
    m.add_argument(
        "--method",
        choices=("phase", "dis"),
        default="phase",
        help="displacement: phase (complex steerable pyramid, default) or dis (OpenCV DIS flow)",
    )
    m.add_argument(
        "--sigma",
        type=_nonneg("--sigma"),
        default=DEFAULT_SIGMA,
        help=f"filter σ as a fraction of the larger frame side (default {DEFAULT_SIGMA}; 0 = off)",
    )
    m.add_argument(
        "--prominence",
        type=_nonneg("--prominence"),
        default=DEFAULT_PROMINENCE_DB,
        help=f"least prominence of an automatic peak in the detection spectrum, dB ({DEFAULT_PROMINENCE_DB:g})",
    )
    m.add_argument("--separation", type=_positive("--separation"), help="minimum peak separation, Hz (default 3 bins)")
    m.add_argument("-o", "--output", default="modes.exr", help="mode file to write (default modes.exr)")
    m.add_argument("--json", action="store_true", help="print a JSON summary of the modes on stdout")
    m.add_argument("--report", metavar="DIR", help="write spectrum.png, spectrum.csv and modes.png into DIR")
    _dask_options(m)

    d = sub.add_parser(
        "demo",
        help="write the built-in plate, extract its modes and render scenes/demo.yaml",
        description="Render a synthetic ringing bar with known modes, analyse it, and render the demo shot "
        "(the bar pulled, released and tapped).",
    )
    d.add_argument("dir", nargs="?", default="vfxmodal-demo", help="output folder (default ./vfxmodal-demo)")
    d.add_argument(
        "--scene",
        default="demo",
        choices=("demo", "robot", "forcetree"),
        help="demo (pull, release, tap), robot (a rider rolls along the bar) or forcetree (branches pushed by a hand)",
    )

    def shot_parser(name: str, text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("shot", help="shot file (YAML)")
        p.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="NODE.PARAM=VALUE",
            help="override a parameter (repeatable; the value is read as YAML)",
        )
        p.add_argument("--cache", help="on-disk cache folder for the analysis (default ~/.cache/vfxmodal)")
        return p

    r = shot_parser("render", "render a shot's frames to EXR")
    r.add_argument("--frames", help="frames to render, e.g. 1001-1050 (default: the shot's)")
    r.add_argument("--skip-existing", action="store_true", help="leave frames already written")
    _dask_options(r)
    shot_parser("validate", "check a shot file and report every problem")
    prepare = "evaluate a shot's analysis (its shot-level nodes) into the cache, e.g. a farm's first step"
    _dask_options(shot_parser("prepare", prepare))
    fm = shot_parser("farm", "write the shot as an Open Job Description job (analysis, then frame chunks)")
    fm.add_argument("--chunk", type=_positive("--chunk", int), default=10, help="frames per render task (10)")
    fm.add_argument("--frames", help="frames to render (default: the shot's)")
    fm.add_argument("-o", "--output", required=True, help="job template to write (job.yaml)")
    shot_parser("info", "frames, outputs, node hashes and what is cached")
    sub.add_parser("nodes", help="every node type and its parameters", description="List every node type.")

    v = sub.add_parser(
        "preview",
        help="an H.264 review movie of a rendered shot or an EXR sequence",
        description="Encode a rendered shot (its first writer's frames, with the frame number and an arrow "
        "at every force while it acts) or any EXR sequence as H.264, and optionally plot the displacement "
        "at each force point over the shot.",
    )
    v.add_argument("input", help="shot file (YAML, rendered) or an EXR sequence (render.####.exr)")
    v.add_argument("-o", "--output", required=True, help="movie to write (.mp4 or .mov)")
    v.add_argument("--plot", metavar="PNG", help="shot only: also plot the displacement at the force points")
    v.add_argument(
        "--frames", help="shot only: frames to preview, e.g. 1001-1024 (default: the rendered ones, from the first)"
    )
    v.add_argument("--fps", type=_positive("--fps"), help="sequence only: playback rate (default: the EXR header's)")
    v.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE", help="as for render")
    v.add_argument("--cache", help="as for render")

    w = sub.add_parser(
        "view",
        help="pick modes on the spectrum and poke the object in a browser (the view extra)",
        description="Serve a page on this machine that shows the spectrum of a plate or shot (click: the shape "
        "at that frequency; save the selection as a mode file and into the shot's selector), deforms the object "
        "in real time under the mouse (WebGL2), and records takes as shot files that `vfxmodal render` "
        "reproduces.",
    )
    w.add_argument("input", help="plate (video or sequence), mode file (EXR) or shot file (YAML)")
    w.add_argument("--fps", type=_positive("--fps"), help="plate only: capture frame rate in Hz")
    w.add_argument(
        "--mask", help="plate only: PNG the size of the plate, white on the object, or a label image (0, 1..N)"
    )
    w.add_argument("--frames", help="plate only: frames to analyse, e.g. 1-1000")
    w.add_argument(
        "-o", "--output", help="mode file Save writes (default: modes.exr for a plate, the file itself for a mode file)"
    )
    w.add_argument("--port", type=int, default=0, help="port (default: a free one, printed with the URL)")
    w.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1: this machine only)")
    w.add_argument("--no-browser", action="store_true", help="do not open a browser")
    w.add_argument("--cache", help="on-disk cache folder for the analysis (default ~/.cache/vfxmodal)")

    c = sub.add_parser(
        "cache",
        help="show or trim the on-disk cache of the analysis",
        description="The disk cache holds mode banks and selections, keyed by everything that made them "
        "(parameters, files, code); at most VFXMODAL_CACHE_SIZE bytes (default 20G).",
    )
    c.add_argument("action", choices=("info", "prune"), help="info: what is there; prune: remove entries")
    c.add_argument("--cache", help="cache folder (default $VFXMODAL_CACHE or ~/.cache/vfxmodal)")
    c.add_argument("--max-size", help="prune: keep at most this much, e.g. 5G (default: the cap)")
    c.add_argument("--older-than", type=_nonneg("--older-than"), help="prune: remove entries unused for DAYS")
    c.add_argument("--all", action="store_true", help="prune: remove every entry")
    for p in sub.choices.values():  # --debug also after the command
        p.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help="print the traceback of an error"
        )
    return parser


def _setup_logging(quiet: bool) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("vfxmodal: %(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(logging.WARNING if quiet else logging.INFO)
    log.propagate = False


def cmd_modes(args: argparse.Namespace) -> int:
    from vfxmodal.io.mask import read_objects
    from vfxmodal.io.modefile import write_modes
    from vfxmodal.io.plate import Plate
    from vfxmodal.math.peaks import parse_frequency_list

    if args.freqs and (args.fmin is not None or args.fmax is not None):
        raise ParameterError("--freqs picks its own frequencies; do not combine it with --fmin/--fmax")
    if not args.output.lower().endswith(".exr"):
        raise ParameterError(f"-o: a mode file is an EXR; got {args.output!r}")
    freqs = parse_frequency_list(args.freqs) if args.freqs else None
    plate = Plate(args.plate, fps=args.fps, frame_range=args.frames, roi=args.roi, downscale=args.downscale)
    masks = [m for path in args.mask or [] for m in read_objects(path, plate)]
    mask = masks if len(masks) > 1 else masks[0] if masks else None
    with _analysis_runner(args) as run_chunks:
        try:
            analysis = _extract(plate, mask, args, freqs, run_chunks)
        except SelectionError as exc:
            if args.report and getattr(exc, "analysis", None) is not None:
                # nothing picked: the report still shows what the plate holds (spectrum, candidates)
                from vfxmodal.app.report import write_report

                paths = write_report(exc.analysis, args.report)
                log.warning("no mode; wrote the report of what the plate holds: %s", ", ".join(paths))
            raise
    write_modes(args.output, analysis.modeset, version=__version__)
    n = len(analysis.modeset.modes)
    log.info("wrote %s (%d mode%s, %dx%d)", args.output, n, "" if n == 1 else "s", *analysis.modeset.shape[::-1])
    if analysis.modeset.objects is not None:
        from vfxmodal.io.mask import matte_path, write_matte

        log.info(
            "wrote %s (the object's matte: give it back with --mask, or edit it first)",
            write_matte(matte_path(args.output), analysis.modeset.objects),
        )
    if args.report:
        from vfxmodal.app.report import write_report

        for p in write_report(analysis, args.report):
            log.info("wrote %s", p)
    if args.json:
        print(json.dumps(analysis.summary(), indent=2))
    return 0


class _Renamed(argparse.Action):
    """Stores the value; an old spelling of the option still works and says the new one."""

    def __call__(self, parser, namespace, values, option_string=None):
        if option_string != self.option_strings[0]:
            log.warning("%s is now %s (the old spelling still works)", option_string, self.option_strings[0])
        setattr(namespace, self.dest, values)


def _dask_options(p: argparse.ArgumentParser) -> None:
    dist = p.add_mutually_exclusive_group()
    dist.add_argument(
        "--dask-workers",
        "--workers",
        dest="dask_workers",
        metavar="N",
        action=_Renamed,
        type=_positive("--dask-workers", int),
        help="compute the flow on a local Dask cluster of N processes",
    )
    dist.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="compute the flow on this Dask cluster")


@contextlib.contextmanager
def _analysis_runner(args: argparse.Namespace):
    """Where the flow runs its frame chunks: a Dask cluster's (--dask-workers/--scheduler), else None (this process)."""
    if not (args.dask_workers or args.scheduler):
        yield None
        return
    from vfxmodal.distributed import dask_client, dask_runner

    with dask_client(args.scheduler, args.dask_workers) as client:
        yield dask_runner(client)


def _extract(plate, mask, args: argparse.Namespace, freqs, run_chunks):
    from vfxmodal.analysis import extract_modes

    return extract_modes(
        plate,
        mask,
        method=args.method,
        sigma=args.sigma,
        fmin=args.fmin,
        fmax=args.fmax,
        count=args.count,
        freqs=freqs,
        min_prominence_db=args.prominence,
        min_separation=args.separation,
        run_chunks=run_chunks,
    )


def cmd_demo(args: argparse.Namespace) -> int:
    from vfxmodal.app.demo import run_demo
    from vfxmodal.math.shapes import mac

    res = run_demo(args.dir, args.scene)
    if res.render.failed:
        print(f"vfxmodal: demo frames failed: {res.render.failed_range}", file=sys.stderr)
        return 1
    scene = res.scene
    print(f"demo plate   {res.pattern} ({scene.frames} frames, {scene.fps:g} fps)")
    print(f"mode file    {res.modes_path}")
    print(f"report       {', '.join(res.report)}")
    print(
        f"render       {os.path.abspath(os.path.join(args.dir, 'render', args.scene + '.####.exr'))} "
        f"({len(res.render.written)} frames of scenes/{args.scene}.yaml); stills {res.preview}"
    )
    print(f"movie        {res.movie} (frame numbers and force arrows burnt in); motion {res.motion_plot}")
    print("known mode    recovered          error")
    sel = scene.mask > 0.5
    for f_true, shape in zip(scene.frequencies, scene.shapes, strict=True):
        rec = min(res.analysis.modeset.modes, key=lambda m: abs(m.frequency - f_true))
        print(
            f"{f_true:8.3f} Hz  {rec.frequency:8.3f} Hz   {100 * (rec.frequency - f_true) / f_true:+.2f} %"
            f"   MAC {mac(rec.shape[sel], shape[sel]):.3f}"
        )
    return 0


def _cache_dir(args: argparse.Namespace):
    from vfxmodal.graph.cache import default_cache_dir

    folder = args.cache or default_cache_dir()
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise ParameterError(f"--cache: {folder} is a file, not a folder")
    return folder


def _load(args: argparse.Namespace, variables: dict | None = None):
    from vfxmodal.graph.shot import load_shot

    return load_shot(args.shot, variables=variables, sets=args.set, cache_dir=_cache_dir(args))


def _frames_arg(args: argparse.Namespace) -> list[int] | None:
    """A shot command's ``--frames`` as frame numbers (None: the shot's own)."""
    if not args.frames:
        return None
    from vfxmodal.graph.shot import parse_frames

    try:
        return parse_frames(args.frames)
    except ParameterError as exc:
        raise ParameterError(f"--frames: {exc}") from None


def cmd_render(args: argparse.Namespace) -> int:
    from vfxmodal.graph.render_loop import render

    graph = _load(args)
    frames = _frames_arg(args)
    with _analysis_runner(args) as graph.run_chunks:
        result = render(graph, frames, skip_existing=args.skip_existing)
    if args.debug:
        import traceback

        for exc in result.errors.values():
            traceback.print_exception(exc.__cause__ or exc)  # a node's own exception, where it happened
    if result.failed:
        print(
            f"vfxmodal: {len(result.failed)} frame(s) failed: {result.failed_range}; re-run with "
            f"--frames {result.failed_range}",
            file=sys.stderr,
        )
        return 1
    import fileseq

    files = ", ".join(str(s) for s in fileseq.findSequencesInList(result.written)) or "nothing"
    skipped = f", skipped {len(result.skipped)} frame(s) already written" if result.skipped else ""
    log.info("rendered %d file(s): %s%s", len(result.written), files, skipped)
    return 0


def cmd_prepare(args: argparse.Namespace) -> int:
    graph = _load(args)
    names = graph.shot_level()
    first = graph.shot.frames[0]
    with _analysis_runner(args) as graph.run_chunks:
        for name in names:
            graph.evaluate(name, first)
    cached = [n for n in names if graph.nodes[n].type.persist]
    log.info("prepared %s: %s in %s", graph.shot.label, ", ".join(names) or "nothing shot-level", graph.cache_dir)
    if not cached:
        log.info("(no node of this shot is cached on disk: a render computes what it needs itself)")
    return 0


def cmd_farm(args: argparse.Namespace) -> int:
    from vfxmodal.app.farm import job_template, write_job
    from vfxmodal.graph.shot import parse_frames

    graph = _load(args)
    frames = graph.shot.frames
    if args.frames:
        try:
            frames = parse_frames(args.frames)
        except ParameterError as exc:
            raise ParameterError(f"--frames: {exc}") from None
        known = set(graph.shot.frames)
        outside = [f for f in frames if f not in known]
        if outside:
            raise ParameterError(f"--frames: {outside[0]} is outside the shot's frames")
    if not args.output.lower().endswith((".yaml", ".yml", ".json")):
        raise ParameterError(f"-o: a job template is YAML or JSON; got {args.output!r}")
    template = job_template(args.shot, graph.shot.name, frames, args.chunk, graph.cache_dir, args.output, sets=args.set)
    write_job(args.output, template)
    tasks = template["steps"][1]["parameterSpace"]["taskParameterDefinitions"][0]["range"]
    log.info("wrote %s: Analysis, then %d render task(s) of up to %d frames", args.output, len(tasks), args.chunk)
    for p in template["parameterDefinitions"]:
        if p["type"] == "PATH" and "default" not in p:
            log.info("%s lies outside the job's folder: give it when running, -p %s=PATH", p["name"], p["name"])
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    graph = _load(args)
    print(f"{args.shot}: valid: shot {graph.shot.name}, {len(graph.shot.frames)} frames, {len(graph.nodes)} nodes")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    import fileseq

    graph = _load(args)
    shot = graph.shot
    print(f"shot     {shot.name}  ({shot.path})")
    print(f"frames   {fileseq.FrameSet(shot.frames)}  ({len(shot.frames)} frames at {shot.fps:g} fps)")
    for name in graph.outputs():
        node = graph.nodes[name]
        print(f"output   {name}: {node.params.get('path')}")
    print(f"cache    {graph.cache_dir}")
    first = shot.frames[0]
    for name, node in graph.nodes.items():
        state = "" if node.enabled else "  (disabled)"
        if node.type.persist:
            state += "  cached" if graph.cached(name) else "  not cached"
        scope = f"frame {first}" if graph.depends_on_frame(name) else "shot"
        print(f"node     {name:<12} {node.type.op:<12} {graph.hash(name, first)[:16]}  [{scope}]{state}")
    return 0


def cmd_nodes(args: argparse.Namespace) -> int:
    from vfxmodal.graph import ENABLED, REQUIRED, available_ops, load_op

    for op in sorted(available_ops()):
        t = load_op(op)
        print(f"{op}  (-> {t.output}{', per frame' if t.per_frame else ''}{', cached on disk' if t.persist else ''})")
        print(f"    {t.doc}")
        for name, inp in t.inputs.items():
            extra = ", optional" if inp.optional else ""
            extra += ", several" if inp.many else ""
            print(f"    input  {name} ({inp.kind}{extra}): {inp.doc}")
        for name, p in {**t.params, "enabled": ENABLED}.items():
            default = "required" if p.default is REQUIRED else f"default {p.default!r}"
            units = f" [{p.units}]" if p.units else ""
            key = ", keyframeable" if p.keyframe else ""
            choices = f" ({'|'.join(p.choices)})" if p.choices else ""
            limits = f", {p.describe()}" if p.describe() else ""
            print(f"    param  {name}: {p.type}{choices}{units}, {default}{limits}{key} - {p.doc}")
        print()
    return 0


def cmd_preview(args: argparse.Namespace) -> int:
    from vfxmodal.app.preview import sequence_preview, shot_preview

    if args.input.lower().endswith((".yaml", ".yml")):
        if args.fps:
            raise ParameterError("--fps is for a sequence; a shot plays at its own fps")
        args.shot = args.input
        out = shot_preview(_load(args), args.output, args.plot, _frames_arg(args))
    else:
        if args.plot or args.set or args.frames:
            raise ParameterError("--plot, --set and --frames need a shot file")
        out = sequence_preview(args.input, args.output, args.fps)
    log.info("wrote %s%s", out, f" and {args.plot}" if args.plot else "")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    try:
        import aiohttp  # noqa: F401
    except ImportError:
        raise ParameterError("vfxmodal view needs the view extra: pip install 'vfxmodal[view]'") from None
    from vfxmodal.app.viewer import check_source, open_session, serve

    if not 0 <= args.port <= 65535:
        raise ParameterError(f"--port: expected 0-65535, got {args.port}")
    if args.output and not args.output.lower().endswith(".exr"):
        raise ParameterError(f"-o: a mode file is an EXR; got {args.output!r}")
    where = dict(fps=args.fps, mask=args.mask, frames=args.frames, cache_dir=_cache_dir(args))
    slow = check_source(args.input, **where)  # the mistakes now, before anything is served

    def opened():
        return open_session(args.input, output=args.output, **where)

    # a plate's or a shot's analysis runs while the page is served, with its progress on the page
    serve(opened if slow else opened(), args.host, args.port, open_browser=not args.no_browser)
    return 0


def cmd_cache(args: argparse.Namespace) -> int:
    from vfxmodal.graph.cache import DiskCache, format_size, parse_size

    disk = DiskCache(_cache_dir(args))
    if args.action == "info":
        entries = disk.entries()
        ok = [e for e in entries if e["ok"]]
        print(f"cache    {disk.folder}")
        print(f"entries  {len(ok)}, {format_size(sum(e['bytes'] for e in ok))} (cap {format_size(disk.max_bytes)})")
        ops: dict[str, list] = {}
        for e in ok:
            ops.setdefault(e["op"], []).append(e)
        for op, items in sorted(ops.items()):
            print(f"  {op:<12} {len(items):4d}  {format_size(sum(e['bytes'] for e in items))}")
        bad = [e for e in entries if not e["ok"]]
        if bad:
            print(
                f"unusable {len(bad)}, {format_size(sum(e['bytes'] for e in bad))} "
                "(old pickles, foreign or partial entries; prune removes them)"
            )
        return 0
    if args.all and (args.max_size or args.older_than is not None):
        raise ParameterError("--all removes everything; do not combine it with --max-size or --older-than")
    max_bytes = 0 if args.all else parse_size(args.max_size, "--max-size") if args.max_size else disk.max_bytes
    older = args.older_than * 86400 if args.older_than is not None else None
    removed = disk.prune(max_bytes, older)
    print(f"removed  {len(removed)} entries, {format_size(sum(e['bytes'] for e in removed))} from {disk.folder}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _setup_logging(args.quiet)
    np.seterr(all="ignore")
    try:
        commands = {
            "modes": cmd_modes,
            "demo": cmd_demo,
            "render": cmd_render,
            "validate": cmd_validate,
            "info": cmd_info,
            "nodes": cmd_nodes,
            "cache": cmd_cache,
            "preview": cmd_preview,
            "view": cmd_view,
            "prepare": cmd_prepare,
            "farm": cmd_farm,
        }
        return commands[args.command](args)
    except VfxmodalError as exc:
        if args.debug:
            import traceback

            traceback.print_exception(exc.__cause__ or exc)
        internal = getattr(exc, "internal", False)
        for line in str(exc).splitlines():
            print(f"vfxmodal: {'internal ' if internal else ''}error: {line}", file=sys.stderr)
        if internal and not args.debug:
            print("vfxmodal: this is a bug; run again with --debug for the traceback and report it", file=sys.stderr)
        return 3 if internal else exc.exit_code
    except BrokenPipeError:  # e.g. `vfxmodal nodes | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("vfxmodal: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line, the traceback with --debug
        if args.debug:
            raise
        print(f"vfxmodal: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        print("vfxmodal: this is a bug; run again with --debug for the traceback and report it", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
