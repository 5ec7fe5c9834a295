"""Batch catalogue files: products × colourways × illuminants × views → validated render jobs.

The format is described in ``catalogues/README.md``.  :func:`load_catalogue` reads a TOML file,
loads every product's scene (a scene file, or a glTF file set on a generated studio stage),
checks every name against what the scenes define, and expands the catalogue into
:class:`Job`\\ s in a stable order (product, colourway, view, illuminant).  Errors are one line
naming the file, the line and the field, as scene files' are (the helpers of
:mod:`showroom.io.scene_toml`); an error inside a product's scene file names that file.

Every job carries a content hash (:attr:`Job.digest`) of everything its pixels depend on: the
scene as this job renders it (its objects and their meshes, the materials they use with their dye
spectra, the lights with the illuminant's spectrum, the camera of the view, the render settings
and seed) with the bytes of every file those reference (mesh files, glTF files and their
buffers, texture images), the output settings, the cross-validation method and the renderer's
version.  The scene file's bytes are not hashed as such but what they resolve to for the job:
editing one colourway of a scene file changes the hash of that colourway's jobs only.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass, fields, is_dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..colour.cie import OBSERVER_2
from ..errors import InputError, validate_choice
from ..io.digest import file_sha256, gltf_files
from ..io.scene_toml import load_scene
from ..io.spectrum_syntax import illuminant_spectrum, reflectance_spectrum, scene_under
from ..io.toml_fields import (
    FieldContext,
    SceneError,
    check_keys,
    field_int,
    field_number,
    field_str,
    field_vec,
)
from ..model.lights import Render
from ..pipeline.studio import studio_scene
from ..render.backends import backend_names
from ..version import __version__

__all__ = ["CROSSVAL_METHODS", "RENDER_VERSION", "DEFAULT_VIEW", "DEFAULT_COLOURWAY",
           "OutputSettings", "View", "Job", "Catalogue", "load_catalogue", "apply_view",
           "renderer_version", "slug"]

# Cross-validation ΔE per output (showroom.app.batch computes them): none, a second render with
# another seed (Monte Carlo noise), or the pyrender preview against the physical render.
CROSSVAL_METHODS = ("none", "noise", "preview")
# Bumped when the engine changes what it writes for a job (files, encodings): part of every hash.
RENDER_VERSION = 3  # 2: glTF materials as glTF means them (metallic-roughness BRDF, sheen layer);
# 3: the preview cross-validation of a studio product over the product's pixels
DEFAULT_VIEW = "default"  # the scene's own camera
DEFAULT_COLOURWAY = "default"  # the scene (or glTF file) as it stands
_RENDER_KEYS = ("width", "height", "spp", "seed", "max_depth", "variant", "backend")
_VIEW_KEYS = ("position", "target", "up", "fov", "fov_axis", "azimuth", "elevation", "distance")
_PRODUCT_KEYS = ("name", "scene", "gltf", "colourways", "illuminants", "views", "render")
_COLOURWAY_KEYS = ("name", "base", "materials", "dyes", "variants")


@dataclass(frozen=True)
class OutputSettings:
    """How a render is written: the PNG's ``exposure`` (XYZ multiplied before encoding), ``adapt``
    (CAT02 from the illuminant's white to D65 for the PNG), ``thumbnail`` (longest side in pixels
    of the contact sheet's thumbnails; larger renders get a ``.thumb.png``)."""
    exposure: float = 1.0
    adapt: bool = False
    thumbnail: int = 160


@dataclass(frozen=True)
class View:
    """Camera overrides: absolute ``position``, ``target``, ``up``, ``fov``, ``fov_axis`` (None:
    the scene's), then relative moves about the target: ``azimuth`` (degrees, right-handed about
    the camera's up axis: from +Z towards +X for +Y up), ``elevation`` (degrees towards up) and
    ``distance`` (a factor on the camera-to-target distance)."""
    name: str
    position: tuple | None = None
    target: tuple | None = None
    up: tuple | None = None
    fov: float | None = None
    fov_axis: str | None = None
    azimuth: float = 0.0
    elevation: float = 0.0
    distance: float = 1.0


@dataclass(frozen=True)
class Job:
    """One render: product × colourway × view × illuminant.

    ``scene`` is the scene as rendered (colourway, illuminant, view and render settings applied);
    ``stem`` the output path relative to the output folder without suffix; ``digest`` the
    content hash (module docstring); ``inputs`` the hashes it was made from, for the manifest;
    ``white_xy`` the illuminant's chromaticity (CIE 1931 2°); ``dyes`` the colourway's dyes as
    ``(material, dye text)`` pairs (the contact sheet's what-if, docs/whatif.md).
    """
    id: str
    product: str
    colourway: str
    view: str
    illuminant: str
    stem: str
    scene: object
    backend: str
    output: OutputSettings
    crossval: str
    digest: str
    inputs: Mapping[str, object]
    gltf_variants: Mapping[str, str]
    white_xy: tuple[float, float]
    dyes: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Catalogue:
    """A loaded catalogue: ``jobs`` in order; ``illuminants`` the contact sheet's columns."""
    name: str
    description: str
    path: Path
    jobs: tuple[Job, ...]
    products: tuple[str, ...]
    illuminants: tuple[str, ...]
    crossval: str

    def job(self, job_id: str) -> Job:
        for j in self.jobs:
            if j.id == job_id:
                return j
        raise KeyError(job_id)


# --- small helpers -------------------------------------------------------------------------------


def slug(name: str) -> str:
    """A file-name-safe form of a name: letters, digits, ``.``, ``_`` and ``-`` kept, runs of
    anything else turned into ``-``."""
    s = re.sub(r"[^A-Za-z0-9._-]+", "-", str(name)).strip("-.")
    return s or "x"


@functools.lru_cache(maxsize=8)
def renderer_version(backend: str) -> str:
    """``showroom X; mitsuba Y; batch N``: what a change of re-renders everything."""
    from importlib import metadata


    dist = {"mitsuba": "mitsuba", "pyrender": "pyrender"}.get(backend, backend)
    try:
        ver = metadata.version(dist)
    except metadata.PackageNotFoundError:
        ver = "unknown"
    return f"showroom {__version__}; {backend} {ver}; batch {RENDER_VERSION}"


def _sha(obj) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


class _Canon:
    """Canonical, JSON-able form of the scene model for hashing; file paths become their bytes'
    hash (recorded in :attr:`files`, relative to ``base``), arrays their bytes' hash."""
    def __init__(self, base: Path):
        self.base = base
        self.files: dict[str, str] = {}

    def file(self, p: Path) -> dict:
        digest = file_sha256(p)
        self.files[os.path.relpath(p, self.base)] = digest
        extra = [self.file(q) for q in gltf_files(p)[1:]]  # a .gltf's buffers and images
        return {"file": digest, **({"refs": extra} if extra else {})}

    def __call__(self, v):
        if isinstance(v, Path):
            return self.file(v) if v.is_file() else {"path": v.name}
        if isinstance(v, np.ndarray):
            a = np.ascontiguousarray(v)
            return {"array": hashlib.sha256(a.tobytes()).hexdigest(), "dtype": a.dtype.str,
                    "shape": list(a.shape)}
        if is_dataclass(v) and not isinstance(v, type):
            return {"type": type(v).__name__,
                    **{f.name: self(getattr(v, f.name)) for f in fields(v)}}
        if isinstance(v, Mapping):
            return {str(k): self(x) for k, x in sorted(v.items(), key=lambda kv: str(kv[0]))}
        if isinstance(v, (list, tuple)):
            return [self(x) for x in v]
        if isinstance(v, float):
            return repr(v)  # exact
        if isinstance(v, (np.integer, np.floating)):
            return self(v.item())
        return v


def _hashes(scene, base: Path, job_settings: dict) -> tuple[str, dict]:
    """The job's digest and its component hashes (module docstring)."""
    canon = _Canon(base)
    used = sorted({o.material for o in scene.objects})
    parts = {
        "geometry": canon([(o.name, o.mesh, o.transform) for o in scene.objects]),
        "materials": {"assignment": canon({o.name: o.material for o in scene.objects}),
                      "used": canon({k: scene.materials[k] for k in used})},
        "lights": canon([{f.name: getattr(light, f.name) for f in fields(light)
                          if f.name != "spectrum"} for light in scene.lights]),
        "illuminant": canon([light.spectrum for light in scene.lights]),
        "camera": canon(scene.camera),
        "render": canon(scene.render),
        "settings": job_settings,
    }
    inputs: dict[str, Any] = {k: _sha(v) for k, v in parts.items()}
    inputs["files"] = dict(sorted(canon.files.items()))
    return _sha(inputs), inputs


def _white_xy(spectrum) -> tuple[float, float]:
    """Chromaticity of a light's spectrum, CIE 1931 2°: X, Y, Z as sums over the 1 nm
    colour-matching functions (CIE 15:2004 §7.1), the spectrum interpolated linearly."""
    import colour


    cmfs = colour.MSDS_CMFS[OBSERVER_2]
    xyz = spectrum(cmfs.wavelengths) @ cmfs.values
    return float(xyz[0] / xyz.sum()), float(xyz[1] / xyz.sum())


# --- views ---------------------------------------------------------------------------------------


def _rotate(v: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    """Rodrigues' rotation of ``v`` about the unit ``axis`` by ``degrees`` (right-handed)."""
    t = math.radians(degrees)
    return (v * math.cos(t) + np.cross(axis, v) * math.sin(t)
            + axis * float(axis @ v) * (1 - math.cos(t)))


def apply_view(scene: Any, view: View) -> Any:
    """``scene`` seen through ``view`` (absolute overrides first, then azimuth, elevation,
    distance about the target)."""
    if view.name == DEFAULT_VIEW and view == View(DEFAULT_VIEW):
        return scene
    cam = scene.camera
    position = np.asarray(view.position if view.position is not None else cam.position, float)
    target = np.asarray(view.target if view.target is not None else cam.target, float)
    up = np.asarray(view.up if view.up is not None else cam.up, float)
    offset = position - target
    if view.azimuth:
        offset = _rotate(offset, up / np.linalg.norm(up), view.azimuth)
    if view.elevation:
        side = np.cross(offset, up)
        n = np.linalg.norm(side)
        if n < 1e-12:
            raise InputError(f"view {view.name!r}: the camera looks along its up axis; an "
                             "elevation has no direction")
        offset = _rotate(offset, side / n, view.elevation)
    offset = offset * view.distance
    settings: dict[str, Any] = {"position": tuple(target + offset), "target": tuple(target),
                                "up": tuple(up)}
    if view.fov is not None:
        settings["fov"] = view.fov
    if view.fov_axis is not None:
        settings["fov_axis"] = view.fov_axis
    return scene.with_camera(**settings)


def _view(ctx, name: str, table) -> View:
    where = ("views", name)
    check_keys(ctx, table, where, _VIEW_KEYS)
    kw = {k: field_vec(ctx, table[k], where + (k,)) for k in ("position", "target", "up")
          if k in table}
    for key in ("fov", "azimuth", "elevation"):
        if key in table:
            kw[key] = field_number(ctx, table[key], where + (key,))
    if "distance" in table:
        kw["distance"] = field_number(ctx, table["distance"], where + ("distance",))
        if not kw["distance"] > 0:
            raise ctx.error(where + ("distance",), "must be above 0 (a factor on the distance)")
    if "fov_axis" in table:
        kw["fov_axis"] = field_str(ctx, table["fov_axis"], where + ("fov_axis",))
        if kw["fov_axis"] not in ("x", "y"):
            raise ctx.error(where + ("fov_axis",), "choose x or y")
    return View(name, **kw)


# --- the file ------------------------------------------------------------------------------------


def _read(path: Path) -> tuple[str, dict]:
    if not path.is_file():
        raise SceneError("no such catalogue file", path)
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError("not UTF-8 text (a TOML catalogue is)", path,
                         raw[: exc.start].count(b"\n") + 1) from None
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)$", msg)
        if m:
            raise SceneError(f"malformed TOML: {msg[: m.start()].rstrip()} (column "
                             f"{m.group(2)})", path, int(m.group(1))) from None
        raise SceneError(f"malformed TOML: {msg}", path) from None


def _names(ctx, value, where, what: str) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ctx.error(where, f"expected a list of {what} names")
    out = [field_str(ctx, v, where) for v in value]
    dup = sorted({v for v in out if out.count(v) > 1})
    if dup:
        raise ctx.error(where, f"{what} {dup[0]!r} is listed twice")
    return out


def _render_settings(ctx, table, where) -> dict:
    check_keys(ctx, table, where, _RENDER_KEYS)
    out = {}
    for key in _RENDER_KEYS:
        if key in table:
            if key in ("variant", "backend"):
                out[key] = field_str(ctx, table[key], where + (key,))
            else:
                out[key] = field_int(ctx, table[key], where + (key,))
    if "backend" in out:
        try:
            out["backend"] = validate_choice(out["backend"], backend_names(), "render back-end")
        except InputError as exc:
            raise ctx.error(where + ("backend",), str(exc)) from None
    return out


def _colourway(ctx, scene, value, where, variants: tuple, base_dir: Path):
    """→ (name, scene with it applied, canonical definition, glTF variants)."""
    if isinstance(value, str):
        choices = [DEFAULT_COLOURWAY, *scene.colourways, *variants]
        if value == DEFAULT_COLOURWAY:
            value = {"name": value}
        elif value in scene.colourways:
            value = {"name": value, "base": value}
        elif value in variants:
            value = {"name": value, "variants": {g: value for g in scene.groups()}}
        else:
            what = "the glTF file's variants" if variants else "the scene's colourways"
            raise ctx.error(where, f"unknown colourway {value!r}; {what}: {', '.join(choices)}")
    check_keys(ctx, value, where, _COLOURWAY_KEYS, ("name",))
    name = field_str(ctx, value["name"], where + ("name",))
    definition: dict[str, Any] = {"base": None, "variants": {}, "materials": {}, "dyes": {}}
    with ctx.at(where):
        if "base" in value:
            base = field_str(ctx, value["base"], where + ("base",))
            if base != DEFAULT_COLOURWAY:
                if base not in scene.colourways:
                    raise ctx.error(where + ("base",), f"unknown colourway {base!r}; the "
                                    f"scene's: {', '.join(scene.colourways) or '(none)'}")
                scene = scene.with_colourway(base)
                cw = scene.colourways[base]
                definition.update(base=base, variants=dict(cw.variants),
                                  materials=dict(cw.materials))
        for key in ("variants", "materials", "dyes"):
            table = value.get(key, {})
            if not isinstance(table, dict):
                raise ctx.error(where + (key,), "expected a table")
            for k, v in table.items():
                w = where + (key, k)
                v = field_str(ctx, v, w)
                with ctx.at(w):
                    if key == "variants":
                        scene = scene.with_gltf_variant(k, None if v == DEFAULT_COLOURWAY else v)
                    elif key == "materials":
                        scene = scene.with_material(k, v)
                    else:
                        spectrum = reflectance_spectrum(v, base_dir)
                        scene = scene.with_dye(k, spectrum)
                        v = {"dye": v, "values": _Canon(base_dir)(spectrum)}
                definition[key][k] = v
    gltf = {o.group: o.variant for o in scene.objects if o.group and o.variant}
    return name, scene, definition, gltf


def _output_settings(ctx: FieldContext, out_t) -> OutputSettings:
    """The ``[output]`` table: exposure, chromatic adaptation and thumbnail size, checked."""
    check_keys(ctx, out_t, ("output",), ("exposure", "adapt", "thumbnail"))
    output = OutputSettings(
        exposure=field_number(ctx, out_t.get("exposure", 1.0), ("output", "exposure"), 0.0),
        adapt=out_t.get("adapt", False), thumbnail=field_int(ctx, out_t.get("thumbnail", 160),
                                                        ("output", "thumbnail")))
    if not isinstance(output.adapt, bool):
        raise ctx.error(("output", "adapt"), "expected true or false")
    if output.exposure <= 0 or not 16 <= output.thumbnail <= 4096:
        raise ctx.error(("output",), "exposure must be above 0 and thumbnail 16-4096 pixels")
    return output


def _views(ctx: FieldContext, views_t) -> dict[str, View]:
    """The ``[views.NAME]`` tables, after the scene's own camera (:data:`DEFAULT_VIEW`)."""
    if not isinstance(views_t, dict):
        raise ctx.error(("views",), "expected [views.NAME] tables")
    views = {DEFAULT_VIEW: View(DEFAULT_VIEW)}
    for name, t in views_t.items():
        if name == DEFAULT_VIEW:
            raise ctx.error(("views", name), f"{DEFAULT_VIEW!r} is the scene's own camera; "
                            "name this view otherwise")
        views[name] = _view(ctx, name, t)
    return views


def _product_scene(ctx: FieldContext, p: dict, where: tuple, render_all: dict, assets: Path):
    """``(source file, scene with its render settings, glTF variants, back-end)`` of one
    ``[[products]]`` table: a scene file, or a glTF file staged in the studio framed for the
    size it is rendered at."""
    variants: tuple = ()
    if "scene" in p:
        source = ctx.file(where + ("scene",), p["scene"], "scene file")
        with ctx.at(where + ("scene",)):
            scene = load_scene(source)
    settings = {**render_all, **_render_settings(ctx, p.get("render", {}),
                                                 where + ("render",))}
    if "scene" not in p:
        source = ctx.file(where + ("gltf",), p["gltf"], "glTF file")
        default = Render()
        aspect = (settings.get("width", default.width)
                  / settings.get("height", default.height))
        with ctx.at(where + ("gltf",)):  # framed for the size it is rendered at
            scene, variants = studio_scene(source, p["name"], assets, aspect=aspect)
    backend = settings.pop("backend", "mitsuba")
    with ctx.at(where + ("render",)):
        scene = scene.with_render(**settings)
    return source, scene, variants, backend


@dataclass(frozen=True)
class _Wide:
    """What every job of a catalogue shares: the catalogue's folder ``base``, the output
    settings, the cross-validation method, the views and the illuminants' spectra and whites."""
    base: Path
    output: OutputSettings
    crossval: str
    views: dict
    spectra: dict
    whites: dict


@dataclass(frozen=True)
class _ProductPlan:
    """One ``[[products]]`` table resolved: its scene and what it is rendered in."""
    name: str
    where: tuple
    source: Path
    scene: object
    variants: tuple
    backend: str
    views: list
    illuminants: list
    colourways: list


def _product_jobs(ctx: FieldContext, plan: _ProductPlan, wide: _Wide,
                  stems: dict[str, str]) -> list[Job]:
    """The jobs of one product: each colourway × view × illuminant (``stems``: the file stems
    given so far, to refuse two jobs writing the same files)."""
    pname, where, source, scene, variants = (plan.name, plan.where, plan.source, plan.scene,
                                             plan.variants)
    backend, vnames, ills, cws = plan.backend, plan.views, plan.illuminants, plan.colourways
    base, output, crossval, views = wide.base, wide.output, wide.crossval, wide.views
    spectra, whites = wide.spectra, wide.whites
    jobs: list[Job] = []
    seen_cw: set[str] = set()
    for k, cw_value in enumerate(cws):
        cw_where = where + ("colourways",)
        cw_name, cw_scene, definition, gltf = _colourway(ctx, scene, cw_value, cw_where,
                                                         variants, base)
        if cw_name in seen_cw:
            raise ctx.error(cw_where, f"colourway {cw_name!r} is listed twice")
        seen_cw.add(cw_name)
        for vname in vnames:
            with ctx.at(("views", vname)):
                v_scene = apply_view(cw_scene, views[vname])
            for ill in ills:
                j_scene = scene_under(v_scene, spectra[ill])
                job_settings = {"backend": backend, "renderer": renderer_version(backend),
                                "output": _Canon(base)(output), "crossval": crossval}
                digest, inputs = _hashes(j_scene, base, job_settings)
                inputs["colourway"] = _sha(definition)  # for the manifest: not in digest
                inputs["source"] = {"path": os.path.relpath(source, base),
                                    "sha256": file_sha256(source)}
                stem = "/".join(["renders", slug(pname), slug(cw_name), slug(vname),
                                 slug(ill)])
                jid = f"{pname}/{cw_name}/{vname}/{ill}"
                if stem in stems:
                    raise ctx.error(where, f"{jid!r} and {stems[stem]!r} would write the "
                                    f"same files ({stem}); rename one")
                stems[stem] = jid
                jobs.append(Job(jid, pname, cw_name, vname, ill, stem, j_scene, backend,
                                output, crossval, digest, inputs, gltf, whites[ill],
                                tuple((k, d["dye"]) for k, d in definition["dyes"].items())))
    return jobs


def load_catalogue(path: str | Path) -> Catalogue:
    """Read, validate and expand a catalogue file (format: ``catalogues/README.md``).

    Raises :class:`~showroom.io.toml_fields.SceneError` (an :class:`InputError`) naming the file,
    line and field.
    """
    path = Path(os.path.abspath(path))
    text, data = _read(path)
    ctx = FieldContext(path, text)
    base = path.parent
    check_keys(ctx, data, (), ("catalogue", "render", "output", "views", "products"), ("products",))
    info = data.get("catalogue", {})
    check_keys(ctx, info, ("catalogue",), ("name", "description", "illuminants", "views", "crossval",
                                      "assets"))
    crossval = field_str(ctx, info.get("crossval", "none"), ("catalogue", "crossval"))
    if crossval not in CROSSVAL_METHODS:
        raise ctx.error(("catalogue", "crossval"), f"unknown method {crossval!r}; choose one "
                        f"of: {', '.join(CROSSVAL_METHODS)}")
    assets = Path(os.path.abspath(base / field_str(ctx, info.get("assets", "assets/generated"),
                                              ("catalogue", "assets"))))
    render_all = _render_settings(ctx, data.get("render", {}), ("render",))
    output = _output_settings(ctx, data.get("output", {}))
    views = _views(ctx, data.get("views", {}))
    default_views = _names(ctx, info.get("views", [DEFAULT_VIEW]), ("catalogue", "views"),
                           "view")
    spectra: dict[str, object] = {}
    whites: dict[str, tuple[float, float]] = {}

    def illuminants(value, where) -> list[str]:
        names = _names(ctx, value, where, "illuminant")
        for n in names:
            if n not in spectra:
                with ctx.at(where):
                    spectra[n] = illuminant_spectrum(n, base)
                    whites[n] = _white_xy(spectra[n])
        return names

    default_ills = (illuminants(info["illuminants"], ("catalogue", "illuminants"))
                    if "illuminants" in info else None)
    products = data["products"]
    if not isinstance(products, list) or not products:
        raise ctx.error(("products",), "expected at least one [[products]] table")
    jobs: list[Job] = []
    stems: dict[str, str] = {}
    names: list[str] = []
    columns: list[str] = []
    for i, p in enumerate(products):
        where = ("products", i)
        check_keys(ctx, p, where, _PRODUCT_KEYS, ("name",))
        pname = field_str(ctx, p["name"], where + ("name",))
        if pname in names:
            raise ctx.error(where + ("name",), f"product {pname!r} is listed twice")
        names.append(pname)
        if ("scene" in p) == ("gltf" in p):
            raise ctx.error(where, "give scene (a scene file) or gltf (a glTF/GLB file), "
                            "one of them")
        source, scene, variants, backend = _product_scene(ctx, p, where, render_all, assets)
        default_cws = list(scene.colourways) or (list(variants) or [DEFAULT_COLOURWAY])
        cws = p.get("colourways", default_cws)
        if not isinstance(cws, list) or not cws:
            raise ctx.error(where + ("colourways",), "expected a list of colourways (names or "
                            "{ name = ..., dyes = { material = dye } } tables)")
        ills = (illuminants(p["illuminants"], where + ("illuminants",))
                if "illuminants" in p else default_ills)
        if ills is None:
            raise ctx.error(where, "no illuminants: give [catalogue] illuminants or the "
                            "product's own")
        vnames = _names(ctx, p.get("views", default_views), where + ("views",), "view")
        for v in vnames:
            if v not in views:
                raise ctx.error(where + ("views",), f"unknown view {v!r}; defined: "
                                f"{', '.join(views)}")
        columns.extend(n for n in ills if n not in columns)
        wide = _Wide(base, output, crossval, views, spectra, whites)
        plan = _ProductPlan(pname, where, source, scene, variants, backend, vnames, ills, cws)
        jobs += _product_jobs(ctx, plan, wide, stems)
    return Catalogue(name=str(info.get("name", path.stem)),
                     description=str(info.get("description", "")), path=path, jobs=tuple(jobs),
                     products=tuple(names), illuminants=tuple(columns), crossval=crossval)
