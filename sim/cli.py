"""The ``arcshade`` command.

``arcshade run`` renders the built-in default scene (or ``--triangles FILE``)
through the golden model and writes the run's files; ``arcshade bounds``
reproduces the seed paper's analytic curves. Bad input gets one line naming
the file, the place and the problem, and exit status 2. An interrupt
(Ctrl-C, or SIGTERM) stops the work and the tools it started, leaves no
partial output, and exits with 128 plus the signal's number.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from arcshade.model.config import ConfigError, Interpolation, PipelineConfig
from arcshade.model.effects import EFFECT_CHOICES
from arcshade.model.errors import InputError
from arcshade.model.row_graph import row_latency
from arcshade.model.scenes import MAX_SCREEN, load_triangles
from arcshade.model.setup_graph import setup_latency
from arcshade.sim.examples import scene_path

from arcshade import __version__

EXIT_BAD_INPUT = 2


class Interrupted(KeyboardInterrupt):
    """A signal that stops the command; unwinding runs every cleanup on the
    way out (staging folders, cache builds, tool processes)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _interrupt(signum, frame):
    raise Interrupted(signum)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="arcshade",
        description="Spherical-angular normal interpolation in fixed point: golden model, "
        "error budget and cycle counts.",
    )
    p.add_argument("--version", action="version", version=f"arcshade {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="run a scene or a triangle stream through the pipeline")
    run.add_argument("scene", nargs="?", metavar="SCENE", type=Path,
                     help="a scene file (docs/scenes.md), an example's name (sphere, vase, "
                          "icosahedron, normals, two-lights, dense), or a Wavefront OBJ file alone "
                          "(fitted to the view, one light; the scene file of the run is "
                          "written beside its outputs); default: the built-in sphere scene")
    run.add_argument("--triangles", metavar="FILE.json", type=Path,
                     help="screen-space triangles (default: the built-in sphere scene)")
    run.add_argument("--config", metavar="FILE.toml", type=Path,
                     help="pipeline configuration (default: the built-in one)")
    run.add_argument("--out", metavar="DIR", type=Path, default=Path("out"),
                     help="output folder (default: out/)")
    run.add_argument("--sim", choices=["golden", "pysim", "icarus", "verilator"],
                     default="golden",
                     help="golden: the bit-accurate numpy model (default); pysim, icarus, "
                     "verilator: also the RTL in the Amaranth simulator, in cocotb + Icarus "
                     "Verilog or in Verilator, compared pixel for pixel and cycle for cycle")
    run.add_argument("--size", type=int, default=None, metavar="N",
                     help="the built-in default scene only: N x N pixels (default 256)")
    run.add_argument("--effects", choices=EFFECT_CHOICES, default="scene",
                     help="scene (default): simulate only the lanes and shading units the "
                          "scene calls for; all: the full set (three normal lanes, per-pixel "
                          "dot products, every unit, subdivision), for comparison")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress or summary")

    bounds = sub.add_parser("bounds", help="plot the seed paper's error bounds")
    bounds.add_argument("--out", metavar="DIR", type=Path, default=Path("out/bounds"))

    vl = sub.add_parser("verilog", help="write the configured pipeline as Verilog")
    vl.add_argument("--config", metavar="FILE.toml", type=Path)
    vl.add_argument("--scene", metavar="SCENE.toml", type=Path,
                    help="elaborate the lanes and shading units this scene calls for, at its "
                         "screen size (default: normals only)")
    vl.add_argument("--effects", choices=EFFECT_CHOICES, default="scene",
                    help="with --scene: its own effects (default) or the full set")
    vl.add_argument("--width", type=int, default=256, help="screen width (default 256)")
    vl.add_argument("--height", type=int, default=256, help="screen height (default 256)")
    vl.add_argument("-o", "--output", metavar="FILE.v", type=Path, default=Path("pipeline.v"))

    sy = sub.add_parser("synth", help="synthesise, place and route on an ECP5: area and fmax")
    sy.add_argument("--config", metavar="FILE.toml", type=Path)
    sy.add_argument("--scene", metavar="SCENE.toml", type=Path,
                    help="elaborate the lanes and shading units this scene calls for, at its "
                         "screen size (default: normals only)")
    sy.add_argument("--effects", choices=EFFECT_CHOICES, default="scene",
                    help="with --scene: its own effects (default) or the full set")
    sy.add_argument("--speed", type=int, default=6, help="ECP5 speed grade: 6, 7 or 8 "
                    "(default 6)")
    sy.add_argument("--block", default="pipeline",
                    help="pipeline (default), or one block: setup, rows, spans, pixels (the span "
                    "unit and the units after it), shading, edge-setup (one edge's arc setup "
                    "on shared units under a static schedule)")
    sy.add_argument("--width", type=int, default=256, help="screen width (default 256)")
    sy.add_argument("--height", type=int, default=256, help="screen height (default 256)")
    sy.add_argument("--out", metavar="DIR", type=Path, default=Path("out/synth"),
                    help="output folder for synth.json (default: out/synth/)")
    sy.add_argument("--no-fit-check", action="store_true",
                    help="run the flow even when the block's multipliers, counted before "
                    "yosys's resource sharing, exceed the device's")
    sy.add_argument("--mapper", choices=("abc9", "abc"), default="abc9",
                    help="yosys's LUT mapper: ABC9, synth_ecp5's own (default), or classic "
                    "ABC, several times faster on a whole pipeline")
    sy.add_argument("--router", choices=("router1", "router2"), default="router1",
                    help="nextpnr's router: router1 (default) or router2")
    sy.add_argument("--tools", choices=("auto", "native", "yowasp"), default="auto",
                    help="yosys and nextpnr-ecp5 from the PATH where they are there, else "
                    "the yowasp packages of this Python environment (auto, default); or "
                    "only one of the two")
    sy.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                    help="threads of a native nextpnr-ecp5 (default: the machine's cores; "
                    "the yowasp build runs one)")
    sy.add_argument("-q", "--quiet", action="store_true", help="no progress")

    sw = sub.add_parser("sweep", help="what each accuracy knob costs: errors, cycles (and "
                        "area, fmax) per point, Pareto plots")
    sw.add_argument("--scenes", default="sphere,vase,icosahedron",
                    help="comma-separated scene files or example names (default "
                         "sphere,vase,icosahedron)")
    sw.add_argument("--grid", default="reduced",
                    help="reduced (default; minutes), widths (for --synth), clock (lookahead, "
                         "for --synth spans), area (for --synth pixels --cells), setup (the "
                         "setup's and row unit's pace, on a dense scene) or full "
                         "(docs/sweep.md)")
    sw.add_argument("--config", metavar="FILE.toml", type=Path,
                    help="the base configuration (default: the built-in one)")
    sw.add_argument("--synth", choices=["spans", "pixels"], default=None,
                    help="also synthesise each point's span unit (spans), or the span unit "
                         "and the units after it (pixels: the baselines' normalisation and "
                         "the shading) on the ECP5 (minutes per point, cached): area, fmax "
                         "and time per frame")
    sw.add_argument("--cells", action="store_true",
                    help="also count each point's whole pipeline at word level and its "
                         "MULT18X18D (two yosys passes of a minute or two per point, cached): "
                         "the price of the setup and the row unit, which the ECP5 flow places "
                         "whole only in hours, and only where they fit")
    sw.add_argument("--jobs", type=int, default=1, help="points in parallel processes")
    sw.add_argument("--dask", metavar="ADDRESS", help="run the points on this Dask "
                    "distributed scheduler instead (tcp://host:8786)")
    sw.add_argument("--out", metavar="DIR", type=Path, default=Path("out/sweep"))
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress")

    ad = sub.add_parser("advise", help="the smallest word lengths that meet an error target "
                        "on a scene, measured")
    ad.add_argument("scene", metavar="SCENE", help="a scene file or an example's name")
    ad.add_argument("--max-lsb", type=float, help="largest total error, in 8-bit LSBs of a "
                    "unit-weight diffuse term")
    ad.add_argument("--max-deg", type=float, help="largest total error, degrees")
    ad.add_argument("--config", metavar="FILE.toml", type=Path)
    ad.add_argument("--synth", choices=["spans"], default=None,
                    help="synthesise each candidate's span unit: the area and fmax saved")
    ad.add_argument("--out", metavar="DIR", type=Path, default=Path("out/advise"))
    ad.add_argument("-q", "--quiet", action="store_true")

    sub.add_parser("config", help="print the default configuration as TOML")
    return p


def _cmd_run(args) -> int:
    from arcshade.model.scene_file import (
        default_scene,
        load_scene,
        obj_scene,
        scene_text,
        screen_triangles,
    )

    from .progress import Bar, Progress
    from .run import RUN_FILES, simulate, summary_lines, write_run

    cfg = PipelineConfig.load(args.config) if args.config else None
    front_end = None
    if args.scene and args.triangles:
        raise InputError(f"{args.scene}: give a scene file or --triangles, not both")
    if args.size is not None and (args.scene or args.triangles):
        raise InputError(f"--size: sizes the built-in default scene only; "
                         f"{args.scene or args.triangles} gives its own size (a scene file in "
                         "[camera] width and height, a triangles file in width and height)")
    extra = {}
    if args.scene and Path(args.scene).suffix.lower() == ".obj":
        # an OBJ alone: fitted to the default camera, one light, the default
        # material; the scene file that reproduces the run goes beside it
        obj = Path(args.scene)
        if not obj.is_file():
            raise InputError(f"{obj}: cannot read (no such file)")
        sc = obj_scene(obj)
        scene, front_end = screen_triangles(sc)
        extra["scene.toml"] = scene_text(sc, obj.resolve())
    elif args.scene:
        sc = load_scene(scene_path(args.scene))
        scene, front_end = screen_triangles(sc)
        if cfg is None:
            cfg = sc.config
    elif args.triangles:
        scene = load_triangles(args.triangles)
    else:
        size = 256 if args.size is None else args.size
        if not 8 <= size <= MAX_SCREEN:
            raise InputError(f"--size: {size} is outside [8, {MAX_SCREEN}]")
        scene = default_scene(size)
    cfg = cfg if cfg is not None else PipelineConfig()
    try:  # a setup or row latency below its schedule's, refused before anything runs
        setup_latency(cfg, scene.width, scene.height)
        row_latency(cfg, scene.width, scene.height)
    except ConfigError as e:
        raise ConfigError(f"{args.config or args.scene}: {e}") from None
    progress = Progress(args.quiet)
    progress.expect(*([args.sim] if args.sim != "golden" else []), "images")
    res = simulate(scene, cfg, progress, args.effects)
    res.front_end = front_end
    if args.sim != "golden":
        from .cosim import run_rtl

        say = progress.say

        if args.sim == "pysim":
            # about 30 s to compile, then some 15 cycles per second on a busy frame
            minutes = (30 + res.cycles.total / 15) / 60
            say(f"RTL in the Amaranth simulator: {res.cycles.total} cycles to run, about "
                f"{minutes:.0f} min (use a small --triangles file for quick checks)")
        elif args.sim == "icarus":
            # one to ten cycles per second, depending on the word lengths
            # (docs/simulators.md): for small --triangles files
            say(f"RTL in cocotb + Icarus Verilog: {res.cycles.total} cycles to run, about "
                f"{res.cycles.total / 3 / 60:.0f} min (use a small --triangles file)")
        sb = cfg.formats.subpixel_bits
        # on a terminal a bar over the simulated cycles, else a line now and then
        bar = None if args.quiet else Bar(args.sim, res.cycles.total, after_s=0.0)
        on_cycle = (lambda c, n: bar.update(c, f"cycle {c}, {n} pixels")) \
            if bar is not None and bar.enabled else None
        try:
            co = run_rtl(args.sim, res.frame, res.scene.quantised_verts(sb), res.vertex_vectors,
                         res.cfg, res.gold, res.cycles, progress=say, on_cycle=on_cycle)
        finally:
            if bar is not None:
                bar.clear()
        progress.done(args.sim)
        res.sim = {"name": args.sim, "cycle_exact": co.cycle_exact}
        res.rtl = co
    report = write_run(res, args.out, progress, extra)
    progress.close()
    if not args.quiet:
        for line in summary_lines(report):
            print(line)
        print(f"wrote {args.out}/: {' '.join((*RUN_FILES, *extra))}")
        if extra:
            print(f"  {args.out}/scene.toml: the scene file of this run "
                  f"(arcshade run {args.out}/scene.toml repeats it)")
    return 0


def _cmd_bounds(args) -> int:
    from arcshade.model.bounds import paper_figures

    from .outputs import staged_output, write_json

    with staged_output(args.out) as stage:
        numbers = paper_figures(stage)
        write_json(stage / "bounds.json", numbers)
    for k, v in numbers.items():
        print(f"{k:<40} {v:.6g}")
    print(f"wrote {args.out}/")
    return 0


def _design(args) -> PipelineConfig:
    """The configuration to elaborate: ``--config``, the scene's own
    ``[pipeline]`` and its effects with ``--scene`` (which also sets the
    screen size)."""
    cfg = PipelineConfig.load(args.config) if args.config else None
    if args.scene is not None:
        from arcshade.model.scene_file import load_scene, screen_triangles

        from .run import effects_for

        sc = load_scene(scene_path(args.scene, "--scene"))
        scene, _ = screen_triangles(sc)
        cfg = cfg or sc.config or PipelineConfig()
        args.width, args.height = scene.width, scene.height
        cfg = cfg.replace(effects=effects_for(scene, cfg, args.effects))
    _screen(args)
    cfg = cfg or PipelineConfig()
    if cfg.method.interpolation is Interpolation.GOURAUD:
        from arcshade.model.effects import INTENSITY_OUTPUT

        # the scene's lights shade the vertices upstream; the pipeline scales
        cfg = cfg.replace(effects=INTENSITY_OUTPUT)
    return cfg


def _cmd_verilog(args) -> int:
    from .outputs import staged_output
    from .verilog import generate

    cfg = _design(args)
    text = generate(cfg, args.width, args.height)
    out = args.output
    with staged_output(out.parent if str(out.parent) else Path(".")) as stage:
        (stage / out.name).write_text(text, encoding="utf-8")
    print(f"wrote {out} ({len(text.splitlines())} lines)")
    return 0


def _screen(args) -> None:
    for key in ("width", "height"):
        v = getattr(args, key)
        if not 1 <= v <= MAX_SCREEN:
            raise InputError(f"--{key}: {v} is outside [1, {MAX_SCREEN}]")


def _cmd_synth(args) -> int:
    import time

    from .outputs import staged_output, write_json
    from .synth import SynthError, summary_lines, synthesise

    cfg = _design(args)
    t0 = time.perf_counter()

    def say(text):
        if not args.quiet:
            print(f"  {time.perf_counter() - t0:7.1f} s  {text}", file=sys.stderr, flush=True)

    try:
        rec = synthesise(cfg, args.width, args.height, block=args.block, speed=args.speed,
                         fit_check=not args.no_fit_check, mapper=args.mapper, router=args.router,
                         tools=args.tools, threads=args.threads, progress=say)
    except SynthError as e:
        print(f"arcshade: synthesis failed: {e}", file=sys.stderr)
        return 1
    with staged_output(args.out) as stage:
        write_json(stage / "synth.json", rec)
    for line in summary_lines(rec):
        print(line)
    print(f"wrote {args.out}/synth.json")
    return 0


def _cmd_sweep(args) -> int:
    from .sweep import points, run_sweep, write_sweep

    if not 1 <= args.jobs <= 256:
        raise InputError(f"--jobs: {args.jobs} is outside [1, 256]")
    base = PipelineConfig.load(args.config) if args.config else PipelineConfig()
    pts = points([s for s in args.scenes.split(",") if s], args.grid, base, args.synth,
                 args.cells)

    def tick(done, total, row):
        if not args.quiet:
            normal = "no normals" if row["error_max_deg"] is None else \
                f"{row['error_max_deg']:.4f} deg, {row['error_max_lsb']:.3f} LSB"
            print(f"  [{done}/{total}] {row['scene']} {row['point']}: {normal}, image "
                  f"{row['image_error_max_lsb']:.0f} LSB, {row['cycles']} cycles",
                  file=sys.stderr, flush=True)

    rows = run_sweep(pts, args.jobs, args.dask, tick)
    names = write_sweep(rows, args.out)
    if not args.quiet:
        print(f"wrote {args.out}/: {' '.join(names)}")
    return 0


def _cmd_advise(args) -> int:
    from .outputs import staged_output, write_json
    from .sweep import advise

    for name in ("max_lsb", "max_deg"):
        v = getattr(args, name)
        if v is not None and not v > 0:
            raise InputError(f"--{name.replace('_', '-')}: {v} must be above 0")
    base = PipelineConfig.load(args.config) if args.config else PipelineConfig()

    def tick(row):
        if not args.quiet:
            print(f"  normal_frac {row['normal_frac']}, guard_bits {row['guard_bits']}, "
                  f"coef_bits {row['coef_bits']}: {row['error_max_deg']:.4f} deg, "
                  f"{row['error_max_lsb']:.3f} LSB", file=sys.stderr, flush=True)

    rec = advise(args.scene, base, max_lsb=args.max_lsb, max_deg=args.max_deg,
                 synth=args.synth, progress=tick)
    with staged_output(args.out) as stage:
        write_json(stage / "advise.json", rec)
    a, u = rec["advised"], rec["uniform"]
    print(f"{rec['scene']}: normal_frac {a['normal_frac']}, guard_bits {a['guard_bits']}, "
          f"coef_bits {a['coef_bits']}: {a['error_max_deg']:.4f} deg, "
          f"{a['error_max_lsb']:.3f} LSB ({rec['points_measured']} points measured)")
    if u is not None:
        print(f"uniform: every word {u['normal_frac']} bits: {u['error_max_deg']:.4f} deg, "
              f"{u['error_max_lsb']:.3f} LSB")
    if "saved" in rec:
        print("saved against uniform: " + ", ".join(f"{k} {v:g}" for k, v in rec["saved"].items()))
    return 0


def _cmd_config(args) -> int:
    from importlib.resources import files

    sys.stdout.write(files("arcshade.model").joinpath("default.toml").read_text())
    return 0


def main(argv: list[str] | None = None) -> int:
    commands = {"run": _cmd_run, "bounds": _cmd_bounds, "verilog": _cmd_verilog,
                "config": _cmd_config, "synth": _cmd_synth, "sweep": _cmd_sweep,
                "advise": _cmd_advise}
    argv = list(sys.argv[1:] if argv is None else argv)
    # no command means run: `arcshade`, `arcshade vase`, `arcshade --size 64`
    if not argv or (argv[0] not in commands and argv[0] not in ("-h", "--help", "--version")):
        argv = ["run", *argv]
    args = _parser().parse_args(argv)
    command = args.command
    # SIGTERM (`kill`, a job scheduler) unwinds as Ctrl-C does
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        if getattr(args, "out", None) is not None:
            from .outputs import check_output_folder

            check_output_folder(args.out)
        return commands[command](args)
    except InputError as e:
        print(f"arcshade: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:
        print(f"arcshade: error: {e.filename or ''}: {e.strerror}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as e:
        signum = getattr(e, "signum", signal.SIGINT)
        print(f"arcshade: {command}: interrupted ({signal.Signals(signum).name})",
              file=sys.stderr)
        return 128 + signum
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
