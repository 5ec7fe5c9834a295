"""The showroom's gallery routes (docs/web.md): what the page's product-first view needs besides the
catalogue — a thumbnail per product, the colour of each of its own colourways as a swatch, and a
visitor's colour (typed, or taken from a photo of a fabric) as a colour the server takes.

* ``GET /api/products/{id}/thumbnail.png``: the product as it is under D65, a small pyrender
  frame (the preview service's own), kept on disk by the product file's identity;
* ``GET /api/products/{id}/swatches``: each own colourway's colour, ``hex`` (sRGB, IEC 61966-2-1)
  and ``Lab`` (D65, CIE 1964 10°): a scene's colourway dye, or a glTF variant's base-colour
  texture averaged in linear light over the product's automatic fabric region
  (docs/regions.md), plus a share of its sheen colour (a velvet's colour is its sheen);
* ``GET /api/colour?text=``: a visitor's colour as the server's colour text (``lab:``, hex, a
  ColorChecker patch, ``colorchecker:NAME``), a name (the project's textile names, the
  ColorChecker's patches, CSS Color Module Level 4's named colours) or three bare numbers
  (CIELAB), with a swatch ``hex`` and its ``Lab``;
* ``GET /api/colour/photo?photo=photo:ID``: an uploaded photo's mean colour (linear light,
  its central 80 %) as hex.
"""

from __future__ import annotations

import asyncio
import functools
import hashlib
import re
import tempfile
import threading
from pathlib import Path

import numpy as np
from fastapi import FastAPI, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from ...assets.weaves import COLOURWAYS as TEXTILE_NAMES
from ...colour.encoding import srgb_decode, srgb_encode
from ...colour.spaces import XYZ_to_linear_srgb, linear_srgb_to_Lab
from ...colour.spectral import reflectance_to_Lab, reflectance_to_XYZ
from ...errors import InputError, ShowroomError
from ...io.gltf.read import load_gltf
from ...io.images import read_image
from ...io.targets import parse_target
from .api_common import ServerContext, catalogue, check, error, invalid, shown_product
from .api_models import PRODUCT_ID
from .choices import ColourChoice, canonical_colour, dye_library, recover_dye, resolve_illuminant
from .preview_service import Busy, PreviewRequest
from .region_pick import product_regions
from .uploads import stored_image

__all__ = ["register", "THUMBNAIL_SIZE", "named_colour", "visitor_colour", "photo_colour",
           "product_swatches"]

THUMBNAIL_SIZE = (240, 180)
# A texture is averaged on at most this many texels a side (every n-th row and column).
_SWATCH_SIDE = 512
# A velvet's colour is mostly its sheen (KHR_materials_sheen): a swatch adds this share of the
# sheen colour to the base colour, about the Charlie sheen lobe's directional albedo at the
# roughness of a velvet (Estevez & Kulla 2017, "Production Friendly Microfacet Sheen BRDF").
_SHEEN_SHARE = 0.25
_SWATCHES: dict = {}
_LOCK = threading.Lock()
_MIME_SUFFIX = {"image/png": ".png", "image/jpeg": ".jpg", "image/webp": ".webp"}


# --- colours ---------------------------------------------------------------------------------


def _hex(linear_rgb) -> str:
    rgb = srgb_encode(np.clip(np.asarray(linear_rgb, dtype=np.float64), 0.0, 1.0))
    return "#" + "".join(f"{int(round(float(v) * 255)):02x}" for v in rgb)


@functools.lru_cache(maxsize=1)
def _names() -> dict[str, str]:
    """Colour names → colour text: CSS Color Module Level 4's named colours (matplotlib's
    table of them), then the ColorChecker's patches (measured reflectances), then the project's
    textile names (CIELAB, D65, 10°), each later table winning a name the earlier has."""
    from matplotlib.colors import CSS4_COLORS

    out = {name.lower(): str(value).lower() for name, value in CSS4_COLORS.items()}
    for d in dye_library():
        out[d["name"].lower()] = d["id"]
    out.update({k.lower(): v for k, v in TEXTILE_NAMES.items()})
    return out


def named_colour(name: str) -> str | None:
    """The colour text of a colour name (:func:`_names`), None if it names none."""
    return _names().get(re.sub(r"\s+", " ", name.strip().lower()))


def _swatch(key: str) -> tuple[str, list[float]]:
    """A canonical colour text's sRGB swatch and CIELAB (D65; 10° for ``lab:``/``lch:``, as
    given; 2° for hex, sRGB's own)."""
    scheme = key.partition(":")[0]
    if key.startswith("#"):
        lin = srgb_decode(np.array([int(key[i:i + 2], 16) / 255 for i in (1, 3, 5)]))
        return key, [round(float(v), 2) for v in linear_srgb_to_Lab(lin)]
    if scheme in ("colorchecker", "babelcolor", "constant"):
        sd = recover_dye(key).to_sd()
        lab = reflectance_to_Lab(sd, "D65", 10)
        return _hex(XYZ_to_linear_srgb(reflectance_to_XYZ(sd, "D65", 2))), \
            [round(float(v), 2) for v in lab]
    target = parse_target(key)  # lab:, lch:, srgb: (checked by canonical_colour already)
    lab = target.Lab if target.Lab is not None else linear_srgb_to_Lab(target.linear_srgb())
    return _hex(target.linear_srgb()), [round(float(v), 2) for v in lab]


def visitor_colour(text: str) -> dict:
    """A visitor's colour text (module docstring) → ``{"colour", "hex", "Lab", "name"}``; an
    :class:`InputError` says what it takes."""
    raw = str(text).strip()
    name = None
    numbers = re.fullmatch(r"\s*(-?\d+(?:\.\d+)?)[\s,;]+(-?\d+(?:\.\d+)?)[\s,;]+"
                           r"(-?\d+(?:\.\d+)?)\s*", raw)
    if numbers:
        raw = "lab:" + ",".join(numbers.groups())
    elif re.fullmatch(r"[0-9a-fA-F]{6}", raw):
        raw = "#" + raw
    elif (named := named_colour(raw)) is not None:
        name, raw = raw.strip().lower(), named
    try:
        choice = canonical_colour(raw)
    except InputError as exc:
        raise InputError(f"{exc.message}; or a colour name (navy, sage, ...), three numbers "
                         "(CIELAB) or a photo of the fabric") from None
    if choice.kind != "dye":
        raise InputError("give a colour (CIELAB, hex or a name), not the product's own")
    swatch, lab = _swatch(choice.key)
    return {"colour": choice.key, "hex": swatch, "Lab": lab, "name": name}


def photo_colour(path: Path) -> dict:
    """An uploaded fabric photo's colour: the mean of its central 80 % in linear light (IEC
    61966-2-1 decoding), as hex, with its CIELAB (D65, 2°: sRGB's own)."""
    rgb = read_image(path).linear_rgb()
    h, w = rgb.shape[:2]
    core = rgb[h // 10:h - h // 10 or h, w // 10:w - w // 10 or w]
    mean = core.reshape(-1, 3).mean(axis=0)
    key = _hex(mean)
    return {"colour": key, "hex": key,
            "Lab": [round(float(v), 2) for v in linear_srgb_to_Lab(np.clip(mean, 0, 1))]}


# --- swatches of the product's own colourways ------------------------------------------------


def _resample(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """``mask`` at ``shape``, nearest texel centre (the variants share one UV layout)."""
    rows = ((np.arange(shape[0]) + 0.5) * mask.shape[0] / shape[0]).astype(int)
    cols = ((np.arange(shape[1]) + 0.5) * mask.shape[1] / shape[1]).astype(int)
    return mask[rows[:, None], cols[None, :]]


def _texture_linear(asset, index: int) -> np.ndarray:
    """A glTF image as linear-light RGB, every n-th texel (at most :data:`_SWATCH_SIDE` a side)."""
    mime, data = asset.images[index]
    if isinstance(data, Path):
        img = read_image(data, grey=True)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            file = Path(tmp) / f"image{_MIME_SUFFIX.get(mime, '.png')}"
            file.write_bytes(data)
            img = read_image(file, grey=True)
    rgb = srgb_decode(img.encoded_rgb())
    step = max(1, int(np.ceil(max(rgb.shape[:2]) / _SWATCH_SIDE)))
    return rgb[::step, ::step]


def _gltf_swatches(path: Path, variants) -> list[dict]:
    asset = load_gltf(path)
    try:
        regions = product_regions(path, None)
    except InputError:
        regions = None
    textures: dict[int, np.ndarray] = {}
    out = []
    for name in variants:
        means = []
        for part in asset.parts:
            index = part.variant_materials.get(name)
            if index is None:
                continue
            m = asset.materials[index]
            factor = np.asarray(m.base_colour_factor[:3], dtype=np.float64)
            sheen = _SHEEN_SHARE * np.asarray(m.sheen_colour or (0.0, 0.0, 0.0))
            ref = m.base_colour_texture
            if ref is None:
                means.append(factor + sheen)
                continue
            if ref.image not in textures:
                textures[ref.image] = _texture_linear(asset, ref.image)
            tex = textures[ref.image]
            default = asset.materials[part.material] if part.material is not None else None
            mask = None
            if regions is not None and default is not None and default.base_colour_texture:
                mask = regions.auto_mask(default.base_colour_texture.image)
            inside = tex.reshape(-1, 3) if mask is None else tex[_resample(mask, tex.shape[:2])]
            if inside.size:
                means.append(inside.mean(axis=0) * factor + sheen)
        if means:
            mean = np.mean(means, axis=0)
            out.append({"variant": name, "hex": _hex(mean), "Lab": [
                round(float(v), 2) for v in linear_srgb_to_Lab(np.clip(mean, 0, 1))]})
        else:
            out.append({"variant": name, "hex": None, "Lab": None})
    return out


def _scene_swatches(scene) -> list[dict]:
    ways = {name: scene.with_colourway(name) for name in scene.colourways}
    changed = [a.name for a in scene.objects
               if any(a.material != other.object(a.name).material for other in ways.values())]
    out = []
    for name, other in ways.items():
        dye = next((other.material_of(other.object(o)).dye for o in changed
                    if other.material_of(other.object(o)).dye is not None), None)
        if dye is None:
            out.append({"variant": name, "hex": None, "Lab": None})
            continue
        sd = dye.to_sd()
        out.append({"variant": name,
                    "hex": _hex(XYZ_to_linear_srgb(reflectance_to_XYZ(sd, "D65", 2))),
                    "Lab": [round(float(v), 2) for v in reflectance_to_Lab(sd, "D65", 10)]})
    return out


def product_swatches(cat, product) -> list[dict]:
    """The product's own colourways as swatches (module docstring), kept per product file."""
    st = Path(product.path).stat()
    key = (product.id, str(product.path), st.st_mtime_ns, st.st_size)
    with _LOCK:
        if key in _SWATCHES:
            return _SWATCHES[key]
    if product.kind == "gltf":
        out = _gltf_swatches(Path(product.path), product.variants)
    else:
        out = _scene_swatches(cat.scene(product.id))
    with _LOCK:
        _SWATCHES[key] = out
    return out


# --- the routes ------------------------------------------------------------------------------


def _thumbnail_file(ctx: ServerContext, product) -> Path:
    st = Path(product.path).stat()
    digest = hashlib.sha1(f"{product.id}|{Path(product.path).resolve()}|{st.st_mtime_ns}|"
                          f"{st.st_size}|{THUMBNAIL_SIZE}".encode()).hexdigest()[:20]
    return ctx.dirs["cache"] / "thumbnails" / f"{digest}.png"


def register(app: FastAPI, ctx: ServerContext) -> None:
    """The gallery's routes (module docstring) on ``app``."""
    @app.get("/api/products/{product_id}/thumbnail.png",
             responses={200: {"content": {"image/png": {}}}})
    async def thumbnail(request: Request,
                        product_id: str = PathParam(pattern=PRODUCT_ID, max_length=100)):
        cat = catalogue(request)
        prod = shown_product(cat, product_id, None)
        file = _thumbnail_file(ctx, prod)
        headers = {"Cache-Control": "private, max-age=3600"}
        if file.is_file():
            return Response(file.read_bytes(), media_type="image/png", headers=headers)
        try:
            part = await run_in_threadpool(cat.part, prod.id, None)
        except InputError as exc:
            return error(422, f"cannot show the product: {exc.message}")
        req = PreviewRequest(prod, part, ColourChoice("original", "original"),
                             resolve_illuminant("D65"), *THUMBNAIL_SIZE, True)
        try:
            fut = request.app.state.previews.submit(req)
        except Busy as exc:
            return error(429, str(exc), {"Retry-After": "1"})
        try:
            png, _, _ = await asyncio.wrap_future(fut)
        except InputError as exc:
            return error(422, f"cannot show the product: {exc.message}")
        except ShowroomError as exc:  # no OpenGL here
            return error(503, f"thumbnail unavailable: {exc}")
        file.parent.mkdir(parents=True, exist_ok=True)
        tmp = file.with_suffix(".tmp")
        tmp.write_bytes(png)
        tmp.replace(file)
        return Response(png, media_type="image/png", headers=headers)

    @app.get("/api/products/{product_id}/swatches")
    async def swatches(request: Request,
                       product_id: str = PathParam(pattern=PRODUCT_ID, max_length=100)):
        cat = catalogue(request)
        prod = shown_product(cat, product_id, None)
        try:
            items = await run_in_threadpool(product_swatches, cat, prod)
        except InputError as exc:
            raise invalid(("path", "product_id"), exc.message, product_id) from None
        return {"product": prod.id, "swatches": items,
                "note": "sRGB swatches (IEC 61966-2-1) of each colourway's fabric under D65; "
                        "Lab: D65, CIE 1964 10° for dyes, 2° for textures"}

    @app.get("/api/colour")
    async def colour(text: str = Query(..., max_length=200)):
        return await run_in_threadpool(check, ("query", "text"), visitor_colour, text)

    @app.get("/api/colour/photo")
    async def colour_of_photo(photo: str = Query(..., max_length=100)):
        path = check(("query", "photo"), stored_image, photo, ctx.dirs["photos"], "photo")
        out = await run_in_threadpool(check, ("query", "photo"), photo_colour, path)
        return {**out, "name": "photo", "photo": photo}
