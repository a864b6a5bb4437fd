"""The numpy golden model of the arcshade pipeline, its float64 algorithm and
references, the raster, the cycle model and the error budget."""
