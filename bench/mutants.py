"""Mutation check: do the model's tests notice a small, wrong change?

Each mutant below is one edit of the model (rounding modes, guard bits,
off-by-ones in the raster and the cycle model, constants of the setup
formulas, the effects' lane choice, ...). For each, a copy of the project is
made with the edit applied, and the model's tests (``pytest -m "not rtl"``)
run against the copy: the mutant is *killed* when a test fails. Every listed
mutant must be killed, or carry the argument that it is equivalent (changes
no result the model promises).

Usage::

    python bench/mutants.py                 # every mutant, then a summary table
    python bench/mutants.py --list          # the mutants and what each changes
    python bench/mutants.py guard-bits-4    # some of them, by name
    python bench/mutants.py --jobs 2        # pytest workers per mutant

A mutant is tried first on the tests most likely to catch it (``first``);
only if they pass does the whole model suite run, so a killed mutant costs
seconds and a surviving one the suite's full time (a few minutes). The
unmutated copy runs first, and must pass, or the check stops: a suite that
fails anyway kills every mutant and proves nothing. Exit status 0 when every
mutant that is not argued equivalent is killed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: the installed package's folders: the copy's ``arcshade.<name>`` is ``<folder>``
PACKAGES = {"model": "model", "hdl": "hdl", "sim": "sim", "scenes": "scenes"}


@dataclass(frozen=True)
class Mutant:
    """One edit: ``old`` (which must occur exactly once in ``path``)
    replaced by ``new``.

    name : identifier; path : file, from the project's root; why : what the
    edit breaks; first : test files or node ids tried first; equivalent :
    ``None``, or why the edit cannot change any result (then it need not be
    killed)
    """

    name: str
    path: str
    old: str
    new: str
    why: str
    first: tuple[str, ...] = ()
    equivalent: str | None = None


MUTANTS = [
    # -- word lengths and rounding ------------------------------------------
    Mutant("guard-bits-4", "model/golden.py",
           "FixedOps(self.fs, self.rnd, f.diff_guard_bits)",
           "FixedOps(self.fs, self.rnd, f.diff_guard_bits - 4)",
           "D keeps 4 fraction bits fewer than the RTL's word: errors grow on long spans",
           ("tests/test_accuracy.py",)),
    Mutant("normals-truncated", "model/golden.py",
           "return f.normal.quantise(normals, f.rounding, Overflow.SATURATE)",
           "return f.normal.quantise(normals, type(f.rounding).TRUNCATE, Overflow.SATURATE)",
           "the front end truncates the vertex normals instead of rounding them",
           ("tests/test_shared_words.py", "tests/test_accuracy.py")),
    Mutant("output-truncated", "model/golden.py",
           "rounded = shift_round(values, f.guard_bits, f.rounding)",
           "rounded = shift_round(values, f.guard_bits, type(f.rounding).TRUNCATE)",
           "the output words truncate the guard bits instead of rounding them",
           ("tests/test_accuracy.py",)),
    Mutant("half-up-ties-down", "model/fixed.py",
           "        return (v + half) >> s\n",
           "        return (v + half - (half > 0)) >> s\n",
           "shift_round's half_up sends ties down",
           ("tests/test_fixed.py",)),
    Mutant("convergent-ties-to-odd", "model/fixed.py",
           "((q & 1) == 1)", "((q & 1) == 0)",
           "shift_round's convergent rounds ties to odd",
           ("tests/test_fixed.py",)),
    Mutant("scaled-truncates", "model/fixed.py",
           "m = np.where(sh > 0, shift_round(v, right), v << np.maximum(-sh, 0))",
           "m = np.where(sh > 0, v >> right, v << np.maximum(-sh, 0))",
           "Scaled.from_int truncates its mantissa instead of rounding it",
           ("tests/test_fixed.py",)),
    Mutant("quantise-ties-down", "model/fixed.py",
           "q = fl + (y - fl >= 0.5)", "q = fl + (y - fl > 0.5)",
           "FixedFormat.quantise's half_up rounds ties down",
           ("tests/test_shared_words.py", "tests/test_fixed.py")),
    Mutant("saturate-one-short", "model/fixed.py",
           "return np.clip(v, self.min_int, self.max_int)",
           "return np.clip(v, self.min_int + 1, self.max_int)",
           "saturation stops one LSB short of the format's most negative value",
           ("tests/test_fixed.py", "tests/test_shared_words.py")),
    Mutant("vertices-floored", "model/scenes.py",
           "np.floor(self.verts * (1 << subpixel_bits) + 0.5)",
           "np.floor(self.verts * (1 << subpixel_bits))",
           "the front end floors vertex coordinates onto the subpixel grid",
           ("tests/test_shared_words.py",)),
    # -- the setup's formulas -----------------------------------------------
    Mutant("corrected-c6", "model/golden.py",
           "self.c6 = f.state.quantise(1.0 / 6.0)", "self.c6 = f.state.quantise(1.0 / 5.0)",
           "the corrected polynomial's x**2 / 6 term in the fixed-point setup",
           ("tests/test_shared_words.py", "tests/test_accuracy.py")),
    Mutant("corrected-c45", "model/golden.py",
           "self.c45 = f.state.quantise(2.0 / 45.0)", "self.c45 = f.state.quantise(1.0 / 45.0)",
           "the corrected polynomial's 2 x**3 / 45 term in the fixed-point setup",
           ("tests/test_shared_words.py", "tests/test_accuracy.py")),
    Mutant("float-corrected-x2", "model/algorithm.py",
           "return x + x * x / 6.0 + 2.0 * x**3 / 45.0",
           "return x + x * x / 5.0 + 2.0 * x**3 / 45.0",
           "the float64 algorithm's corrected polynomial",
           ("tests/test_accuracy.py", "tests/test_algorithm.py")),
    Mutant("sin2-without-quarter", "model/golden.py",
           "return k.mul(k.one_minus_quarter())", "return k",
           "sin(phi)**2 taken as k instead of k (1 - k/4): the start step and lookahead",
           ("tests/test_accuracy.py",)),
    Mutant("start-series-g1", "model/golden.py",
           "g1 = self.scaled(2 * d + one_p, -p)", "g1 = self.scaled(2 * d, -p)",
           "the second-order start's (2d + 1) k / 2 term loses its + 1",
           ("tests/test_accuracy.py",)),
    Mutant("row-offset-reciprocal", "model/golden.py",
           "return (g * inv) >> (OFFSET_RECIP_BITS - self.p)",
           "return (g * inv) >> (OFFSET_RECIP_BITS - self.p + 1)",
           "the row unit's edge offsets come out halved",
           ("tests/test_accuracy.py",)),
    Mutant("subdivision-threshold", "model/config.py",
           "subdivide_below: float = 0.77", "subdivide_below: float = 0.7",
           "the seed's subdivision criterion cos psi < 0.77 moved to 0.7",
           ("tests/test_subdivide.py",)),
    Mutant("normal-spread-limit", "model/scenes.py",
           "MAX_NORMAL_SPREAD_DEG = 179.0", "MAX_NORMAL_SPREAD_DEG = 179.9",
           "vertex normals within a degree of opposite accepted, their midpoint ill defined",
           ("tests/test_cli.py::test_the_normal_spread_limit_on_both_sides",)),
    Mutant("pipeline-range", "model/subdivide.py",
           "PIPELINE_SPREAD_DEG = 90.0", "PIPELINE_SPREAD_DEG = 120.0",
           "triangles whose normals are 90 to 120 degrees apart reach the pipeline unsplit",
           ("tests/test_subdivide.py", "tests/test_cli.py")),
    Mutant("stimulus-normal-words", "sim/stimulus.py",
           '"n": q[t].tolist()}', '"n": (q[t] | 1).tolist()}',
           "the triangle records fed to the RTL carry other normal words than the model's",
           ("tests/test_shared_words.py",)),
    # -- raster ---------------------------------------------------------------
    Mutant("raster-first-row", "model/raster.py",
           "return -((half - ycoord) // one)  # ceil((y - half) / one)",
           "return -((half - ycoord) // one) + 1",
           "every triangle loses its first row",
           ("tests/test_raster.py",)),
    Mutant("raster-last-row", "model/raster.py",
           "return (ycoord - half) // one", "return (ycoord - half - 1) // one",
           "a triangle whose last vertex lies on a row centre loses that row",
           ("tests/test_raster.py",)),
    Mutant("raster-top-left", "model/raster.py",
           "top_left = ((dy == 0) & (dx > 0)) | (dy < 0)",
           "top_left = ((dy == 0) & (dx < 0)) | (dy < 0)",
           "the fill rule takes bottom edges instead of top edges",
           ("tests/test_raster.py",)),
    Mutant("raster-centre", "model/raster.py",
           "return index * (1 << subpixel_bits) + ((1 << subpixel_bits) >> 1)",
           "return index * (1 << subpixel_bits)",
           "pixels sampled at their corners instead of their centres",
           ("tests/test_raster.py",)),
    # -- cycle model ----------------------------------------------------------
    Mutant("cycles-setup-interval", "model/cycles.py",
           "        setup_begin += si\n", "        setup_begin += si + 1\n",
           "the setup accepts a triangle every setup_interval + 1 cycles",
           ("tests/test_cycles.py",)),
    Mutant("cycles-row-latency", "model/cycles.py",
           "begin = max(issue + lr, span_free)", "begin = max(issue + lr - 1, span_free)",
           "a row's values ready one cycle before the row unit forms them",
           ("tests/test_cycles.py",)),
    Mutant("cycles-row-grid", "model/cycles.py",
           "ready = -(-(setup_begin + ls) // ir) * ir",
           "ready = setup_begin + ls",
           "the row unit takes a triangle off the row interval's grid",
           ("tests/test_cycles.py",)),
    Mutant("cycles-fifo-depth", "model/cycles.py",
           "if q >= depth:", "if q > depth:",
           "the row queue holds one entry more than it has",
           ("tests/test_cycles.py",)),
    Mutant("cycles-pixel-latency", "model/cycles.py",
           "depth, lp = timing.row_fifo, timing.pixel_latency + shade_latency",
           "depth, lp = timing.row_fifo, timing.pixel_latency",
           "the shading unit's latency left out of each pixel's cycle",
           ("tests/test_cycles.py", "tests/test_baselines.py")),
    Mutant("cycles-later-shading", "model/cycles.py",
           "return self.total + latency_change if self.pixels else self.total",
           "return self.total + latency_change + 1 if self.pixels else self.total",
           "the full set's cycles one more than its shading unit's latency gives",
           ("tests/test_cycles.py",)),
    # -- depth test, references, OBJ --------------------------------------------
    Mutant("depth-pairs-unresolved", "model/visibility.py",
           "minlength=r.width * r.height)[pid] > 1)", "minlength=r.width * r.height)[pid] > 2)",
           "a position that two pixels share is not depth-tested: both are shown",
           ("tests/test_scenes.py",)),
    Mutant("reference-rows-shifted", "model/reference.py",
           "return row[new], np.cumsum(new) - 1",
           "return row[new], np.maximum(np.cumsum(new) - 2, 0)",
           "the references give each pixel the row before its own",
           ("tests/test_golden.py", "tests/test_accuracy.py")),
    Mutant("obj-negative-index", "model/obj.py",
           "return np.where(index > 0, index - 1, count + index), bool(ok[used].all())",
           "return np.where(index > 0, index - 1, count + index + 1), bool(ok[used].all())",
           "the fast OBJ reader counts negative indices from one record too late",
           ("tests/test_obj.py",)),
    # -- effects ----------------------------------------------------------------
    Mutant("effects-always-normal-lanes", "model/effects.py",
           "return dots if dots.lane_count < 3 else",
           "return dots if dots.lane_count < 1 else",
           "a lit scene steps three normal lanes where one or two dot lanes serve",
           ("tests/test_effects.py",)),
    Mutant("effects-dots-for-three", "model/effects.py",
           "return dots if dots.lane_count < 3 else",
           "return dots if dots.lane_count < 4 else",
           "three dot lanes stepped where the normal's three components and per-pixel "
           "dot products serve as well",
           ("tests/test_effects.py",)),
    Mutant("shade-weight-floored", "model/effects.py",
           "return np.floor(255.0 * w * (1 << WEIGHT_FRAC) + 0.5).astype(np.int64)",
           "return np.floor(255.0 * w * (1 << WEIGHT_FRAC)).astype(np.int64)",
           "the shading weights floored instead of rounded",
           ("tests/test_shared_words.py", "tests/test_effects.py")),
    # -- baselines ---------------------------------------------------------------
    Mutant("rsqrt-seed-floored", "model/normalise.py",
           "return np.floor(2.0**state_frac / np.sqrt(np.maximum(c, 0.25)) + 0.5)",
           "return np.floor(2.0**state_frac / np.sqrt(np.maximum(c, 0.25)))",
           "the reciprocal square root seeds floored instead of rounded",
           ("tests/test_shared_words.py",)),
    # -- the derived bound --------------------------------------------------------
    Mutant("bound-endpoint-gain", "model/error_bound.py",
           "ENDPOINT_GAIN = 3.0", "ENDPOINT_GAIN = 0.5",
           "the bound lets edge errors reach a span at a sixth of their size",
           ("tests/test_error_bound.py",)),
    Mutant("bound-loosened", "model/error_bound.py",
           "ENDPOINT_GAIN = 3.0", "ENDPOINT_GAIN = 6.0",
           "the bound counts edge errors twice over: still a bound, but a looser one",
           ("tests/test_error_bound.py::test_the_bound_is_not_vacuous_on_the_default_scene",)),
    Mutant("bound-rounding-fraction", "model/error_bound.py",
           "return 1.0 if Rounding(rounding) is Rounding.TRUNCATE else 0.5",
           "return 0.5",
           "the bound takes truncation's error as half an LSB",
           ("tests/test_error_bound.py",)),
]


def _copy(dest: Path) -> Path:
    """The project's sources, tests and data under ``dest``; returns the
    folder to put on ``PYTHONPATH`` (it holds ``arcshade``)."""
    for name in ("tests", "scenes", "docs"):
        shutil.copytree(ROOT / name, dest / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(ROOT / "pyproject.toml", dest / "pyproject.toml")
    site = dest / "site"
    shutil.copytree(ROOT / "src" / "arcshade", site / "arcshade",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for pkg, folder in PACKAGES.items():
        shutil.copytree(ROOT / folder, site / "arcshade" / pkg,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return site


def _source_path(dest: Path, path: str) -> Path:
    """Where the copy holds the project file ``path``."""
    folder, rest = path.split("/", 1)
    if folder in PACKAGES.values():
        pkg = next(k for k, v in PACKAGES.items() if v == folder)
        return dest / "site" / "arcshade" / pkg / rest
    return dest / path


def apply(m: Mutant, dest: Path) -> None:
    f = _source_path(dest, m.path)
    text = f.read_text()
    count = text.count(m.old)
    if count != 1:
        raise SystemExit(f"mutants: {m.name}: {m.path} holds the text to replace {count} "
                         "times, not once: update the mutant")
    f.write_text(text.replace(m.old, m.new))


def _pytest(dest: Path, site: Path, args: list[str], jobs: int) -> tuple[bool, str]:
    """Run the model's tests in the copy: (passed, last lines of output)."""
    env = {**os.environ, "PYTHONPATH": str(site), "PYTHONDONTWRITEBYTECODE": "1"}
    env["ARCSHADE_CACHE"] = str(dest / "cache")
    cmd = [sys.executable, "-m", "pytest", "-m", "not rtl", "-x", "-q", "-p", "no:cacheprovider",
           "--no-header", *(["-n", str(jobs)] if jobs > 1 else []), *args]
    r = subprocess.run(cmd, cwd=dest, env=env, capture_output=True, text=True)
    tail = [ln for ln in r.stdout.splitlines() if ln.startswith(("FAILED", "ERROR"))]
    tail = tail or r.stdout.strip().splitlines()[-1:]
    return r.returncode == 0, (tail[0] if tail else r.stderr.strip()[-200:])


def _check_copy_is_imported(dest: Path, site: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(site)}
    code = "import arcshade.model; print(arcshade.model.__file__)"
    r = subprocess.run([sys.executable, "-c", code], cwd=dest, env=env, capture_output=True,
                       text=True)
    if not r.stdout.strip().startswith(str(site)):
        raise SystemExit(f"mutants: the copy's package is not the one imported ({r.stdout.strip()}"
                         f"{r.stderr.strip()}): is arcshade installed in a way PYTHONPATH cannot "
                         "override?")


def run_mutant(m: Mutant | None, jobs: int) -> tuple[str, str, float]:
    """(verdict, detail, seconds) for mutant ``m`` (``None``: the unmutated copy)."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="arcshade-mutant-") as tmp:
        dest = Path(tmp)
        site = _copy(dest)
        if m is None:
            _check_copy_is_imported(dest, site)
        else:
            apply(m, dest)
            if m.first:
                ok, detail = _pytest(dest, site, list(m.first), jobs)
                if not ok:
                    return "killed", detail, time.perf_counter() - t0
        ok, detail = _pytest(dest, site, [], jobs)
    if m is None:
        return ("passes" if ok else "fails"), detail, time.perf_counter() - t0
    if not ok:
        return "killed", detail, time.perf_counter() - t0
    return ("equivalent" if m.equivalent else "SURVIVED"), m.equivalent or detail, \
        time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*", help="mutants to try (default: all)")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--jobs", type=int, default=1, help="pytest workers per run (default 1)")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the unmutated run (when it is known to pass)")
    a = ap.parse_args(argv)
    by_name = {m.name: m for m in MUTANTS}
    if a.list:
        for m in MUTANTS:
            print(f"{m.name:30s} {m.path:22s} {m.why}")
            if m.equivalent:
                print(f"{'':30s} equivalent: {m.equivalent}")
        return 0
    unknown = [n for n in a.names if n not in by_name]
    if unknown:
        print(f"mutants: unknown mutant {', '.join(unknown)} (--list names them)", file=sys.stderr)
        return 2
    chosen = [by_name[n] for n in a.names] if a.names else MUTANTS
    if not a.no_baseline:
        print("unmutated copy: running the model's tests ...", flush=True)
        verdict, detail, secs = run_mutant(None, a.jobs)
        print(f"unmutated copy: {verdict} ({secs:.0f} s)", flush=True)
        if verdict != "passes":
            print(f"mutants: the unmutated copy fails ({detail}): fix the suite first",
                  file=sys.stderr)
            return 1
    rows = []
    for i, m in enumerate(chosen, 1):
        verdict, detail, secs = run_mutant(m, a.jobs)
        rows.append((m, verdict, detail, secs))
        print(f"[{i}/{len(chosen)}] {m.name}: {verdict} in {secs:.0f} s -- {detail}", flush=True)
    killed = sum(v == "killed" for _, v, _, _ in rows)
    survived = [m.name for m, v, _, _ in rows if v == "SURVIVED"]
    print()
    print("| mutant | file | what it breaks | verdict | caught by |")
    print("|---|---|---|---|---|")
    for m, v, d, _ in rows:
        caught = d.split(" - ")[0].removeprefix("FAILED ").removeprefix("ERROR ")
        print(f"| {m.name} | `{m.path}` | {m.why} | {v} | {caught} |")
    print()
    print(f"{killed} of {len(rows)} killed" + (f"; survived: {', '.join(survived)}"
                                                 if survived else ""))
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
