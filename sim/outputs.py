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


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_image(path: Path, image: np.ndarray) -> None:
    """An 8-bit grey ``(H, W)`` or colour ``(H, W, 3)`` image as PNG."""
    from PIL import Image

    img = np.clip(np.asarray(image), 0, 255).astype(np.uint8)
    Image.fromarray(img).save(path, format="png", compress_level=1)


def write_heatmap(path: Path, field: np.ndarray, title: str, label: str) -> None:
    """A heat map of ``(H, W)`` values (NaN = not covered) with a colour bar."""
    plt = _plt()
    h, w = field.shape
    # a figure shows about 500 pixels across: pool larger fields by their
    # maximum first, so that no worst pixel is lost to resampling
    f = max(1, -(-max(h, w) // 512))
    if f > 1:
        ph, pw = -(-h // f) * f, -(-w // f) * f
        padded = np.full((ph, pw), np.nan)
        padded[:h, :w] = field
        blocks = padded.reshape(ph // f, f, pw // f, f)
        covered = np.isfinite(blocks).any(axis=(1, 3))
        pooled = np.max(np.where(np.isfinite(blocks), blocks, -np.inf), axis=(1, 3))
        field = np.where(covered, pooled, np.nan)
    fig, ax = plt.subplots(figsize=(6.4, 6.4 * h / w + 0.6), dpi=100)
    masked = np.ma.masked_invalid(field)
    extent = (0, w, h, 0)
    im = ax.imshow(masked, cmap="inferno", interpolation="nearest", extent=extent)
    ax.set_facecolor("#203040")
    ax.set_title(title + (f" (max over {f}x{f} blocks)" if f > 1 else ""), fontsize=10)
    ax.set_xlabel("x (pixels)")
    ax.set_ylabel("y (pixels)")
    fig.colorbar(im, ax=ax, label=label, shrink=0.85)
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)


def write_compare(path: Path, shaded: np.ndarray, reference: np.ndarray, covered: np.ndarray,
                  title: str) -> None:
    """Side by side: the pipeline's image, the reference's, and their
    difference in 8-bit LSBs (``(H, W)`` or ``(H, W, 3)`` images, ``(H, W)``
    bool ``covered``)."""
    plt = _plt()
    diff = np.abs(shaded.astype(np.float64) - reference.astype(np.float64))
    if diff.ndim == 3:
        diff = diff.max(axis=2)
    diff = np.where(covered, diff, np.nan)
    h, w = covered.shape
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 4.0 * h / w + 0.9), dpi=100)
    grey = {"cmap": "gray", "vmin": 0, "vmax": 255} if shaded.ndim == 2 else {}
    for ax, img, name in ((axes[0], shaded, "pipeline"), (axes[1], reference, "reference")):
        ax.imshow(np.clip(img, 0, 255).astype(np.uint8), interpolation="nearest", **grey)
        ax.set_title(name, fontsize=10)
        ax.set_axis_off()
    top = max(1.0, float(np.nanmax(diff)) if covered.any() else 1.0)
    im = axes[2].imshow(np.ma.masked_invalid(diff), cmap="inferno", vmin=0, vmax=top,
                        interpolation="nearest")
    axes[2].set_facecolor("#203040")
    axes[2].set_title("|pipeline - reference|", fontsize=10)
    axes[2].set_axis_off()
    fig.colorbar(im, ax=axes[2], label="8-bit LSBs", shrink=0.85)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)
