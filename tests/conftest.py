"""Shared test fixtures: small scenes and frames."""

from __future__ import annotations

import numpy as np
import pytest
from arcshade.model.config import PipelineConfig
from arcshade.model.geometry import Frame
from arcshade.model.scene_file import default_scene
from arcshade.model.scenes import ScreenTriangles
from hypothesis import settings

# property tests take their case count from the profile: "ci" in the README's
# test command (derandomized: the same cases every run), "nightly" for the
# long, random search (--hypothesis-profile=nightly)
settings.register_profile("ci", max_examples=1500, deadline=None, database=None, derandomize=True)
settings.register_profile("nightly", max_examples=30000, deadline=None, database=None)
settings.load_profile("ci")


def frame_of(scene: ScreenTriangles, subpixel_bits: int = 4) -> Frame:
    return Frame.build(scene.quantised_verts(subpixel_bits), scene.normals, scene.width,
                       scene.height, subpixel_bits)


def random_cone_normals(rng, count, half_angle_deg):
    """(count, 3, 3) unit normals, each triangle's three within a cone of the
    given half angle around a random axis (so pairwise angles are at most
    twice it)."""
    axis = rng.normal(size=(count, 1, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    # a random direction in the cone: rotate the axis by an angle <= half_angle
    ang = np.radians(half_angle_deg) * np.sqrt(rng.uniform(size=(count, 3, 1)))
    perp = rng.normal(size=(count, 3, 3))
    perp -= np.sum(perp * axis, -1, keepdims=True) * axis
    perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
    n = axis * np.cos(ang) + perp * np.sin(ang)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def random_triangles(rng, count, width, height, min_size=2.0, max_size=120.0,
                     half_angle_deg=20.0) -> ScreenTriangles:
    centre = rng.uniform([0, 0], [width, height], size=(count, 1, 2))
    size = np.exp(rng.uniform(np.log(min_size), np.log(max_size), size=(count, 1, 1)))
    verts = centre + size * rng.uniform(-1, 1, size=(count, 3, 2))
    return ScreenTriangles(width, height, verts, random_cone_normals(rng, count, half_angle_deg))


@pytest.fixture(scope="session")
def default_frame() -> Frame:
    return frame_of(default_scene())


@pytest.fixture(scope="session")
def cfg() -> PipelineConfig:
    return PipelineConfig()
