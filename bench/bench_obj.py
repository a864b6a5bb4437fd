"""OBJ loading and the front end on a 100 000-face mesh.

Writes a torus of ``--faces`` triangles (250 x 200 quads by default) as an
OBJ with ``vn`` and ``f v//vn`` records, and one without normals (``f v``,
normals made by the reader), then times, best of ``--repeat``: the
line-by-line reader (``_read_checked``, which names the line of any
problem), the whole reader (``load_obj``, a file at a time), and the front
end (projection, culling, subdivision, the no-pixel test) at 1024 x 768.
Quote the ratios, measured in this one run.

    python bench/bench_obj.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np
from arcshade.model.config import PipelineConfig
from arcshade.model.errors import read_input
from arcshade.model.obj import _read_checked, load_obj
from arcshade.model.scene_file import obj_scene, screen_triangles
from arcshade.model.subdivide import subdivide
from bench_model import best  # the same best-of-n timing (bench/ is on the path)


def torus_obj(path: Path, nu: int, nv: int, normals: bool) -> int:
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)[:, None]
    v = np.linspace(0, 2 * np.pi, nv, endpoint=False)[None, :]
    p = np.stack([(1 + 0.4 * np.cos(v)) * np.cos(u), (1 + 0.4 * np.cos(v)) * np.sin(u),
                  0.4 * np.sin(v) + 0 * u], -1).reshape(-1, 3)
    n = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v) + 0 * u],
                 -1).reshape(-1, 3)
    i, j = np.arange(nu)[:, None], np.arange(nv)[None, :]
    a, b = i * nv + j, (i + 1) % nu * nv + j
    c, d = (i + 1) % nu * nv + (j + 1) % nv, i * nv + (j + 1) % nv
    f = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                        np.stack([a, c, d], -1).reshape(-1, 3)]) + 1
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in p]
    if normals:
        lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in n]
        lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in f]
    else:
        lines += [f"f {a} {b} {c}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")
    return len(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cfg = PipelineConfig()
    with tempfile.TemporaryDirectory() as d:
        for normals in (True, False):
            path = Path(d) / f"torus{'_vn' if normals else ''}.obj"
            faces = torus_obj(path, 250, 200, normals)
            measure(path, faces, normals, cfg, args.repeat)


def measure(path: Path, faces: int, normals: bool, cfg: PipelineConfig, repeat: int) -> None:
    sb = cfg.formats.subpixel_bits
    text = read_input(path)
    t_lines, _ = best(lambda: _read_checked(path, text), repeat)
    t_load, _ = best(lambda: load_obj(path), repeat)

    def front_end():
        sc = obj_scene(path)
        sc = dataclasses.replace(sc, camera=dataclasses.replace(sc.camera, width=1024,
                                                                height=768))
        scene, _ = screen_triangles(sc)
        scene, _ = subdivide(scene, cfg.method.subdivide_below, cfg.method.subdivide_depth, sb)
        return scene.covering(sb)

    t_all, (scene, dropped) = best(front_end, repeat)
    what = "with vn" if normals else "without vn (normals made)"
    print(f"{faces} faces, {what}: {len(scene.verts)} triangles kept, "
          f"{dropped} cover no pixel")
    print(f"  records, line by line       {t_lines:7.3f} s")
    print(f"  load_obj (file at a time)   {t_load:7.3f} s   "
          f"ratio line by line / load_obj {t_lines / t_load:5.2f}x")
    print(f"  load and front end          {t_all:7.3f} s")

if __name__ == "__main__":
    main()
