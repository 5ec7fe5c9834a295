"""Scene files, the project's TOML format (``showroom/scenes/README.md``): read into a validated
:class:`~showroom.model.scene.Scene`, and written back.

Every error is one line naming the file, the line and the field, e.g. ``scenes/x.toml:12:
objects[2].material: unknown material 'velvet'; defined: cotton, wool``.  tomllib reports where a
file is malformed; for the fields of a file that parses, :mod:`showroom.io.toml_fields` finds the
line.  Relative paths are relative to the scene file.  Weave textures a material names are
generated (:mod:`showroom.assets.weaves`) into the scene's assets folder; meshes are checked for
texture coordinates through :mod:`showroom.io.meshes`.  :func:`scene_to_toml` writes a file that
:func:`load_scene` reads back to an equal scene.
"""

from __future__ import annotations

import os
import re
import tomllib
from typing import Any
from pathlib import Path

from ..assets.meshes import generator_parameters
from ..assets.weave_patterns import weave_matrix
from ..assets.weave_surface import ALPHA_PNG_SCALE
from ..assets.weaves import generate_assets
from ..colour.spectra import normalise_emitter
from ..errors import InputError
from .bundled import CACHE_FOLDER, user_cache_dir
from ..model.geometry import GeneratedMesh, MeshFile, Object, Transform
from ..model.lights import LIGHT_KINDS, Camera, Light, Render
from ..model.materials import BRDF_MODELS, MATERIAL_KINDS, Material, Sheen, Texture, uv_affine
from ..model.scene import Colourway, Scene
from ..model.spectrum import Spectrum
from .atomic import atomic_path
from .gltf.read import load_gltf
from .gltf.to_model import gltf_import
from .meshes import generated_mesh, spec_has_uv
from .spectrum_syntax import illuminant_spectrum, inline_spectrum, reflectance_spectrum
from .toml_fields import (
    FieldContext,
    SceneError,
    check_keys,
    field_int,
    field_number,
    field_str,
    field_vec,
)

__all__ = ["load_scene", "weave_textures", "scene_to_dict", "scene_to_toml", "dump_scene",
           "DEFAULT_ASSETS", "DEFAULT_ASSET_SIZE"]

# Generated assets go beside the scene file unless the file names a folder ([assets] folder).
DEFAULT_ASSETS = "assets/generated"
DEFAULT_ASSET_SIZE = 512
_MESH_SUFFIXES = {".obj", ".ply", ".stl", ".off", ".glb", ".gltf"}


# --- spectra -------------------------------------------------------------------------------------


def _spectrum_value(ctx, value, where, kind: str) -> Spectrum:
    with ctx.at(where):
        if isinstance(value, dict):
            check_keys(ctx, value, where, ("wavelengths", "values", "name", "source", "estimated"),
                  ("wavelengths", "values"))
            for key in ("wavelengths", "values"):
                if not isinstance(value[key], list):
                    raise ctx.error(where + (key,), "expected a list of numbers")
            spec = inline_spectrum(value["wavelengths"], value["values"],
                                   name=str(value.get("name", "inline")),
                                   source=str(value.get("source", "inline")),
                                   estimated=bool(value.get("estimated", False)))
            return normalise_emitter(spec) if kind == "illuminant" else spec
        text = field_str(ctx, value, where)
        if kind == "illuminant":
            return illuminant_spectrum(text, ctx.base)
        return reflectance_spectrum(text, ctx.base)


# --- materials -----------------------------------------------------------------------------------

_TEXTURE_KEYS = ("path", "encoding", "factor", "uv_scale", "uv_offset", "uv_rotation",
                 "uv_transform", "texcoord")
# The textures a material may name, besides the weave's and the sheen's.
_TEXTURE_ROLES = ("base_colour", "alpha", "normal", "metallic_roughness", "occlusion")
_MATERIAL_KEYS = ("kind", "dye", *_TEXTURE_ROLES, "weave", "sheen", "ior", "roughness",
                  "metallic", "two_sided", "brdf", "uv_scale", "uv_offset", "uv_rotation")
_ROLE_ENCODING = {"base_colour": "srgb", "alpha": "linear", "normal": "linear",
                  "metallic_roughness": "linear", "occlusion": "linear", "sheen": "linear",
                  "sheen_roughness": "linear"}


def _uv(ctx, table, where, default):
    if "uv_transform" in table:
        if any(k in table for k in ("uv_scale", "uv_offset", "uv_rotation")):
            raise ctx.error(where + ("uv_transform",),
                            "give uv_transform or uv_scale/uv_offset/uv_rotation, not both")
        return field_vec(ctx, table["uv_transform"], where + ("uv_transform",), 6)
    if not any(k in table for k in ("uv_scale", "uv_offset", "uv_rotation")):
        return default
    scale = field_vec(ctx, table.get("uv_scale", [1.0, 1.0]), where + ("uv_scale",), 2)
    offset = field_vec(ctx, table.get("uv_offset", [0.0, 0.0]), where + ("uv_offset",), 2)
    rot = field_number(ctx, table.get("uv_rotation", 0.0), where + ("uv_rotation",))
    with ctx.at(where):
        return uv_affine(scale, offset, rot)


def _texture(ctx, value, where, role: str, uv_default) -> Texture:
    if isinstance(value, str):
        value = {"path": value}
    check_keys(ctx, value, where, _TEXTURE_KEYS, ("path",))
    path = ctx.file(where, value["path"], "texture")
    factor = field_number(ctx, value.get("factor", 1.0), where + ("factor",), 0.0)
    encoding = value.get("encoding", _ROLE_ENCODING[role])
    texcoord = field_int(ctx, value.get("texcoord", 0), where + ("texcoord",))
    if texcoord not in (0, 1):
        raise ctx.error(where + ("texcoord",), f"expected 0 or 1 (glTF TEXCOORD_0, TEXCOORD_1), "
                        f"got {texcoord}")
    with ctx.at(where + ("encoding",)):
        return Texture(path, encoding=encoding, factor=factor,
                       uv_transform=_uv(ctx, value, where, uv_default), texcoord=texcoord)


def _weave_slug(pattern: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", pattern.strip().lower()).strip("-")


def weave_textures(pattern: str, folder: str | Path, size: int = DEFAULT_ASSET_SIZE,
                   seed: int = 0) -> dict[str, Path]:
    """The α, normal, height and β maps of a weave (:mod:`showroom.assets.weaves`) under
    ``folder/weaves/SIZEpx-seedSEED/PATTERN/``, generated there when missing (deterministic:
    the same pattern, size and seed give the same files).  Returns ``{"alpha": path, …}``."""

    weave_matrix(pattern)  # validates the pattern, listing the choices
    out = Path(folder) / "weaves" / f"{int(size)}px-seed{int(seed)}" / _weave_slug(pattern)
    roles = ("alpha", "normal", "height", "beta")

    def found():
        hits = {r: sorted(out.glob(f"*_{r}.png")) for r in roles}
        return {r: h[0] for r, h in hits.items() if len(h) == 1}

    maps = found() if out.is_dir() else {}
    if len(maps) < len(roles):
        generate_assets(out, size=int(size), seed=int(seed), weaves=[pattern], colourways={})
        maps = found()
    if len(maps) < len(roles):  # pragma: no cover - generate_assets writes all four
        raise InputError(f"weave {pattern!r}: maps missing after generation", out)
    return maps


def _material(ctx, name: str, table, assets) -> Material:
    where = ("materials", name)
    check_keys(ctx, table, where, _MATERIAL_KEYS, ("kind",))
    kind = field_str(ctx, table["kind"], where + ("kind",))
    if kind not in MATERIAL_KINDS:
        raise ctx.error(where + ("kind",), f"unknown material kind {kind!r}; choose one of: "
                        f"{', '.join(MATERIAL_KINDS)}")
    uv_default = _uv(ctx, table, where, (1.0, 0.0, 0.0, 0.0, 1.0, 0.0))
    textures = {}
    if "weave" in table:
        pattern = field_str(ctx, table["weave"], where + ("weave",))
        with ctx.at(where + ("weave",)):
            maps = weave_textures(pattern, *assets)
        textures["alpha"] = Texture(maps["alpha"], "linear", ALPHA_PNG_SCALE, uv_default)
        textures["normal"] = Texture(maps["normal"], "linear", 1.0, uv_default)
        textures["beta"] = Texture(maps["beta"], "linear", 1.0, uv_default)
    for role in _TEXTURE_ROLES:
        if role in table:
            textures[role] = _texture(ctx, table[role], where + (role,), role, uv_default)
    sheen = None
    if "sheen" in table:
        sw = where + ("sheen",)
        st = table["sheen"]
        check_keys(ctx, st, sw, ("colour", "strength", "roughness", "texture", "roughness_texture"))
        if "colour" in st and "strength" in st:
            raise ctx.error(sw, "give colour or strength, not both")
        if "strength" in st:
            s = field_number(ctx, st["strength"], sw + ("strength",), 0.0)
            colour = (s, s, s)
        else:
            colour = field_vec(ctx, st.get("colour", [0.5, 0.5, 0.5]), sw + ("colour",))
        tex = textures.get("beta")
        if "texture" in st:
            tex = _texture(ctx, st["texture"], sw + ("texture",), "sheen", uv_default)
        rough_tex = None
        if "roughness_texture" in st:
            rough_tex = _texture(ctx, st["roughness_texture"], sw + ("roughness_texture",),
                                 "sheen_roughness", uv_default)
        with ctx.at(sw):
            sheen = Sheen(colour, field_number(ctx, st.get("roughness", 0.5), sw + ("roughness",)), tex,
                          rough_tex)
    if "dye" in table:
        dye = _spectrum_value(ctx, table["dye"], where + ("dye",), "reflectance")
    elif "base_colour" in textures:
        dye = Spectrum.constant(1.0, name="white", source="constant:1 (base-colour texture)")
    else:
        raise ctx.error(where, "missing required field 'dye' (or a base_colour texture)")
    kwargs = {}
    for key, lo, hi in (("ior", 1.0, 4.0), ("roughness", 0.0, 1.0), ("metallic", 0.0, 1.0)):
        if key in table:
            kwargs[key] = field_number(ctx, table[key], where + (key,), lo)
            if kwargs[key] > hi or (key == "ior" and kwargs[key] == lo):
                raise ctx.error(where + (key,), f"must lie in {lo:g}-{hi:g}"
                                f"{' (above 1)' if key == 'ior' else ''}, got {kwargs[key]:g}")
    if "two_sided" in table:
        if not isinstance(table["two_sided"], bool):
            raise ctx.error(where + ("two_sided",), "expected true or false")
        kwargs["two_sided"] = table["two_sided"]
    if "brdf" in table:
        brdf = field_str(ctx, table["brdf"], where + ("brdf",))
        if brdf not in BRDF_MODELS:
            raise ctx.error(where + ("brdf",), f"unknown brdf model {brdf!r}; choose one of: "
                            f"{', '.join(BRDF_MODELS)}")
        kwargs["brdf"] = brdf
    with ctx.at(where):
        return Material(name=name, kind=kind, dye=dye, base_colour=textures.get("base_colour"),
                        alpha=textures.get("alpha"), normal=textures.get("normal"), sheen=sheen,
                        metallic_roughness=textures.get("metallic_roughness"),
                        occlusion=textures.get("occlusion"), **kwargs)


# --- objects, lights, camera ---------------------------------------------------------------------

_OBJECT_KEYS = ("name", "mesh", "material", "translate", "rotate", "scale", "variant")


def _transform(ctx, table, where) -> Transform:
    kwargs = {}
    for key in ("translate", "rotate"):
        if key in table:
            kwargs[key] = field_vec(ctx, table[key], where + (key,))
    if "scale" in table:
        s = table["scale"]
        kwargs["scale"] = (field_vec(ctx, s, where + ("scale",)) if isinstance(s, list)
                           else (field_number(ctx, s, where + ("scale",)),) * 3)
    with ctx.at(where):
        return Transform(**kwargs)


def _objects(ctx, i: int, table, assets) -> tuple[list[Object], dict[str, Material]]:
    where = ("objects", i)
    check_keys(ctx, table, where, _OBJECT_KEYS, ("name", "mesh"))
    name = field_str(ctx, table["name"], where + ("name",))
    transform = _transform(ctx, table, where)
    mesh = table["mesh"]
    mw = where + ("mesh",)
    if isinstance(mesh, dict):
        if "generator" not in mesh:
            raise ctx.error(mw, "missing required field 'generator'")
        gen = field_str(ctx, mesh["generator"], mw + ("generator",))
        with ctx.at(mw + ("generator",)):
            allowed = generator_parameters(gen)
        check_keys(ctx, mesh, mw, ("generator", *allowed))
        spec: GeneratedMesh | MeshFile = GeneratedMesh(
            gen, {k: v for k, v in mesh.items() if k != "generator"})
        with ctx.at(mw):
            generated_mesh(spec)  # builds it once: bad values are reported here, with the line
    else:
        path = ctx.file(mw, mesh, "mesh file")
        if path.suffix.lower() not in _MESH_SUFFIXES:
            raise ctx.error(mw, f"unsupported mesh format {path.suffix!r}; use one of: "
                            f"{', '.join(sorted(_MESH_SUFFIXES))}")
        spec = MeshFile(path)
    variant = table.get("variant")
    if variant is not None:
        variant = field_str(ctx, variant, where + ("variant",))
    material = table.get("material")
    if isinstance(spec, MeshFile) and spec.is_gltf:
        overrides = {}
        with ctx.at(mw):
            asset = load_gltf(spec.path)
        parts = [p.name for p in asset.parts]
        if isinstance(material, str):
            overrides = {p: material for p in parts}
        elif isinstance(material, dict):
            for part, m in material.items():
                if part not in parts:
                    raise ctx.error(where + ("material", part),
                                    f"no part {part!r} in {spec.path.name}; parts: "
                                    f"{', '.join(parts)}")
                overrides[part] = field_str(ctx, m, where + ("material", part))
        elif material is not None:
            raise ctx.error(where + ("material",), "expected a material name or a table of "
                            "part = material")
        if variant is not None and variant not in asset.variants:
            raise ctx.error(where + ("variant",),
                            f"unknown variant {variant!r}; variants in {spec.path.name}: "
                            f"{', '.join(asset.variants) or '(none)'}")
        with ctx.at(mw):
            return gltf_import(spec.path, variant, group=name, transform=transform,
                               cache_dir=Path(assets[0]) / "gltf", overrides=overrides)
    if variant is not None:
        raise ctx.error(where + ("variant",), "a variant selects glTF materials; this mesh is "
                        "not a glTF file")
    if material is None:
        raise ctx.error(where, "missing required field 'material'")
    material = field_str(ctx, material, where + ("material",))
    return [Object(name=name, mesh=spec, material=material, transform=transform)], {}


_LIGHT_KEYS = {
    "area": ("name", "kind", "illuminant", "intensity", "position", "target", "size", "up"),
    "constant": ("name", "kind", "illuminant", "intensity"),
    "directional": ("name", "kind", "illuminant", "intensity", "direction"),
}


def _light(ctx, i: int, table) -> Light:
    where = ("lights", i)
    check_keys(ctx, table, where, sorted({k for v in _LIGHT_KEYS.values() for k in v}), ("kind",))
    kind = field_str(ctx, table["kind"], where + ("kind",))
    if kind not in LIGHT_KINDS:
        raise ctx.error(where + ("kind",), f"unknown light kind {kind!r}; choose one of: "
                        f"{', '.join(LIGHT_KINDS)}")
    for key in table:
        if key not in _LIGHT_KEYS[kind]:
            raise ctx.error(where + (key,), f"not used by a {kind} light; its keys: "
                            f"{', '.join(_LIGHT_KEYS[kind])}")
    ill = table.get("illuminant", "D65")
    spectrum = _spectrum_value(ctx, ill, where + ("illuminant",), "illuminant")
    kwargs = {"intensity": field_number(ctx, table.get("intensity", 1.0), where + ("intensity",), 0.0)}
    for key, n in (("position", 3), ("target", 3), ("up", 3), ("direction", 3), ("size", 2)):
        if key in table:
            kwargs[key] = field_vec(ctx, table[key], where + (key,), n)
    name = field_str(ctx, table.get("name", f"light{i}"), where + ("name",))
    with ctx.at(where):
        return Light(name=name, kind=kind, spectrum=spectrum,
                     illuminant=ill if isinstance(ill, str) else spectrum.name, **kwargs)


def _camera(ctx, table) -> Camera:
    where = ("camera",)
    check_keys(ctx, table, where, ("position", "target", "up", "fov", "fov_axis"), ("position",))
    kwargs = {k: field_vec(ctx, table[k], where + (k,)) for k in ("position", "target", "up")
              if k in table}
    if "fov" in table:
        kwargs["fov"] = field_number(ctx, table["fov"], where + ("fov",))
    if "fov_axis" in table:
        kwargs["fov_axis"] = field_str(ctx, table["fov_axis"], where + ("fov_axis",))
    with ctx.at(where):
        return Camera(**kwargs)


def _render(ctx, table) -> Render:
    where = ("render",)
    keys = ("width", "height", "spp", "seed", "variant", "max_depth")
    check_keys(ctx, table, where, keys)
    kwargs = {}
    for key in keys:
        if key in table:
            v = table[key]
            kwargs[key] = (field_str(ctx, v, where + (key,)) if key == "variant"
                           else field_int(ctx, v, where + (key,)))
            with ctx.at(where + (key,)):
                Render(**{key: kwargs[key]})
    return Render(**kwargs)


def _colourways(ctx, table, objects, materials) -> dict[str, Colourway]:
    names = {o.name for o in objects}
    groups = {o.group for o in objects if o.group}
    out = {}
    for cw, assign in table.items():
        where = ("colourways", cw)
        if not isinstance(assign, dict):
            raise ctx.error(where, "expected a table of object = material")
        mats, variants = {}, {}
        for obj, value in assign.items():
            w = where + (obj,)
            if obj not in names and obj not in groups:
                raise ctx.error(w, f"unknown object {obj!r}; objects: "
                                f"{', '.join(sorted(names | groups))}")
            if isinstance(value, str):
                value = {"material": value}
            check_keys(ctx, value, w, ("material", "variant"))
            if "material" in value:
                m = field_str(ctx, value["material"], w + ("material",))
                if m not in materials:
                    raise ctx.error(w, f"unknown material {m!r}; defined: "
                                    f"{', '.join(materials)}")
                mats[obj] = m
            if "variant" in value:
                if obj not in groups:
                    raise ctx.error(w + ("variant",), f"{obj!r} is not a glTF object")
                variants[obj] = field_str(ctx, value["variant"], w + ("variant",))
        out[cw] = Colourway(cw, mats, variants)
    return out


# --- the file ------------------------------------------------------------------------------------

_TOP_KEYS = ("scene", "assets", "render", "camera", "lights", "materials", "objects",
             "colourways")


def _read(path: Path) -> tuple[str, dict]:
    if not path.is_file():
        raise SceneError("no such scene file", path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError("not UTF-8 text (a TOML scene file is)", path,
                         path.read_bytes()[: exc.start].count(b"\n") + 1) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)$", msg)
        if m:
            line, col = int(m.group(1)), int(m.group(2))
            msg = msg[: m.start()].rstrip()
            raise SceneError(f"malformed TOML: {msg} (column {col})", path, line) from None
        end_line = text.count("\n") + 1 if "end of document" in msg else None
        msg = re.sub(r"\s*\(at end of document\)$", "", msg)
        raise SceneError(f"malformed TOML: {msg}", path, end_line) from None
    return text, data


def _assets(ctx, table, assets_dir) -> tuple[Path, int, int]:
    """``(folder, size, seed)`` of the generated assets: the ``[assets]`` table, the folder
    overridden by ``assets_dir``."""
    check_keys(ctx, table, ("assets",), ("folder", "size", "seed"))
    folder = field_str(ctx, table.get("folder", DEFAULT_ASSETS), ("assets", "folder"))
    if assets_dir is not None:
        folder = Path(assets_dir)
    elif folder == CACHE_FOLDER:
        folder = user_cache_dir()
    else:
        folder = Path(os.path.abspath(ctx.base / folder))
    size = field_int(ctx, table.get("size", DEFAULT_ASSET_SIZE), ("assets", "size"))
    if not 8 <= size <= 8192:
        raise ctx.error(("assets", "size"), f"must lie in 8-8192 pixels, got {size}")
    return folder, size, field_int(ctx, table.get("seed", 0), ("assets", "seed"))


def _all_objects(ctx, objs, assets, materials: dict) -> tuple[list[Object], dict[str, int]]:
    """The ``[[objects]]`` tables (a glTF file expanded into its parts, whose materials are added
    to ``materials``) and each object's table index; names unique."""
    if not isinstance(objs, list) or not objs:
        raise ctx.error(("objects",), "expected at least one [[objects]] table")
    user_materials = set(materials)
    objects: list[Object] = []
    seen: dict[str, int] = {}
    for i, table in enumerate(objs):
        new, extra = _objects(ctx, i, table, assets)
        for o in new:
            if o.name in seen:
                raise ctx.error(("objects", i, "name"),
                                f"name {o.name!r} already used by objects[{seen[o.name]}]")
            seen[o.name] = i
        for k, m in extra.items():
            if k in user_materials:
                raise ctx.error(("objects", i, "name"), f"glTF material {k!r} clashes with a "
                                "material of this file; rename one")
            materials[k] = m
        objects.extend(new)
    return objects, seen


def load_scene(path: str | Path, *, assets_dir: str | Path | None = None) -> Scene:
    """Read and validate a scene file.

    ``assets_dir`` overrides the folder of generated assets (weave maps, extracted glTF images;
    default the file's ``[assets] folder``, else ``assets/generated`` beside the file).  Raises
    :class:`SceneError` (an :class:`InputError`) naming the file, line and field.
    """
    path = Path(path)
    text, data = _read(path)
    ctx = FieldContext(path, text)
    check_keys(ctx, data, (), _TOP_KEYS, ("camera", "lights", "materials", "objects"))
    info = data.get("scene", {})
    check_keys(ctx, info, ("scene",), ("name", "description"))
    assets = _assets(ctx, data.get("assets", {}), assets_dir)
    folder = assets[0]
    render = _render(ctx, data.get("render", {}))
    camera = _camera(ctx, data["camera"])

    mats = data["materials"]
    if not isinstance(mats, dict) or not mats:
        raise ctx.error(("materials",), "expected at least one [materials.NAME] table")
    materials = {name: _material(ctx, name, t, assets) for name, t in mats.items()}
    user_materials = set(materials)

    objects, seen = _all_objects(ctx, data["objects"], assets, materials)

    lights_t = data["lights"]
    if not isinstance(lights_t, list) or not lights_t:
        raise ctx.error(("lights",), "expected at least one [[lights]] table")
    lights = [_light(ctx, i, t) for i, t in enumerate(lights_t)]

    # Every object's material exists and has the texture coordinates it needs.
    uv_ok: dict = {}
    for o in objects:
        i = seen[o.name]
        where = ("objects", i, "material")
        if o.material not in materials:
            raise ctx.error(where, f"unknown material {o.material!r}; defined: "
                            f"{', '.join(sorted(user_materials))}")
        _check_uv(ctx, where, o, materials[o.material], uv_ok)
    cws = data.get("colourways", {})
    if not isinstance(cws, dict):
        raise ctx.error(("colourways",), "expected [colourways.NAME] tables")
    colourways = _colourways(ctx, cws, objects, materials)
    for cw in colourways.values():
        for target, m in cw.materials.items():
            for o in objects:
                if o.name == target or o.group == target:
                    _check_uv(ctx, ("colourways", cw.name, target), o, materials[m], uv_ok)
    with ctx.at(()):
        scene = Scene(objects=tuple(objects), materials=materials, lights=tuple(lights),
                      camera=camera, render=render, colourways=colourways,
                      name=str(info.get("name", path.stem)),
                      description=str(info.get("description", "")), path=path, assets=folder)
        for cw in colourways.values():  # variants exist
            with ctx.at(("colourways", cw.name)):
                scene.with_colourway(cw.name)
    return scene


def _check_uv(ctx, where, obj: Object, material: Material, cache: dict) -> None:
    if not material.textured:
        return
    if obj.mesh not in cache:
        with ctx.at(("objects", where[1], "mesh") if where[0] == "objects" else where):
            cache[obj.mesh] = spec_has_uv(obj.mesh)
    if not cache[obj.mesh]:
        raise ctx.error(where, f"material {material.name!r} has textures "
                        f"({', '.join(material.textures())}) but mesh "
                        f"{obj.mesh.describe()!r} has no texture coordinates")


# --- a scene back to data: the scene-file schema as plain data, TOML text, a file ----------



def _rel(p: Path, base) -> str:
    if base is None:
        return str(p)
    try:
        return os.path.relpath(p, base)
    except ValueError:  # another drive
        return str(p)


def _spectrum_dict(s: Spectrum, values: bool) -> dict:
    d = {"name": s.name, "source": s.source, "estimated": s.estimated}
    if values:
        d.update(wavelengths=s.wavelengths.tolist(), values=s.values.tolist())
    else:
        d.update(range_nm=list(s.range), samples=int(s.wavelengths.size))
    return d


def _texture_dict(t: Texture, base) -> dict:
    d = {"path": _rel(t.path, base), "encoding": t.encoding, "factor": t.factor,
         "uv_transform": list(t.uv_transform)}
    if t.texcoord:
        d["texcoord"] = t.texcoord
    return d


def _material_dict(m: Material, base, values: bool) -> dict:
    d: dict[str, Any] = {"kind": m.kind, "dye": _spectrum_dict(m.dye, values)}
    for role in ("base_colour", "alpha", "normal", "metallic_roughness", "occlusion"):
        if getattr(m, role) is not None:
            d[role] = _texture_dict(getattr(m, role), base)
    if m.sheen is not None:
        d["sheen"] = {"colour": list(m.sheen.colour), "roughness": m.sheen.roughness}
        if m.sheen.texture is not None:
            d["sheen"]["texture"] = _texture_dict(m.sheen.texture, base)
        if m.sheen.roughness_texture is not None:
            d["sheen"]["roughness_texture"] = _texture_dict(m.sheen.roughness_texture, base)
    d.update(ior=m.ior, roughness=m.roughness, metallic=m.metallic, two_sided=m.two_sided)
    if m.brdf != "layered":  # the default: files and reports without it read as before
        d["brdf"] = m.brdf
    return d


def _transform_dict(t: Transform) -> dict:
    return {"translate": list(t.translate), "rotate": list(t.rotate), "scale": list(t.scale)}


def _light_dict(light: Light, values: bool) -> dict:
    s = light.spectrum
    named = s.source == f"illuminant:{s.name}"
    d: dict[str, Any] = {"name": light.name, "kind": light.kind,
         "illuminant": s.name if named else _spectrum_dict(s, True if values else False),
         "intensity": light.intensity}

    for key in _LIGHT_KEYS[light.kind][4:]:
        if getattr(light, key) is not None:
            d[key] = list(getattr(light, key))
    return d


def scene_to_dict(scene: Scene, spectra: bool = True, relative_to=None,
                  loadable: bool = False) -> dict:
    """The scene as plain data in the scene-file schema (JSON reports, :func:`scene_to_toml`).

    ``spectra`` includes every spectrum's samples (else name, source and range);
    ``relative_to`` writes paths relative to that folder; ``loadable`` leaves out the materials
    a glTF file defines (they are read from the file again) and each glTF group's part list.
    """
    values = spectra or loadable
    gltf_materials = {m for o in scene.objects if o.group for m in o.variants.values()}
    out: dict[str, Any] = {
        "scene": {"name": scene.name, "description": scene.description},
        "render": {k: v for k, v in vars(scene.render).items() if v is not None},
        "camera": {"position": list(scene.camera.position), "target": list(scene.camera.target),
                   "up": list(scene.camera.up), "fov": scene.camera.fov,
                   "fov_axis": scene.camera.fov_axis},
        "lights": [_light_dict(l, values) for l in scene.lights],
        "materials": {k: _material_dict(m, relative_to, values)
                      for k, m in scene.materials.items()
                      if not (loadable and k in gltf_materials)},
        "objects": [],
    }
    if scene.assets is not None:
        out["assets"] = {"folder": _rel(scene.assets, relative_to)}
    done = set()
    for o in scene.objects:
        if o.group is None:
            mesh = (_rel(o.mesh.path, relative_to) if isinstance(o.mesh, MeshFile)
                    else {"generator": o.mesh.generator, **o.mesh.kwargs()})
            out["objects"].append({"name": o.name, "mesh": mesh, "material": o.material,
                                   **_transform_dict(o.transform)})
            continue
        if o.group in done:
            continue
        done.add(o.group)
        parts = [p for p in scene.objects if p.group == o.group]
        assert isinstance(o.mesh, MeshFile)  # a glTF group's parts share its file
        d: dict[str, Any] = {"name": o.group, "mesh": _rel(o.mesh.path, relative_to)}
        if o.variant is not None:
            d["variant"] = o.variant
        over = {p.name[len(o.group) + 1:]: p.material for p in parts
                if p.material != p.variants.get(p.variant or "", p.variants.get(""))}
        if over:
            d["material"] = over
        d.update(_transform_dict(o.transform))
        if not loadable:
            d["parts"] = [{"name": p.name, "material": p.material,
                           "variants": dict(p.variants)} for p in parts]
        out["objects"].append(d)
    if scene.colourways:
        out["colourways"] = {
            name: {**{k: v for k, v in cw.materials.items() if k not in cw.variants},
                   **{g: {"variant": v, **({"material": cw.materials[g]}
                                           if g in cw.materials else {})}
                      for g, v in cw.variants.items()}}
            for name, cw in scene.colourways.items()
        }
    if not loadable:
        out["colourway"] = scene.colourway
        out["path"] = None if scene.path is None else _rel(scene.path, relative_to)
    return out


def scene_to_toml(scene: Scene, relative_to=None) -> str:
    """A scene file that :func:`load_scene` reads back to an equal scene (spectra written out
    sample by sample, textures as explicit files), written by tomli-w."""
    import tomli_w

    d = scene_to_dict(scene, spectra=True, relative_to=relative_to, loadable=True)
    keys = ("scene", "assets", "render", "camera", "lights", "materials", "objects", "colourways")
    doc = {k: d[k] for k in keys if k in d and d[k] != []}  # an empty array of tables: none
    return "# written by showroom.io.scene_toml.scene_to_toml\n\n" + tomli_w.dumps(doc)


def dump_scene(scene: Scene, path: str | Path) -> Path:
    """Write :func:`scene_to_toml` to ``path`` atomically, paths relative to its folder."""
    path = Path(path)
    text = scene_to_toml(scene, relative_to=Path(os.path.abspath(path.parent)))
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return path
