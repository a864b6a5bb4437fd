"""Scene files (TOML): a mesh, a camera, lights, a material and, optionally,
the pipeline configuration; and the front end that turns a scene into the
pipeline's screen-space triangle stream.

The keys and their defaults are in ``docs/scenes.md``; ``scenes/`` has
examples. Every problem is one :class:`~arcshade.model.errors.InputError`
line, ``FILE: key: problem``.

The front end, :func:`screen_triangles`:

1. applies the mesh transform (scale, rotation, translation, or with
   ``fit`` the rotation and then the placement that fills the camera's view)
   to positions and (rotation only) to normals: normals stay in world space,
   as the lights are;
2. projects to pixels (``orthographic``, ``perspective``; ``screen``: the
   positions already are pixels ``x, y`` and depth ``z``);
3. drops triangles behind the camera (any vertex nearer than the near plane,
   perspective) and, unless ``cull_back_faces = false``, the back faces
   (clockwise on screen, seen from the camera);
4. keeps each vertex's depth, for the depth test that decides which pixels
   are visible (:func:`arcshade.model.visibility.visible`).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import ConfigError, PipelineConfig
from .effects import MAX_LIGHTS, MAX_POWER
from .errors import InputError, read_input, shown, shown_key
from .meshes import BUILTIN, Mesh, builtin
from .scenes import MAX_SCREEN, ScreenTriangles, check_normals

__all__ = ["Camera", "Light", "Material", "Scene", "default_scene", "load_scene",
           "obj_scene", "scene_text", "screen_triangles"]

#: nearest depth a perspective camera draws, in world units
NEAR = 1e-3


@dataclass(frozen=True)
class Camera:
    projection: str = "orthographic"  #: orthographic, perspective or screen
    width: int = 256
    height: int = 256
    position: tuple = (0.0, 0.0, 3.0)
    look_at: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 1.0, 0.0)
    extent: float = 2.2  #: orthographic: world units across the image height
    fov_deg: float = 40.0  #: perspective: vertical field of view
    cull_back_faces: bool = True


@dataclass(frozen=True)
class Light:
    direction: tuple  #: towards the light, world space (normalised on load)
    intensity: float = 1.0


@dataclass(frozen=True)
class Material:
    ambient: float = 0.1
    diffuse: float = 0.9
    specular: float = 0.0
    shininess: float = 16.0


@dataclass(frozen=True)
class Scene:
    name: str
    mesh: Mesh
    camera: Camera
    lights: tuple[Light, ...]
    material: Material
    config: PipelineConfig | None = None  #: the scene's [pipeline], if it has one
    transform: dict = field(default_factory=dict)
    source: str = ""  #: the scene file it was read from ("" for a built-in scene)


# ---------------------------------------------------------------------------
# reading

_TOP = {"name", "mesh", "camera", "lights", "material", "pipeline"}


class _Reader:
    def __init__(self, path: Path):
        self.path = path

    def fail(self, where, problem):
        raise InputError(f"{self.path}: {where}: {problem}")

    def table(self, data, key, known):
        t = data.get(key, {})
        if not isinstance(t, dict):
            self.fail(key, f"expected a table, got {shown(t)}")
        for k in t:
            if k not in known:
                self.fail(f"{key}.{shown_key(k)}",
                          f"unknown key (expected one of {', '.join(sorted(known))})")
        return t

    def number(self, where, v, lo=-math.inf, hi=math.inf, positive=False):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(where, f"expected a number, got {shown(v)}")
        if not math.isfinite(v):
            self.fail(where, f"{v} is not finite")
        if positive and not v > 0:
            self.fail(where, f"{v} must be above 0")
        if not lo <= v <= hi:
            self.fail(where, f"{v} is outside [{lo}, {hi}]")
        return float(v)

    def integer(self, where, v, lo, hi):
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(where, f"expected an integer, got {shown(v)}")
        if not lo <= v <= hi:
            self.fail(where, f"{v} is outside [{lo}, {hi}]")
        return v

    def vector(self, where, v, nonzero=False):
        if not isinstance(v, list) or len(v) != 3:
            self.fail(where, f"expected a list of 3 numbers, got {shown(v)}")
        out = tuple(self.number(f"{where}[{i}]", x) for i, x in enumerate(v))
        if nonzero and not any(out):
            self.fail(where, "must not be zero")
        return out

    def string(self, where, v, choices=None):
        if not isinstance(v, str):
            self.fail(where, f"expected a string, got {shown(v)}")
        if choices is not None and v not in choices:
            self.fail(where, f"{shown(v)} is not one of {', '.join(map(repr, choices))}")
        return v

    def boolean(self, where, v):
        if not isinstance(v, bool):
            self.fail(where, f"expected true or false, got {shown(v)}")
        return v


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file (an OBJ mesh is read relative to it)."""
    from .obj import CREASE_DEG, load_obj

    path = Path(path)
    text = read_input(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML ({e})") from None
    rd = _Reader(path)
    for k in data:
        if k not in _TOP:
            rd.fail(shown_key(k), f"unknown key (expected one of {', '.join(sorted(_TOP))})")
    name = rd.string("name", data.get("name", path.stem))

    m = rd.table(data, "mesh", {"builtin", "obj", "scale", "rotate_deg", "translate", "fit",
                                "crease_deg"})
    if ("builtin" in m) == ("obj" in m):
        rd.fail("mesh", "give exactly one of builtin = NAME or obj = FILE")
    if "builtin" in m:
        mesh = builtin(rd.string("mesh.builtin", m["builtin"], sorted(BUILTIN)))
    else:
        obj = path.parent / rd.string("mesh.obj", m["obj"])
        if not obj.is_file():
            rd.fail("mesh.obj", f"{obj}: cannot read (no such file)")
        mesh = load_obj(obj, rd.number("mesh.crease_deg", m.get("crease_deg", CREASE_DEG),
                                       0.0, 180.0))
    if "crease_deg" in m and "builtin" in m:
        rd.fail("mesh.crease_deg", "applies to an OBJ file's faces without normals; a "
                "built-in mesh has its surface's own")
    transform = {
        "scale": rd.number("mesh.scale", m.get("scale", 1.0), positive=True),
        "rotate_deg": rd.vector("mesh.rotate_deg", m.get("rotate_deg", [0, 0, 0])),
        "translate": rd.vector("mesh.translate", m.get("translate", [0, 0, 0])),
        "fit": rd.boolean("mesh.fit", m.get("fit", False)),
    }
    if transform["fit"] and ("scale" in m or "translate" in m):
        rd.fail("mesh.fit", "fit = true places and sizes the mesh itself: give it without "
                "scale and translate")

    c = rd.table(data, "camera", set(Camera.__dataclass_fields__))
    cam = Camera(
        projection=rd.string("camera.projection", c.get("projection", "orthographic"),
                             ("orthographic", "perspective", "screen")),
        width=rd.integer("camera.width", c.get("width", 256), 1, MAX_SCREEN),
        height=rd.integer("camera.height", c.get("height", 256), 1, MAX_SCREEN),
        position=rd.vector("camera.position", c.get("position", [0, 0, 3])),
        look_at=rd.vector("camera.look_at", c.get("look_at", [0, 0, 0])),
        up=rd.vector("camera.up", c.get("up", [0, 1, 0]), nonzero=True),
        extent=rd.number("camera.extent", c.get("extent", 2.2), positive=True),
        fov_deg=rd.number("camera.fov_deg", c.get("fov_deg", 40.0), 1.0, 170.0),
        cull_back_faces=rd.boolean("camera.cull_back_faces", c.get("cull_back_faces", True)),
    )
    if cam.projection != "screen":
        fwd = np.subtract(cam.look_at, cam.position)
        if np.linalg.norm(fwd) < 1e-12:
            rd.fail("camera.look_at", "equals camera.position")
        if np.linalg.norm(np.cross(fwd, cam.up)) < 1e-9 * np.linalg.norm(fwd):
            rd.fail("camera.up", "is parallel to the view direction")

    lights_in = data.get("lights", [])
    if not isinstance(lights_in, list):
        rd.fail("lights", "expected an array of tables ([[lights]])")
    if len(lights_in) > MAX_LIGHTS:
        rd.fail("lights", f"{len(lights_in)} lights; the shading unit takes at most {MAX_LIGHTS}")
    lights = []
    for i, lt in enumerate(lights_in):
        where = f"lights[{i}]"
        if not isinstance(lt, dict):
            rd.fail(where, f"expected a table, got {shown(lt)}")
        for k in lt:
            if k not in ("direction", "intensity"):
                rd.fail(f"{where}.{shown_key(k)}", "unknown key (expected direction, intensity)")
        if "direction" not in lt:
            rd.fail(f"{where}.direction", "missing")
        d = np.array(rd.vector(f"{where}.direction", lt["direction"], nonzero=True))
        lights.append(Light(tuple(d / np.linalg.norm(d)),
                            rd.number(f"{where}.intensity", lt.get("intensity", 1.0), 0.0, 1e6)))

    mt = rd.table(data, "material", set(Material.__dataclass_fields__))
    mat = Material(**{k: rd.number(f"material.{k}", mt.get(k, getattr(Material, k)), 0.0, 1e3)
                      for k in Material.__dataclass_fields__ if k != "shininess"},
                   # the shading unit raises by repeated squaring: whole powers
                   shininess=float(rd.integer("material.shininess",
                                              mt.get("shininess", int(Material.shininess)),
                                              1, MAX_POWER)))

    config = None
    if "pipeline" in data:
        p = data["pipeline"]
        if not isinstance(p, dict):
            rd.fail("pipeline", f"expected a table, got {shown(p)}")
        try:
            config = PipelineConfig.from_dict(p, f"{path}: pipeline")
        except ConfigError as e:
            raise InputError(str(e)) from None
    return Scene(name, mesh, cam, tuple(lights), mat, config, transform, str(path))


# ---------------------------------------------------------------------------
# the front end


def _rotation(deg) -> np.ndarray:
    """Rotation about x, then y, then z (degrees)."""
    ax, ay, az = np.radians(deg)
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    return rz @ ry @ rx


#: how much of the camera's view a fitted mesh's bounding sphere fills
FIT_SHARE = 0.9


def _fitted(pos, cam: Camera) -> np.ndarray:
    """``(F, 3, 3)`` positions moved and scaled so that their bounding sphere
    (centred on their bounding box, through the farthest vertex) is centred
    on what the camera looks at and fills :data:`FIT_SHARE` of its view."""
    pts = pos.reshape(-1, 3)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    radius = float(np.linalg.norm(pts - centre, axis=1).max(initial=0.0))
    if cam.projection == "screen":  # pixels: the image's centre, at depth 0
        target = np.array([cam.width / 2.0, cam.height / 2.0, 0.0])
        want = FIT_SHARE * min(cam.width, cam.height) / 2.0
    else:
        target = np.asarray(cam.look_at, dtype=np.float64)
        if cam.projection == "orthographic":  # extent world units span the image height
            want = FIT_SHARE * cam.extent * min(1.0, cam.width / cam.height) / 2.0
        else:  # the sphere's angular radius: FIT_SHARE of the half field of view
            half = math.radians(cam.fov_deg) / 2.0 * min(1.0, cam.width / cam.height)
            distance = float(np.linalg.norm(np.subtract(cam.position, cam.look_at)))
            want = distance * math.sin(FIT_SHARE * half)
    scale = want / radius if radius > 0 else 1.0
    return (pos - centre) * scale + target


def screen_triangles(scene: Scene) -> tuple[ScreenTriangles, dict]:
    """The scene's visible triangles in pixels, and what the front end did.

    Returns the stream (with per-vertex ``depth``, linear on screen: larger
    is farther) and a dict of triangle counts: ``mesh``, ``behind_camera``,
    ``back_faces``, ``degenerate`` (culled with no area on screen),
    ``off_screen``, ``kept``.
    """
    cam = scene.camera
    pos, nrm = scene.mesh.triangles()  # (F, 3, 3) each
    t = scene.transform or {}
    rot = _rotation(t.get("rotate_deg", (0, 0, 0)))
    if t.get("fit"):
        pos = _fitted(pos @ rot.T, cam)
    else:
        pos = pos @ rot.T * t.get("scale", 1.0) + np.asarray(t.get("translate", (0, 0, 0)))
    nrm = nrm @ rot.T
    w, h = cam.width, cam.height
    if cam.projection == "screen":
        xy, depth = pos[..., :2], pos[..., 2]
        front_ok = np.ones(len(pos), dtype=bool)
    else:
        eye = np.asarray(cam.position, dtype=np.float64)
        fwd = np.asarray(cam.look_at, dtype=np.float64) - eye
        fwd /= np.linalg.norm(fwd)
        right = np.cross(fwd, cam.up)
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        rel = pos - eye
        xv, yv, zv = rel @ right, rel @ up, rel @ fwd
        if cam.projection == "orthographic":
            s = h / cam.extent
            xy = np.stack([w / 2 + s * xv, h / 2 - s * yv], -1)
            front_ok = np.ones(len(pos), dtype=bool)
        else:
            focal = (h / 2) / math.tan(math.radians(cam.fov_deg) / 2)
            front_ok = (zv > NEAR).all(axis=1)
            z = np.where(zv > NEAR, zv, 1.0)
            xy = np.stack([w / 2 + focal * xv / z, h / 2 - focal * yv / z], -1)
        # the depth test interpolates on screen, where 1 / depth is linear
        depth = zv if cam.projection == "orthographic" else -1.0 / z
    counts = {"mesh": int(len(pos)), "behind_camera": int(np.count_nonzero(~front_ok))}
    # signed area on screen (y down): counter-clockwise seen from the camera
    # is clockwise on screen, a negative area
    e1, e2 = xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]
    area = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    facing = area < 0 if cam.cull_back_faces else np.ones(len(pos), dtype=bool)
    keep = front_ok & facing
    # culling also drops the triangles of no area on screen (edge on, or
    # collinear in the mesh), which face neither way: counted apart
    flat = area == 0
    counts["back_faces"] = int(np.count_nonzero(front_ok & ~facing & ~flat))
    counts["degenerate"] = int(np.count_nonzero(front_ok & ~facing & flat))
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    on_screen = (hi[:, 0] > 0) & (lo[:, 0] < w) & (hi[:, 1] > 0) & (lo[:, 1] < h)
    counts["off_screen"] = int(np.count_nonzero(keep & ~on_screen))
    keep &= on_screen
    # the front end does not clip: a visible triangle reaching beyond the
    # coordinate words' range is refused, naming it
    limit = MAX_SCREEN - 1e-3
    beyond = keep & ~(np.abs(xy) < limit).all(axis=(1, 2))
    if beyond.any():
        raise InputError(f"{scene.source or scene.name}: camera: {scene.mesh.name} "
                         f"{scene.mesh.place(int(np.argmax(beyond)))} projects to pixels beyond "
                         f"(-{MAX_SCREEN}, {MAX_SCREEN}); move the camera back")
    counts["kept"] = int(np.count_nonzero(keep))
    kept = np.flatnonzero(keep)
    normals = check_normals(nrm[keep], scene.mesh.name,
                            lambda i, js: scene.mesh.place(int(kept[i]), js))
    tris = ScreenTriangles(w, h, xy[keep], normals, scene.name,
                           lights=np.array([lt.direction for lt in scene.lights]).reshape(-1, 3),
                           intensities=np.array([lt.intensity for lt in scene.lights]),
                           material=scene.material, depth=depth[keep])
    return tris, counts


#: the light of a scene made for an OBJ file alone (from the upper left, as
#: the default scene's)
OBJ_LIGHT = (-0.4, 0.5, 0.77)


def obj_scene(path: str | Path) -> Scene:
    """The scene ``arcshade run MODEL.obj`` renders: the OBJ fitted to the
    default camera's view (:data:`FIT_SHARE`), one light, the default
    material. :func:`scene_text` writes it as a scene file."""
    from .obj import load_obj

    path = Path(path)
    light = np.asarray(OBJ_LIGHT, dtype=np.float64)
    lights = (Light(tuple(light / np.linalg.norm(light))),)
    return Scene(path.stem, load_obj(path), Camera(), lights, Material(),
                 transform={"rotate_deg": (0.0, 0.0, 0.0), "fit": True}, source=str(path))


def scene_text(scene: Scene, obj: str | Path) -> str:
    """A scene file that reproduces ``scene`` (an OBJ mesh, ``obj``: its path
    as the file should name it)."""
    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    t, cam, mat = scene.transform, scene.camera, scene.material
    # a JSON string is a TOML basic string
    lines = [f"name = {json.dumps(scene.name)}", "", "[mesh]",
             f"obj = {json.dumps(Path(obj).as_posix())}"]
    if t.get("fit"):
        lines += ["fit = true", f"rotate_deg = {vec(t.get('rotate_deg', (0, 0, 0)))}"]
    else:
        lines += [f"scale = {float(t.get('scale', 1.0))!r}",
                  f"rotate_deg = {vec(t.get('rotate_deg', (0, 0, 0)))}",
                  f"translate = {vec(t.get('translate', (0, 0, 0)))}"]
    lines += ["", "[camera]", f'projection = "{cam.projection}"', f"width = {cam.width}",
              f"height = {cam.height}", f"position = {vec(cam.position)}",
              f"look_at = {vec(cam.look_at)}", f"up = {vec(cam.up)}",
              f"extent = {float(cam.extent)!r}", f"fov_deg = {float(cam.fov_deg)!r}",
              f"cull_back_faces = {'true' if cam.cull_back_faces else 'false'}"]
    for lt in scene.lights:
        lines += ["", "[[lights]]", f"direction = {vec(lt.direction)}",
                  f"intensity = {float(lt.intensity)!r}"]
    lines += ["", "[material]"] + [f"{k} = {getattr(mat, k)!r}" if k != "shininess" else
                                   f"shininess = {int(mat.shininess)}"
                                   for k in Material.__dataclass_fields__]
    return "\n".join(lines) + "\n"


def default_scene(size: int = 256) -> ScreenTriangles:
    """The built-in scene: a tessellated unit sphere (24 stacks, 48 slices)
    filling 0.9 of a ``size x size`` image, orthographic, lit from the upper
    left (``scenes/sphere.toml`` is the same scene as a file)."""
    light = np.array([-0.4, 0.5, 0.77])
    scene = Scene(f"sphere{size}", builtin("sphere"),
                  Camera(width=size, height=size, extent=1 / 0.45),
                  (Light(tuple(light / np.linalg.norm(light))),), Material())
    return screen_triangles(scene)[0]
