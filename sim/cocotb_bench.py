"""The cocotb testbench of the generated pipeline (run by :mod:`arcshade.sim.icarus`).

It drives the triangle records of a stimulus file into ``i``, holds ``o.ready``
high with a given probability, collects every pixel record with its cycle,
writes them to a response file (:mod:`arcshade.sim.stream_files`), and, when
given the expected pixels, compares every one as integers and the cycle of
every one with the cycle model, failing the test on any difference.

Cycle ``c`` is the ``c``-th rising clock edge after the reset cycle, as in
:mod:`arcshade.sim.pysim` and the Verilator harness. Parameters come in the
environment:

``ARCSHADE_STIMULUS``, ``ARCSHADE_RESPONSE``
    the two files
``ARCSHADE_READY``, ``ARCSHADE_SEED``
    backpressure: probability of ``o.ready`` per cycle, and the seed
``ARCSHADE_EXPECT``, ``ARCSHADE_MAX_CYCLES``
    stop after this many pixels, or this many cycles
``ARCSHADE_EXPECTED`` (optional)
    an ``.npz`` with ``pixels`` (P, 6) and, to check cycles, ``cycles`` (P,)
"""

from __future__ import annotations

import json
import os
import random

import cocotb
import numpy as np
from cocotb.triggers import Timer

from .stream_files import read_stimulus, write_response

HALF_PERIOD_NS = 5


@cocotb.test()
async def stream_matches_golden_model(dut):
    env = os.environ
    bits, words = read_stimulus(env["ARCSHADE_STIMULUS"])
    ready_p = float(env.get("ARCSHADE_READY", "1"))
    rng = random.Random(int(env.get("ARCSHADE_SEED", "0")))
    expect = int(env["ARCSHADE_EXPECT"])
    max_cycles = int(env["ARCSHADE_MAX_CYCLES"])
    out_bits = len(dut.o__payload)
    if len(dut.i__payload) != bits:
        raise AssertionError(f"stimulus records are {bits} bits, the design takes "
                             f"{len(dut.i__payload)}")

    # one reset cycle: every register takes its initial value
    dut.rst.value = 1
    dut.i__valid.value = 0
    dut.o__ready.value = 0
    dut.clk.value = 0
    await Timer(HALF_PERIOD_NS, unit="ns")
    dut.clk.value = 1
    await Timer(HALF_PERIOD_NS, unit="ns")
    dut.rst.value = 0

    out_cycles, out_words = [], []
    k = c = 0
    driven = (None, None, None)  # write a port only when its value changes
    while c < max_cycles and len(out_words) < expect:
        have = k < len(words)
        ready = ready_p >= 1 or rng.random() < ready_p
        now = (int(have), words[k] if have else driven[1], int(ready))
        if now[0] != driven[0]:
            dut.i__valid.value = now[0]
        if now[1] != driven[1]:
            dut.i__payload.value = now[1]
        if now[2] != driven[2]:
            dut.o__ready.value = now[2]
        driven = now
        dut.clk.value = 0
        await Timer(HALF_PERIOD_NS, unit="ns")  # the inputs' logic settles
        took = have and int(dut.i__ready.value)
        if ready and int(dut.o__valid.value):
            out_cycles.append(c)
            out_words.append(dut.o__payload.value.to_unsigned())
        dut.clk.value = 1
        await Timer(HALF_PERIOD_NS, unit="ns")
        if took:
            k += 1
        c += 1
    write_response(env["ARCSHADE_RESPONSE"], out_bits, out_cycles, out_words, c)

    if env.get("ARCSHADE_EXPECTED"):
        _check(env["ARCSHADE_EXPECTED"], out_bits, out_cycles, env["ARCSHADE_RESPONSE"],
               ready_p)


def _check(expected_path, out_bits, out_cycles, response_path, ready_p):
    from arcshade.hdl.records import unpack_bytes

    from .cosim import compare, pixel_rows
    from .stream_files import read_response

    want = np.load(expected_path)
    resp = read_response(response_path, out_bits)
    layout = _pixel_layout_from(want)
    got = pixel_rows(unpack_bytes(layout, resp.records))
    mism = compare(want["pixels"], got)
    assert mism["count"] == 0, f"{mism['count']} pixels differ from the golden model: " \
                               f"{mism['first']}"
    if ready_p >= 1 and "cycles" in want:
        assert np.array_equal(np.asarray(out_cycles), want["cycles"]), \
            "pixels leave in other cycles than the cycle model's"


def _pixel_layout_from(want):
    from arcshade.hdl.records import pixel_layout
    from arcshade.model.config import PipelineConfig

    return pixel_layout(PipelineConfig.from_dict(json.loads(str(want["config"]))))
