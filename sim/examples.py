"""The example scenes (``scenes/*.toml``), installed with the package, and
how a command line names them."""

from __future__ import annotations

from pathlib import Path

from arcshade.model.errors import InputError

__all__ = ["EXAMPLES", "example_names", "scene_path"]

#: ``scenes/`` of a checkout, or ``arcshade/scenes/`` of an installed package
EXAMPLES = Path(__file__).resolve().parents[1] / "scenes"


def example_names() -> list[str]:
    return sorted(p.stem for p in EXAMPLES.glob("*.toml"))


def scene_path(scene, option: str = "scene") -> Path:
    """A scene file, or an example's name (``vase``): ``scenes/NAME.toml``
    in the working folder, else the installed example. A path with folders
    in it is a file's, never an example's name."""
    p = Path(scene)
    if p.suffix != ".toml" and not p.is_file() and p.parent == Path("."):
        p = next((d / f"{p.name}.toml" for d in (Path("scenes"), EXAMPLES)
                  if (d / f"{p.name}.toml").is_file()), p)
    if not p.is_file():
        raise InputError(f"{option}: {scene}: no such scene file or example scene "
                         f"(examples: {', '.join(example_names())})")
    return p.resolve()
