"""The showroom's products: the project's scene files and glTF models, each a
:class:`~showroom.model.Scene` with recolourable parts.

Products are found by :class:`Catalogue`: ``scenes/*.toml`` (the project's scenes), ``*.glb`` and
``*.gltf`` under the glTF folders given (``../shared/data`` where present) and GLB files uploaded
into the data directory.  A client names a product by its identifier (``scene-cups``,
``gltf-sheenchair``, ``upload-<uuid>``), never by a path.

A glTF model becomes a small product scene (:func:`gltf_product_scene`): the model on a neutral
floor, a camera framing its bounding box from the front right, a directional key light and a dim
ambient, all under D65 until the visitor picks another light.

Recolouring (:func:`recolour`) gives each chosen part's material the picked dye.  A weave keeps
its α map (the dye multiplies it).  A glTF material whose colour lives in a base-colour picture
gets that picture's relative luminance as its α map instead, ``α(p) = Y(p) / mean(Y)`` in linear
light: the matte-fabric case of the dichromatic model (β = 0, docs/architecture.md §Shading), so the texture stays and
the dye sets the colour; cloth sheen takes the dye's hue at its own strength (a velvet's sheen is
the colour of its dyed pile), the product flow's rule for a colour on a textured part
(:func:`~showroom.pipeline.colourways.sheen_for`).  A glTF part whose colour is its material's
factor is not recoloured here: the product flow's factor stage dresses it
(:func:`~.pick_view.factor_pick`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import re
import threading
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ...colour.encoding import srgb_decode
from ...colour.spectral import reflectance_to_XYZ
from ...errors import InputError
from ...io.bundled import scenes_dir
from ...io.gltf.read import gltf_variants
from ...io.gltf.to_model import gltf_import
from ...io.images import read_texture_pixels, write_image
from ...io.jsonio import write_json
from ...io.meshes import load_mesh
from ...io.scene_toml import load_scene
from ...io.spectrum_syntax import illuminant_spectrum, reflectance_spectrum
from ...model.geometry import GeneratedMesh, Object, Transform
from ...model.lights import Camera, Light
from ...model.materials import Material, Texture
from ...model.scene import Scene
from ...model.spectrum import Spectrum
from ...pipeline.colourways import sheen_for
from ...pipeline.studio import STAGE_FLOOR
from ...region.parts import PartInfo, common_name_prefix, part_label

__all__ = [
    "catalogue_files",
    "PROJECT_SCENES",
    "ALL_FABRICS",
    "Product",
    "Part",
    "Catalogue",
    "gltf_product_scene",
    "scene_parts",
    "recolour",
    "apply_choice",
    "luminance_alpha",
]

log = logging.getLogger("showroom.server")

PROJECT_SCENES = scenes_dir()  # the bundled scenes (showroom/scenes, package data)
ALL_FABRICS = "*fabrics"
PICKED_PREFIX = "picked:"
_GLTF_SUFFIXES = (".glb", ".gltf")
_FLOOR_DYE = "colorchecker:neutral 6.5"  # a light grey floor (Ohta's ColorChecker)


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "product"


@dataclass(frozen=True)
class Product:
    """A product of the catalogue.  ``kind`` ``"scene"`` (a scene file) or ``"gltf"``;
    ``variants`` its own colourways (scene files) or KHR_materials_variants (glTF); ``group``
    the name its glTF parts carry in the scene; ``source`` where it came from."""

    id: str
    title: str
    kind: str
    path: Path
    description: str = ""
    source: str = ""
    variants: tuple[str, ...] = ()
    group: str = ""

    def to_json(self) -> dict:
        # No file-system path leaves the server.
        return {"id": self.id, "title": self.title, "kind": self.kind,
                "description": self.description, "source": self.source,
                "variants": list(self.variants)}


@dataclass(frozen=True)
class Part:
    """A recolourable part: ``objects`` of the scene that take the picked colour together."""

    id: str
    label: str
    objects: tuple[str, ...]

    def to_json(self) -> dict:
        return {"id": self.id, "label": self.label, "objects": list(self.objects)}


# --- discovery -----------------------------------------------------------------------------------


def _scene_product(path: Path) -> Product | None:
    import tomllib

    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        log.warning("%s: not listed (%s)", path.name, exc)
        return None
    meta = doc.get("scene", {}) if isinstance(doc.get("scene"), dict) else {}
    name = str(meta.get("name") or path.stem)
    colourways = doc.get("colourways", {})
    return Product(id=f"scene-{_slug(path.stem)}", title=name, kind="scene", path=path,
                   description=str(meta.get("description", "")), source="project scene",
                   variants=tuple(colourways) if isinstance(colourways, dict) else ())


def _gltf_product(path: Path, source: str, pid: str | None = None,
                  title: str | None = None) -> Product | None:
    try:
        variants = tuple(gltf_variants(path))
    except InputError as exc:
        log.warning("%s: not listed (%s)", path.name, exc)
        return None
    return Product(id=pid or f"gltf-{_slug(path.stem)}", title=title or path.stem, kind="gltf",
                   path=path, description=f"glTF model ({path.suffix[1:].upper()})",
                   source=source, variants=variants, group=_slug(path.stem))


def _find_gltf(folder: Path, depth: int = 3) -> list[Path]:
    out: list[Path] = []
    for suffix in _GLTF_SUFFIXES:
        for k in range(depth + 1):
            out.extend(folder.glob("/".join(["*"] * k + [f"*{suffix}"])))
    return sorted(set(out))


# --- product scenes ------------------------------------------------------------------------------


def gltf_product_scene(path: Path, group: str, cache_dir: Path, title: str = ""):
    """A glTF model as a product scene (module docstring): the model's own materials (default
    variant), floor, camera, key light and ambient; 320 × 240 at 64 spp by default."""
    objects, materials = gltf_import(path, None, group=group, cache_dir=cache_dir)
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for o in objects:
        v = np.asarray(load_mesh(o.mesh).vertices, dtype=np.float64) @ o.matrix()[:3, :3].T \
            + o.matrix()[:3, 3]
        lo, hi = np.minimum(lo, v.min(0)), np.maximum(hi, v.max(0))
    if not np.all(np.isfinite(lo)):
        raise InputError("the glTF model has no geometry", path)
    centre = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    fov_y = 32.0
    # The bounding sphere just fits the vertical field of view (a sphere is a loose fit).
    distance = 0.95 * radius / math.sin(math.radians(fov_y) / 2)
    view = np.array([0.55, 0.45, 1.0]) / np.linalg.norm([0.55, 0.45, 1.0])  # front right, above
    d65 = illuminant_spectrum("D65")
    lights = (
        Light(name="key", kind="directional", spectrum=d65, intensity=2.0, illuminant="D65",
              direction=(0.45, -1.0, -0.75)),
        Light(name="ambient", kind="constant", spectrum=d65, intensity=0.25, illuminant="D65"),
    )
    size = 30.0 * radius
    floor = Material(name="showroom/floor", kind="diffuse", dye=reflectance_spectrum(_FLOOR_DYE))
    floor_obj = Object(name="showroom/floor", material=floor.name,
                       mesh=GeneratedMesh("floor", {"width": size, "depth": size, "divisions": 1}),
                       transform=Transform(translate=(float(centre[0]), float(lo[1]) - 1e-4,
                                                      float(centre[2]))))
    camera = Camera(position=tuple(centre + distance * view), target=tuple(centre),
                    fov=fov_y, fov_axis="y")
    return Scene(objects=(*objects, floor_obj), materials={**materials, floor.name: floor},
                 lights=lights, camera=camera, name=title or group,
                 description=f"{path.name} on a grey floor under a key light and ambient")


def part_name(scene, name: str, names) -> str:
    """An object's readable name (docs/regions.md §Parts): its own, its material's and its
    texture file's (``Shoe · diffuseMidnight.jpg``), the common prefix of the product's object
    ``names`` and exporters' ids (``phong1SG``) left out."""
    def short(n: str) -> str:
        return n.split("/", 1)[-1] if "/" in n else n

    mat = scene.material_of(scene.object(name))
    tex = mat.base_colour.path if mat.base_colour is not None else None
    return part_label(PartInfo(short(name), None, re.sub(r"#\d+$", "", short(mat.name)),
                               Path(str(tex)).name if tex is not None else None),
                      common_name_prefix([short(n) for n in names
                                          if short(n) != STAGE_FLOOR]))


def scene_parts(scene) -> list[Part]:
    """The recolourable parts: each object in a fabric, with all of them together first where
    there are several; else each plastic object; else every object."""
    kinds = {o.name: scene.material_of(o).kind for o in scene.objects
             if not o.name.startswith("showroom/")}
    for kind in ("fabric", "plastic", None):
        names = [n for n, k in kinds.items() if kind is None or k == kind]
        if names:
            break
    parts = [Part(n, part_name(scene, n, kinds), (n,)) for n in names]
    if len(names) > 1 and kind == "fabric":
        parts.insert(0, Part(ALL_FABRICS, "all fabrics", tuple(names)))
    return parts


def _texture_luminance(path: Path, encoding: str) -> np.ndarray:
    """``(H, W)`` relative luminance of a picture in linear light: Rec. 709 Y weights
    (IEC 61966-2-1) for RGB, the value itself for a grey picture."""
    v = read_texture_pixels(path, channels=3).astype(np.float64)
    if encoding == "srgb":
        v = srgb_decode(np.clip(v, 0.0, 1.0))
    if v.shape[-1] >= 3:
        return v[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    return v[..., 0]


def luminance_alpha(texture, alpha_dir: Path):
    """A base-colour picture's relative luminance as an α map (:class:`~showroom.model.
    Texture`): ``Y/mean(Y)`` of its linear Rec. 709 values (Y weights of IEC 61966-2-1), written
    once as a 16-bit PNG holding ``α/factor`` and reused."""
    src = Path(texture.path)
    st = src.stat()
    digest = hashlib.sha1(f"{src.resolve()}|{st.st_mtime_ns}|{st.st_size}|{texture.factor}"
                          .encode()).hexdigest()[:20]
    out = Path(alpha_dir) / f"{digest}.png"
    meta = out.with_suffix(".json")
    if out.is_file() and meta.is_file():
        factor = float(json.loads(meta.read_text())["factor"])
    else:
        y = _texture_luminance(src, texture.encoding) * float(texture.factor)
        mean = float(y.mean())
        if not mean > 0:  # as the shading core: α = Y/mean(Y) is undefined for a black picture
            raise InputError("the base-colour texture is black (mean luminance 0): α = Y/mean(Y) "
                             "is undefined; give the part a texture with some light in it", src)
        alpha = y / mean
        factor = max(float(alpha.max()), 1e-6)
        Path(alpha_dir).mkdir(parents=True, exist_ok=True)
        write_image(out, np.repeat((alpha / factor)[..., None], 3, axis=-1), bit_depth="uint16",
                    encoding="linear")
        write_json(meta, {"source": src.name, "factor": factor})
    return Texture(out, encoding="linear", factor=factor, uv_transform=texture.uv_transform)


def recolour(scene, objects, dye: Spectrum, alpha_dir: Path):
    """``scene`` with ``objects`` in ``dye`` (module docstring).  Each source material gets one
    recoloured copy named ``picked:<material>``; returns ``(scene, [those names])``."""
    made: dict[str, object] = {}
    assign: dict[str, str] = {}
    for name in objects:
        m = scene.material_of(name)
        new_name = PICKED_PREFIX + m.name
        if new_name not in made:
            alpha, base = m.alpha, m.base_colour
            if base is not None:
                if alpha is None:
                    alpha = luminance_alpha(base, alpha_dir)
                base = None  # the picked dye replaces the picture's colour
            # the sheen by the product flow's rule for a colour on a textured part: its
            # strength in the dye's hue under D65 (pipeline.colourways.sheen_for)
            sheen = None if m.sheen is None else sheen_for(
                m.sheen, reflectance_to_XYZ(dye.to_sd(), "D65", 2))
            made[new_name] = replace(m, name=new_name, dye=dye, alpha=alpha, base_colour=base,
                                     sheen=sheen)
        assign[name] = new_name
    scene = scene.with_materials(*made.values())
    for name, material in assign.items():
        scene = scene.with_material(name, material)
    return scene, list(made)


def apply_choice(scene, product: Product, choice, part: Part, alpha_dir: Path):
    """The scene as the visitor picked it: ``choice`` a :class:`~.choices.ColourChoice`.
    Returns ``(scene, picked material names)`` (none unless a dye was put on ``part``)."""
    if choice.kind == "variant":
        if product.kind == "gltf":
            return scene.with_gltf_variant(product.group, choice.variant), []
        return scene.with_colourway(choice.variant), []
    if choice.kind == "dye":
        return recolour(scene, part.objects, choice.dye, alpha_dir)
    return scene, []


def catalogue_files(path) -> list[Path]:
    """The product files (scene or glTF) of a catalogue file (``showroom batch``'s format,
    ``catalogues/README.md``): each ``[[products]]`` entry's ``scene`` or ``gltf``, relative to
    the catalogue.  Its colourways are not taken: the showroom offers each product's own."""
    import tomllib

    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read the catalogue ({exc.strerror or exc})", path) from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"not a TOML catalogue ({exc})", path) from None
    products = doc.get("products")
    if not isinstance(products, list) or not products:
        raise InputError("the catalogue has no [[products]]", path)
    out = []
    for i, entry in enumerate(products):
        ref = entry.get("scene") or entry.get("gltf") if isinstance(entry, dict) else None
        if not isinstance(ref, str):
            raise InputError(f"products[{i}] names no scene or gltf file", path)
        file = (path.parent / ref).resolve()
        if not file.is_file():
            raise InputError(f"products[{i}]: no such file {ref!r}", path)
        if file.suffix.lower() not in (".toml", *_GLTF_SUFFIXES):
            raise InputError(f"products[{i}]: {ref!r} is not a scene (.toml) or glTF file", path)
        out.append(file)
    return out


# --- the catalogue -------------------------------------------------------------------------------


class Catalogue:
    """Products found in ``files`` (``(path, source label)`` pairs: scene or glTF files the user
    named), ``scenes_dir`` (``*.toml``), ``gltf_dirs`` (glTF files up to three
    folders deep) and ``uploads_dir`` (uploaded GLB files, ``<uuid>.glb`` with a ``.json``
    beside it); product scenes loaded on first use and kept.  ``cache_dir`` receives images
    taken out of glTF files and the α maps of recoloured pictures.  Thread-safe."""

    def __init__(self, scenes_dir=PROJECT_SCENES, gltf_dirs=(), uploads_dir=None,
                 cache_dir: Path | str = "cache", files=()):
        self.files = [(Path(f), str(src)) for f, src in files]  # (path, source label)
        self.scenes_dir = None if scenes_dir is None else Path(scenes_dir)
        self.gltf_dirs = [Path(d) for d in gltf_dirs if Path(d).is_dir()]
        self.uploads_dir = None if uploads_dir is None else Path(uploads_dir)
        self.cache_dir = Path(cache_dir)
        self.alpha_dir = self.cache_dir / "alpha"
        self._fixed: dict[str, Product] | None = None
        self._uploads: dict[str, Product] = {}
        self._scenes: dict[str, object] = {}
        self._lock = threading.Lock()
        self._scene_locks: dict[str, threading.Lock] = {}

    def _scan_fixed(self) -> dict[str, Product]:
        found: dict[str, Product] = {}
        for path, source in self.files:  # the user's own, first: their names win
            if path.suffix.lower() == ".toml":
                p = _scene_product(path)
                p = replace(p, source=source) if p is not None else None
            else:
                p = _gltf_product(path, source)
            if p is not None:
                found.setdefault(p.id, p)
        if self.scenes_dir is not None and self.scenes_dir.is_dir():
            for path in sorted(self.scenes_dir.glob("*.toml")):
                p = _scene_product(path)
                if p is not None:
                    found.setdefault(p.id, p)
        for folder in self.gltf_dirs:
            for path in _find_gltf(folder):
                p = _gltf_product(path, "shared data" if "shared" in folder.parts else "glTF")
                if p is not None and p.id not in found:
                    found[p.id] = p
        return found

    def _scan_uploads(self) -> dict[str, Product]:
        if self.uploads_dir is None or not self.uploads_dir.is_dir():
            return {}
        out = {}
        for path in sorted(self.uploads_dir.glob("*.glb")):
            if not re.fullmatch(r"[0-9a-f]{32}", path.stem):
                continue
            pid = f"upload-{path.stem}"
            if pid in self._uploads:
                out[pid] = self._uploads[pid]
                continue
            try:
                meta = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                meta = {}
            p = _gltf_product(path, "upload", pid=pid, title=meta.get("name") or "uploaded GLB")
            if p is not None:
                out[pid] = replace(p, group="upload")
        return out

    def products(self) -> list[Product]:
        with self._lock:
            if self._fixed is None:
                self._fixed = self._scan_fixed()
            self._uploads = self._scan_uploads()
            return [*self._fixed.values(), *self._uploads.values()]

    def get(self, product_id: str) -> Product:
        """The product, or an :class:`InputError` listing the identifiers."""
        products = {p.id: p for p in self.products()}
        if product_id not in products:
            raise InputError(f"unknown product {product_id!r}; choose one of: "
                             f"{', '.join(products) or '(none)'}")
        return products[product_id]

    def scene(self, product_id: str):
        """The product's scene as its file has it (loaded once)."""
        product = self.get(product_id)
        with self._lock:
            if product_id in self._scenes:
                return self._scenes[product_id]
            lock = self._scene_locks.setdefault(product_id, threading.Lock())
        with lock:  # one load per product, others wait for it
            if product_id not in self._scenes:
                if product.kind == "scene":
                    scene = load_scene(product.path)
                else:
                    scene = gltf_product_scene(product.path, product.group,
                                               self.cache_dir / "gltf", product.title)
                with self._lock:
                    self._scenes[product_id] = scene
        return self._scenes[product_id]

    def parts(self, product_id: str) -> list[Part]:
        return scene_parts(self.scene(product_id))

    def part(self, product_id: str, part_id: str | None) -> Part:
        """A part by identifier (None: the first); an :class:`InputError` lists them."""
        parts = self.parts(product_id)
        if part_id is None or part_id == "":
            return parts[0]
        for p in parts:
            if p.id == part_id:
                return p
        raise InputError(f"product {product_id!r} has no part {part_id!r}; parts: "
                         f"{', '.join(p.id for p in parts)}")

    def details(self, product_id: str) -> dict:
        product = self.get(product_id)
        scene = self.scene(product_id)
        parts = scene_parts(scene)
        return {**product.to_json(), "parts": [p.to_json() for p in parts],
                "default_part": parts[0].id, "scene": scene.name,
                "lights": [{"name": l.name, "kind": l.kind, "illuminant": l.illuminant}
                           for l in scene.lights],
                "render_size": [scene.render.width, scene.render.height]}
