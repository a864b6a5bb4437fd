"""Writing a run's files: all or nothing.

Every file of a run is first written into a private staging folder beside the
output folder; only when all of them exist are they moved into place, each by
an atomic rename. A failed or interrupted run therefore leaves no partial
file and never replaces a previous good result with a broken one.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from arcshade.model.errors import InputError

from .figures import compare_figure, heatmap_figure

__all__ = ["check_output_folder", "staged_output", "write_json", "write_npz", "write_image",
           "write_heatmap", "write_compare"]


def _unwritable(out_dir, e: OSError) -> InputError:
    return InputError(f"{out_dir}: cannot write the output folder there ({e.strerror or e})")


def check_output_folder(out_dir: str | Path) -> None:
    """Refuse an output folder that cannot be written, before any work: a
    staging folder is made and removed in its nearest existing folder (a
    permission check alone misses file systems such as ``/proc``)."""
    out = Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise InputError(f"{out_dir}: exists and is not a folder")
    here = out if out.exists() else out.parent
    while not here.exists():
        here = here.parent
    try:
        Path(tempfile.mkdtemp(prefix=".arcshade-check.", dir=here)).rmdir()
    except OSError as e:
        raise _unwritable(out_dir, e) from None


@contextmanager
def staged_output(out_dir: str | Path):
    """Yield a staging folder; on success move its files into ``out_dir``."""
    out = Path(out_dir)
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    except OSError as e:
        raise _unwritable(out_dir, e) from None
    try:
        yield stage
        out.mkdir(parents=True, exist_ok=True)
        for f in sorted(stage.iterdir()):
            os.replace(f, out / f.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def write_json(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n", encoding="utf-8")


def write_npz(path: Path, **arrays) -> None:
    # uncompressed: float fields barely compress and zlib would dominate
    # the run; np.savez adds ".npz" to names without it, so pass a file
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def write_image(path: Path, image: np.ndarray) -> None:
    """An 8-bit grey ``(H, W)`` or colour ``(H, W, 3)`` image as PNG."""
    from PIL import Image

    img = np.clip(np.asarray(image), 0, 255).astype(np.uint8)
    Image.fromarray(img).save(path, format="png", compress_level=1)


def write_heatmap(path: Path, field: np.ndarray, title: str, label: str) -> None:
    """A heat map of ``(H, W)`` values (NaN = not covered) with a colour bar
    (:func:`~arcshade.sim.figures.heatmap_figure`)."""
    write_image(path, heatmap_figure(field, title, label))


def write_compare(path: Path, shaded: np.ndarray, reference: np.ndarray, covered: np.ndarray,
                  title: str) -> None:
    """Side by side: the pipeline's image, the reference's, and their
    difference in 8-bit LSBs (:func:`~arcshade.sim.figures.compare_figure`)."""
    write_image(path, compare_figure(shaded, reference, covered, title))
