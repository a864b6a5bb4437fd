"""Built artefacts (Verilog, simulator builds, synthesis results), cached by
what they are built from.

A key is the hash of the pipeline configuration (the fields the RTL is
elaborated from: :meth:`PipelineConfig.rtl_dict`), the screen size, the
artefact's own inputs and the source of the RTL generator itself, so that
editing the RTL, the model's formats or a harness invalidates exactly the
builds it affects. The cache lives in ``$ARCSHADE_CACHE`` (default
``~/.cache/arcshade``); deleting it is always safe.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from arcshade.model.config import PipelineConfig

from arcshade import __version__

__all__ = ["cache_root", "config_key", "cached_dir", "cached_verilog"]


def cache_root() -> Path:
    return Path(os.environ.get("ARCSHADE_CACHE") or Path.home() / ".cache" / "arcshade")


def _source_digest() -> str:
    """Hash of the RTL generator's and the model's source files."""
    import arcshade.hdl
    import arcshade.model

    h = hashlib.sha256()
    for pkg in (arcshade.hdl, arcshade.model):
        root = Path(pkg.__file__).parent
        for f in sorted(root.glob("*.py")) + sorted(root.glob("*.toml")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def config_key(cfg: PipelineConfig | None, width: int | None, height: int | None,
               **extra) -> str:
    """A 16-hex-digit key for an artefact built from ``cfg``'s RTL at
    ``width x height`` and from ``extra`` (JSON-serialisable inputs; an
    artefact that depends on the front end too passes ``cfg.to_dict()``)."""
    blob = json.dumps({
        "arcshade": __version__,
        "source": _source_digest(),
        "config": cfg.rtl_dict() if cfg is not None else None,
        "width": width,
        "height": height,
        "extra": extra,
    }, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


@contextmanager
def _locked(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def cached_dir(kind: str, key: str, build: Callable[[Path], None]) -> Path:
    """The folder ``cache_root()/kind/key``, built by ``build(folder)`` the
    first time. Concurrent callers wait for one build; a failed build
    leaves nothing behind, and the next build of the key removes what a
    killed one left."""
    final = cache_root() / kind / key
    if (final / ".done").exists():
        return final
    with _locked(final):
        if (final / ".done").exists():
            return final
        # a build of this key that is not ours, with the lock ours, was killed
        for stale in final.parent.glob(f".{key}.*"):
            shutil.rmtree(stale, ignore_errors=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=final.parent))
        try:
            build(tmp)
            (tmp / ".done").write_text("")
            if final.exists():
                shutil.rmtree(final)
            tmp.rename(final)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    return final


def cached_verilog(cfg: PipelineConfig, width: int, height: int, progress=None) -> Path:
    """The pipeline's Verilog (:func:`arcshade.sim.verilog.generate`), cached."""
    from .verilog import TOP, generate

    def build(d: Path):
        if progress is not None:
            progress("generating Verilog (about a minute for a wide configuration)")
        (d / f"{TOP}.v").write_text(generate(cfg, width, height), encoding="utf-8")

    return cached_dir("verilog", config_key(cfg, width, height), build) / f"{TOP}.v"
