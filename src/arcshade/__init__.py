"""arcshade: spherical-angular normal interpolation, in fixed point, in hardware.

The distribution installs three packages: :mod:`arcshade.model` (the numpy
golden model, float references and the raster), :mod:`arcshade.hdl` (Amaranth
components) and :mod:`arcshade.sim` (simulator drivers, reports, the CLI).
"""

__version__ = "0.1.0"
