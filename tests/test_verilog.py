"""Verilog out: `arcshade verilog` writes the configured pipeline, Verilator
lints it with the documented waivers only, and Icarus compiles it."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from arcshade.sim.cli import main
from arcshade.sim.verilog import LINT_WAIVERS, TOP, compile_icarus, lint

pytestmark = pytest.mark.rtl

NARROW = """
[formats]
normal_frac = 9
guard_bits = 3
diff_guard_bits = 2
coef_bits = 12
offset_frac = 6
[method]
lookahead = 1
"""


@pytest.fixture(scope="module")
def verilog_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("verilog")
    cfg = d / "narrow.toml"
    cfg.write_text(NARROW)
    out = d / "pipeline.v"
    assert main(["verilog", "--config", str(cfg), "--width", "64", "--height", "32",
                 "-o", str(out)]) == 0
    return out


def test_verilog_names_the_top_and_its_streams(verilog_file):
    text = verilog_file.read_text()
    assert f"module {TOP}(" in text
    for port in ("clk", "rst", "i__valid", "i__ready", "i__payload", "o__valid", "o__ready",
                 "o__payload"):
        assert port in text


@pytest.mark.skipif(shutil.which("verilator") is None, reason="verilator not installed")
def test_verilator_lint_passes_with_the_documented_waivers(verilog_file):
    """Clean with the waivers; without them, every waived warning occurs
    (none is waived for nothing); and docs/rtl.md lists exactly these."""
    r = lint(verilog_file)
    assert r.returncode == 0, r.stdout + r.stderr
    bare = subprocess.run(["verilator", "--lint-only", "-Wall", "--top-module", TOP,
                           str(verilog_file)], capture_output=True, text=True)
    raised = set(re.findall(r"%Warning-([A-Z]+)", bare.stdout + bare.stderr))
    assert set(LINT_WAIVERS) <= raised, raised
    docs = (Path(__file__).parent.parent / "docs" / "rtl.md").read_text()
    assert set(re.findall(r"^\| `-Wno-([A-Z]+)` \|", docs, re.M)) == set(LINT_WAIVERS)


@pytest.mark.skipif(shutil.which("iverilog") is None, reason="iverilog not installed")
def test_icarus_compiles_it(verilog_file, tmp_path):
    r = compile_icarus(verilog_file, tmp_path / "pipeline.vvp")
    assert r.returncode == 0, r.stdout + r.stderr


def test_bad_screen_size_is_refused(tmp_path, capsys):
    assert main(["verilog", "--width", "0", "-o", str(tmp_path / "x.v")]) == 2
    assert "--width: 0" in capsys.readouterr().err
    assert not (tmp_path / "x.v").exists()
