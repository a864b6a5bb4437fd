"""matplotlib for the plots of the docs and of ``arcshade sweep``: imported
only when a plot is drawn (it takes about a second), with the file backend."""

from __future__ import annotations

__all__ = ["pyplot"]


def pyplot():
    """``matplotlib.pyplot`` with the Agg (file) backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
