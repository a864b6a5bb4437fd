"""Golden-model throughput on a 1024 x 1024 frame of the default scene.

Prints pixels per second for: the fixed-point model alone (raster included,
then excluded), a full ``run`` (float algorithm, references, budget, cycle
model, images, dump), and the span recurrence against a straightforward
per-pixel Python loop of the same integer arithmetic on a sample of spans,
all measured in this one run; quote the ratios, not the absolute times.

    python bench/bench_model.py [--size 1024] [--repeat 3] [--sample 3000]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from arcshade.model.config import PipelineConfig
from arcshade.model.geometry import Frame
from arcshade.model.golden import golden
from arcshade.model.recurrence import FixedOps, run_arcs
from arcshade.model.scalar import difference_arcs
from arcshade.model.scene_file import default_scene
from arcshade.sim.run import Progress, simulate, write_run


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sample", type=int, default=3000, help="spans in the Python loop")
    args = ap.parse_args()

    cfg = PipelineConfig()
    scene = default_scene(args.size)
    sb = cfg.formats.subpixel_bits
    verts = scene.quantised_verts(sb)

    def build():
        return Frame.build(verts, scene.normals, scene.width, scene.height, sb)

    t_frame, frame = best(build, args.repeat)
    t_gold, gold = best(lambda: golden(frame, cfg), args.repeat)
    pixels = gold.raw.shape[0]

    def full():
        with tempfile.TemporaryDirectory() as d:
            res = simulate(scene, cfg, Progress(quiet=True))
            write_run(res, d, Progress(quiet=True))

    t_full, _ = best(full, max(1, args.repeat - 1))

    # the span recurrence: vectorised driver vs a per-pixel Python loop
    span = gold.interp.arcs["span"]
    rng = np.random.default_rng(0)
    pick = np.sort(rng.choice(span.n.size, size=min(args.sample, span.n.size), replace=False))
    n, n0, d1 = span.n[pick], span.n0[pick], span.d1[pick]
    k1, kp = span.coef1[pick], span.coefp[pick]
    p = cfg.method.lookahead
    g = cfg.formats.diff_guard_bits
    ops = FixedOps(cfg.formats.state_frac, cfg.formats.rounding, g)
    t_vec, vec = best(lambda: run_arcs(n, n0, d1, cfg.method.form, k1, kp, p, ops), args.repeat)
    args_py = (n.tolist(), n0.tolist(), d1.tolist(),
               list(zip(k1.mant.tolist(), k1.exp.tolist(), strict=True)),
               list(zip(kp.mant.tolist(), kp.exp.tolist(), strict=True)), p, g)
    t_py, py = best(lambda: difference_arcs(*args_py), 1)
    assert np.array_equal(vec, np.array(py, dtype=np.int64).reshape(-1, 3)), "loop disagrees"
    sample_px = int(n.sum())
    t_vec_all, _ = best(
        lambda: run_arcs(span.n, span.n0, span.d1, cfg.method.form, span.coef1, span.coefp, p,
                         ops), args.repeat)

    rate = {
        "golden (raster + fixed-point model)": pixels / (t_frame + t_gold),
        "golden (fixed-point model alone)": pixels / t_gold,
        "full run (references, budget, images)": pixels / t_full,
        "span recurrence, vectorised, all spans": span.n.sum() / t_vec_all,
        "span recurrence, vectorised, sample": sample_px / t_vec,
        "span recurrence, per-pixel Python loop": sample_px / t_py,
    }
    print(f"scene {scene.name}: {frame.triangles} triangles, {pixels} pixels, "
          f"{frame.raster.tri.size} rows; best of {args.repeat}")
    for k, v in rate.items():
        print(f"  {k:<42} {v / 1e6:8.3f} Mpixel/s")
    print(f"  ratio vectorised / Python loop (same spans): {t_py / t_vec:8.1f}x")
    alone = rate["golden (fixed-point model alone)"]
    loop = rate["span recurrence, per-pixel Python loop"]
    print(f"  ratio fixed-point model alone / Python loop: {alone / loop:8.1f}x")
    print(f"  ratio full run / fixed-point model alone:   {t_gold / t_full:8.3f}")


if __name__ == "__main__":
    main()
