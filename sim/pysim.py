"""Driving Amaranth components in the Amaranth simulator.

:func:`run_stream` feeds a component's ``i`` stream from a list of records
and collects its ``o`` stream, optionally with random backpressure, and
returns what came out and in which cycle. Cycle ``c`` is the ``c``-th
rising clock edge after reset; a transfer "in cycle ``c``" is one where
``valid`` and ``ready`` were both high just before that edge.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from pathlib import Path

from amaranth.sim import Simulator
from arcshade.hdl.records import pack, unpack

__all__ = ["StreamRun", "run_stream"]


@dataclass
class StreamRun:
    outputs: list  # unpacked output payloads, in order
    out_cycles: list[int]  # the cycle of each output transfer
    in_cycles: list[int]  # the cycle of each input transfer
    cycles: int  # cycles simulated


def run_stream(dut, records, *, ready=1.0, seed=0, max_cycles=None, vcd: Path | None = None,
               expect: int | None = None, progress=None) -> StreamRun:
    """Simulate ``dut`` on ``records`` until ``expect`` outputs (or until idle).

    ready : probability that ``o.ready`` is high in a cycle (1.0: always)
    max_cycles : stop after this many cycles (default: generous for the work)
    vcd : write a waveform of the whole run to this file
    progress : called as ``progress(cycles, outputs)`` every 2 000 cycles
    """
    in_layout = dut.i.payload.shape()
    out_layout = dut.o.payload.shape()
    words = [pack(in_layout, r) for r in records]
    rng = random.Random(seed)
    if max_cycles is None:
        steps = sum(int(r.get("steps", 1)) for r in records)
        max_cycles = 1000 + 4 * (steps + len(records)) * (1 if ready >= 1 else int(4 / ready))
    res = StreamRun([], [], [], 0)

    async def bench(ctx):
        k = 0
        idle = 0
        for c in range(max_cycles):
            have = k < len(words)
            ctx.set(dut.i.valid, have)
            if have:
                ctx.set(dut.i.payload.as_value(), words[k])
            r = ready >= 1 or rng.random() < ready
            ctx.set(dut.o.ready, r)
            took = have and ctx.get(dut.i.ready)
            gave = r and ctx.get(dut.o.valid)
            if gave:
                res.outputs.append(unpack(out_layout, ctx.get(dut.o.payload.as_value())))
                res.out_cycles.append(c)
            await ctx.tick()
            if took:
                res.in_cycles.append(c)
                k += 1
            res.cycles = c + 1
            if progress is not None and res.cycles % 2000 == 0:
                progress(res.cycles, len(res.outputs))
            if expect is not None and len(res.outputs) >= expect:
                return
            idle = 0 if (have or gave) else idle + 1
            if expect is None and idle > 64:
                return

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    if vcd is not None:
        vcd = Path(vcd)
        vcd.parent.mkdir(parents=True, exist_ok=True)
        with sim.write_vcd(str(vcd)):
            sim.run()
    else:
        sim.run()
    return res
