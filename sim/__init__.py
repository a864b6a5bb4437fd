"""Simulator drivers, co-simulation, reports and the ``arcshade`` command."""
