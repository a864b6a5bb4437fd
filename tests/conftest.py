"""Shared test fixtures: small scenes and frames."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from arcshade.model.config import PipelineConfig
from arcshade.model.geometry import Frame
from arcshade.model.scene_file import default_scene
from arcshade.model.scenes import ScreenTriangles
from hypothesis import settings

#: cases per property test of the model: "ci" in the README's test command
#: (derandomised: the same cases every run, in every process), "nightly" for
#: the long random search (--hypothesis-profile=nightly)
CI_EXAMPLES = 500
NIGHTLY_EXAMPLES = 30000
settings.register_profile("ci", max_examples=CI_EXAMPLES, deadline=None, database=None,
                          derandomize=True)
settings.register_profile("nightly", max_examples=NIGHTLY_EXAMPLES, deadline=None,
                          database=None)
settings.load_profile("ci")

#: how many times its ci count a property test of the RTL runs, at most
RTL_SCALE_MAX = 20


def rtl_examples(n: int) -> int:
    """Cases for a property test of the RTL, where each case is a run of the
    Amaranth simulator (a second or more): ``n`` in the ci profile, in
    proportion under the others up to :data:`RTL_SCALE_MAX` times (20 n in
    nightly). Read when the test module is imported, after pytest has loaded
    the chosen profile."""
    return max(1, n * min(RTL_SCALE_MAX, settings.default.max_examples // CI_EXAMPLES))


#: what an ``rtl`` test runs and a model test must not: the external tools
#: (an Icarus or Verilator build, a Verilator harness from the build cache,
#: synthesis) and the CLI's RTL simulators
_RTL_TOOLS = ("iverilog", "vvp", "verilator", "make", "yosys", "nextpnr", "yowasp")
_RTL_SIMS = ("pysim", "icarus", "verilator")


def _runs_rtl(args) -> str | None:
    """What RTL tool the command line ``args`` runs, if any."""
    argv = [args] if isinstance(args, (str, bytes, os.PathLike)) else list(args)
    argv = [os.fsdecode(a) for a in argv]
    exe = Path(argv[0]).name if argv else ""
    if exe.startswith(_RTL_TOOLS):
        return exe
    if argv and ".cache" in argv[0] and "arcshade" in argv[0]:
        return f"a built harness ({argv[0]})"
    for flag, value in zip(argv, argv[1:], strict=False):
        if flag == "--sim" and value in _RTL_SIMS:
            return f"the command line's --sim {value}"
    if "synth" in argv[1:4] and "arcshade" in " ".join(argv):
        return "arcshade synth"
    return None


@pytest.fixture(autouse=True)
def _rtl_tests_are_marked(request, monkeypatch):
    """A test that elaborates or simulates the RTL, or runs an HDL tool,
    must be marked ``rtl`` (so that ``-m "not rtl"`` is the model's tests
    alone): unmarked, each of those fails the test with its name."""
    if request.node.get_closest_marker("rtl") is not None:
        return
    from amaranth.hdl import Fragment
    from amaranth.sim import Simulator

    def refuse(what):
        raise AssertionError(f"{request.node.nodeid} runs {what}: mark it rtl")

    real_popen = subprocess.Popen.__init__

    def popen(self, args, *a, **k):
        what = _runs_rtl(args)
        if what is not None:
            refuse(what)
        real_popen(self, args, *a, **k)

    monkeypatch.setattr(Simulator, "__init__", lambda self, *a, **k: refuse("the Amaranth "
                                                                           "simulator"))
    monkeypatch.setattr(Fragment, "get", staticmethod(lambda *a, **k: refuse("an "
                                                                            "elaboration")))
    monkeypatch.setattr(subprocess.Popen, "__init__", popen)


def frame_of(scene: ScreenTriangles, subpixel_bits: int = 4) -> Frame:
    return Frame.build(scene.quantised_verts(subpixel_bits), scene.normals, scene.width,
                       scene.height, subpixel_bits)


def random_cone_normals(rng, count, half_angle_deg):
    """(count, 3, 3) unit normals, each triangle's three within a cone of the
    given half angle around a random axis (so pairwise angles are at most
    twice it)."""
    axis = rng.normal(size=(count, 1, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    # a random direction in the cone: rotate the axis by an angle <= half_angle
    ang = np.radians(half_angle_deg) * np.sqrt(rng.uniform(size=(count, 3, 1)))
    perp = rng.normal(size=(count, 3, 3))
    perp -= np.sum(perp * axis, -1, keepdims=True) * axis
    perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
    n = axis * np.cos(ang) + perp * np.sin(ang)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def random_triangles(rng, count, width, height, min_size=2.0, max_size=120.0,
                     half_angle_deg=20.0) -> ScreenTriangles:
    centre = rng.uniform([0, 0], [width, height], size=(count, 1, 2))
    size = np.exp(rng.uniform(np.log(min_size), np.log(max_size), size=(count, 1, 1)))
    verts = centre + size * rng.uniform(-1, 1, size=(count, 3, 2))
    return ScreenTriangles(width, height, verts, random_cone_normals(rng, count, half_angle_deg))


@pytest.fixture(scope="session")
def default_frame() -> Frame:
    return frame_of(default_scene())


@pytest.fixture(scope="session")
def cfg() -> PipelineConfig:
    return PipelineConfig()
