"""What more latency buys the row unit: its stages, the estimated delay of
each, and the register bits the cut places, by elaboration alone (no
synthesis). (The setup runs on a static schedule of shared units,
``model/schedule.py``, and has no such cut.)

    python bench/stage_depths.py [--rows 16,32,64,128]

For each latency, :func:`arcshade.hdl.stages.pipelined` cuts the row
unit's logic as the RTL does (``row_latency``; the other settings at the
defaults) into the stages that latency leaves its logic (the latency less
the queue's two), and its
:class:`~arcshade.hdl.stages.Stages` reports the stages, the budget per
stage (the estimate, in ns of an ECP5 with routing: it ranks paths, nextpnr
times them) and the bits of its delay registers. Those registers form
delay lines: a value read ``n`` stages after the one that forms it passes
``n`` registers. The lines of ``--long`` stages or more could be kept in
block RAM instead of flip-flops (a memory written and read ``n`` cycles
apart), so the table also gives their share of the bits, and the DP16KD
(36 bits wide, 512 deep) they would take, one memory per pair of stages
that such lines join.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict

import arcshade.hdl.row_unit as row_unit
from amaranth.hdl import Fragment
from arcshade.model.config import PipelineConfig

#: the width of a DP16KD in its 512-deep mode
RAM_BITS = 36


def delay_lines(cut) -> list[tuple[int, int, int]]:
    """``(width, first stage, last stage)`` of each delay line in ``cut``:
    the registers that carry one slice of one signal from the stage that
    forms it to the last stage that reads it."""
    last: dict[tuple, int] = {}
    for sig_id, start, stop, stage in cut._copies:
        key = (sig_id, start, stop)
        last[key] = max(last.get(key, 0), stage)
    # the block's inputs are in stage 0, and not among the signals it placed
    return [(stop - start, cut._where.get(sig_id, (None, 0))[1], end)
            for (sig_id, start, stop), end in last.items()]


def measure(block: str, cfg: PipelineConfig, long: int) -> dict:
    cuts = []
    mod = row_unit
    real = mod.pipelined

    def keep(build, stages, key=None, interval=1, valid=None):
        made = real(build, stages, None, interval, valid)  # no kept budget: search afresh
        cuts.append((stages, made[2]))
        return made

    mod.pipelined = keep
    try:
        top = row_unit.RowUnit(cfg, 256, 256)
        Fragment.get(top, None)
    finally:
        mod.pipelined = real
    ((stages, cut),) = cuts
    lines = delay_lines(cut)
    bits = sum(w * (end - first) for w, first, end in lines)
    assert bits == cut.registers, (bits, cut.registers)
    joined = defaultdict(int)  # (first, last) -> bits wide
    for w, first, end in lines:
        if end - first >= long:
            joined[first, end] += w
    long_bits = sum(w * (end - first) for (first, end), w in joined.items())
    rams = sum(math.ceil(w / RAM_BITS) for w in joined.values())
    return {"stages": stages, "budget_ns": cut.budget, "registers": cut.registers,
            "long_bits": long_bits, "rams": rams}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", default="16,32,64,128", help="row_latency to cut the row unit at")
    ap.add_argument("--long", type=int, default=8,
                    help="delay lines of this many stages or more count as block RAM "
                    "(default 8)")
    args = ap.parse_args()
    runs = [("row unit", "row_latency", int(v)) for v in filter(None, args.rows.split(","))]
    print(f"{'block':<10}{'latency':>22}{'stages':>8}{'ns/stage':>10}{'MHz':>7}"
          f"{'register bits':>15}{f'in lines >= {args.long}':>16}{'DP16KD':>8}")
    for block, name, value in runs:
        print(f"    {block}, {name} {value}", file=sys.stderr, flush=True)
        cfg = PipelineConfig().replace(timing={name: value})
        r = measure("rows", cfg, args.long)
        print(f"{block:<10}{f'{name} {value}':>22}{r['stages']:8d}{r['budget_ns']:10.1f}"
              f"{1e3 / r['budget_ns']:7.1f}{r['registers']:15d}{r['long_bits']:16d}"
              f"{r['rams']:8d}", flush=True)
    print("(MHz: 1 / the budget, what the estimate allows; the device has 83 640 flip-flops "
          "and 208 DP16KD, of which the default pipeline takes 43 492 and 88)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
