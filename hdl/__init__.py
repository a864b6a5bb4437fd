"""Amaranth components of the arcshade pipeline.

The RTL is built against the golden model in :mod:`arcshade.model`: the same
configuration object, the same fixed-point formats (:mod:`arcshade.model.fixed`)
and the same raster order (:mod:`arcshade.model.raster`).
"""
