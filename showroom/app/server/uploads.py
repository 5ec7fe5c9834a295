"""Uploads: spectral power distributions (CSV or CGATS), GLB products, fabric photographs and
region masks.

Every upload is limited in size (:data:`SPD_LIMIT`, :data:`GLB_LIMIT`), checked by its content
(not its name or declared type) and stored under the data directory with a generated name
(``<uuid>.csv``, ``<uuid>.glb``), a ``.json`` beside it keeping a display name cleaned from the
client's file name.  No text from the client becomes part of a path.

* An SPD must read as numbers: ``wavelength,value`` rows or a CGATS spectral table
  (:func:`~showroom.io.spectra.read_spectra`), wavelengths increasing and plausible (200–1100
  nm), values finite and non-negative, at least 3 samples in 360–830 nm (the rest is dropped,
  as for colour-science's tables) and some power the eye sees; it is stored re-written as a
  plain ``wavelength,value`` CSV of the numbers kept.
* A GLB must be a well-formed binary glTF container (glTF 2.0 §4.4: magic ``glTF``, version 2,
  the file's length, the JSON chunk first, chunks inside the file and 4-byte aligned) that
  pygltflib reads; its buffers and images must be inside the file (no ``uri`` but
  ``data:`` ones: a model may not make the server read other files); and it must load through
  :func:`~showroom.io.gltf.read.load_gltf` with at least one triangle mesh; its JSON may nest at
  most :data:`MAX_JSON_DEPTH` levels.
* A photograph must be PNG, JPEG or TIFF by its signature, 8–8192 pixels a side by its header
  (checked before any pixel is decoded) and decode in full; a region mask the same, PNG only
  (:func:`store_image`).
"""

from __future__ import annotations

import json
import os
import re
import time
import uuid
from pathlib import Path

import numpy as np

from ...colour.spectra import luminance_weighted_mean
from ...errors import InputError
from ...io.gltf.container import glb_layout, gltf_json
from ...io.gltf.read import load_gltf
from ...io.images import read_image, read_image_size
from ...io.spectra import read_spectra
from ...model.spectrum import VISIBLE_NM, Spectrum

__all__ = ["SPD_LIMIT", "GLB_LIMIT", "PHOTO_LIMIT", "MASK_LIMIT", "clean_name", "store_spd",
           "store_glb", "check_glb_header", "json_depth", "store_image", "stored_image"]

SPD_LIMIT = 1 << 20  # 1 MiB
GLB_LIMIT = 20 << 20  # 20 MiB
# Wavelengths an SPD file may carry (ultraviolet to near infrared); kept: 360–830 nm.
_NM_SANE = (200.0, 1100.0)


def clean_name(filename: str | None, fallback: str) -> str:
    """A display name from a client's file name: its last path component, printable characters
    only, at most 80 of them.  For display; never used as a path."""
    text = str(filename or "")
    text = re.split(r"[\\/]", text)[-1]
    text = "".join(ch for ch in text if ch.isprintable() and ch not in "<>\"'`")
    text = text.strip().lstrip(".") or fallback
    return text[:80]


def _stage(folder: Path, suffix: str, data: bytes) -> tuple[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    hexid = uuid.uuid4().hex
    tmp = folder / f".{hexid}.partial{suffix}"
    tmp.write_bytes(data)
    return hexid, tmp


def store_spd(data: bytes, filename: str | None, folder: Path) -> dict:
    """Check an uploaded SPD and store it (module docstring); returns its description with
    ``id`` = ``upload:<hex>`` (the illuminant to ask for).  :class:`InputError` when it is not
    an SPD."""
    if len(data) > SPD_LIMIT:
        raise InputError(f"the SPD is {len(data)} bytes; at most {SPD_LIMIT} are accepted")
    if not data.strip():
        raise InputError("the SPD file is empty")
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("the SPD is not a text file (CSV of wavelength,value or CGATS)") \
            from None
    folder = Path(folder)
    hexid, tmp = _stage(folder, ".csv", data)
    try:
        wl, values = _parse_spd(tmp)
        if wl.size < 3:
            raise InputError("an SPD needs at least 3 samples")
        if not (np.all(np.isfinite(wl)) and np.all(np.isfinite(values))):
            raise InputError("the SPD contains NaN or infinite values")
        if np.any(np.diff(wl) <= 0):
            raise InputError("the SPD's wavelengths must increase strictly")
        if wl[0] < _NM_SANE[0] or wl[-1] > _NM_SANE[1]:
            raise InputError(f"wavelengths {wl[0]:g}-{wl[-1]:g} do not look like nanometres "
                             f"of light ({_NM_SANE[0]:g}-{_NM_SANE[1]:g} nm)")
        if np.any(values < 0):
            raise InputError("the SPD's power must not be negative")
        keep = (wl >= VISIBLE_NM[0]) & (wl <= VISIBLE_NM[1])
        if keep.sum() < 3:
            raise InputError("the SPD has fewer than 3 samples in 360-830 nm")
        trimmed = bool(not keep.all())
        wl, values = wl[keep], values[keep]
        spectrum = Spectrum(wl, values, name="upload")
        if not luminance_weighted_mean(spectrum) > 0:
            raise InputError("the SPD has no power the eye sees (360-830 nm)")
        lines = ["wavelength_nm,relative_power"] + [f"{w:.6g},{v:.8g}" for w, v in
                                                     zip(wl, values)]
        tmp.write_text("\n".join(lines) + "\n")
        display = clean_name(filename, "SPD")
        meta = {"name": display, "uploaded": time.time(), "samples": int(wl.size),
                "range_nm": [float(wl[0]), float(wl[-1])], "trimmed_to_360_830": trimmed}
        (folder / f"{hexid}.json").write_text(json.dumps(meta))
        os.replace(tmp, folder / f"{hexid}.csv")
    finally:
        tmp.unlink(missing_ok=True)
    return {"id": f"upload:{hexid}", "label": f"uploaded SPD: {display}", **meta}


def _parse_spd(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(wavelengths, values)`` of a CGATS spectral file (its first sample, through
    :func:`~showroom.io.spectra.read_spectra`) or of ``wavelength,value`` rows (comma,
    semicolon, tab or space separated; header and ``#`` comment lines before the data)."""
    text = path.read_text(encoding="utf-8-sig")
    if "BEGIN_DATA_FORMAT" in text.upper():
        try:
            _, sd = read_spectra(path)[0]
        except InputError as exc:
            raise InputError(exc.message) from None  # without the staging file's name
        return np.asarray(sd.wavelengths, float), np.asarray(sd.values, float)
    rows = []
    for i, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c for c in re.split(r"[,;\t ]+", line) if c]
        try:
            rows.append((float(cells[0]), float(cells[1])))
        except (ValueError, IndexError):
            if rows:
                raise InputError(f"line {i}: expected wavelength,value") from None
            continue  # a header line
    if not rows:
        raise InputError("no wavelength,value rows found (CSV of nm and power, or CGATS)")
    wl, v = (np.asarray(c, dtype=np.float64) for c in zip(*rows))
    return wl, v


# Nesting of arrays and objects a GLB's JSON may have: glTF's own schema needs fewer than 10;
# ``extras`` may add some.  Far deeper documents exhaust the parser's recursion.
MAX_JSON_DEPTH = 64
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


def json_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in JSON ``text`` (brackets inside strings not
    counted), without parsing it."""
    bare = _JSON_STRING.sub("", text).encode("utf-8", "replace")
    if not bare:
        return 0
    b = np.frombuffer(bare, dtype=np.uint8)
    step = np.isin(b, (0x5B, 0x7B)).astype(np.int32) - np.isin(b, (0x5D, 0x7D)).astype(np.int32)
    return int(max(np.cumsum(step).max(), 0))


def check_glb_header(data: bytes) -> dict:
    """The JSON of a GLB after checking its container and its JSON (module docstring;
    :func:`~showroom.io.gltf.container.glb_layout`, :func:`~showroom.io.gltf.container.gltf_json`)."""
    chunk, faults = glb_layout(data)
    if faults:  # what a file on disk may have and still load; an upload must be well formed
        raise InputError(f"the GLB's container is malformed: {faults[0]}")
    try:
        text = chunk.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("the GLB's JSON chunk is not UTF-8 text") from None
    depth = json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise InputError(f"the GLB's JSON is nested {depth} levels deep; at most "
                         f"{MAX_JSON_DEPTH} are accepted (a glTF needs fewer than 10)")
    doc = gltf_json(chunk)  # pygltflib reads it once, in load_gltf (store_glb)
    for key in ("buffers", "images"):
        for i, item in enumerate(doc.get(key) or []):
            uri = item.get("uri") if isinstance(item, dict) else None
            if uri is not None and not str(uri).startswith("data:"):
                raise InputError(f"{key}[{i}] refers to an outside file ({str(uri)[:40]!r}); "
                                 "upload a self-contained GLB")
    return doc


def store_glb(data: bytes, filename: str | None, folder: Path) -> dict:
    """Check an uploaded GLB and store it as a product (module docstring); returns
    ``{"hex", "name", ...}``.  :class:`InputError` when it is not a usable GLB."""
    if len(data) > GLB_LIMIT:
        raise InputError(f"the GLB is {len(data)} bytes; at most {GLB_LIMIT} are accepted")
    check_glb_header(data)
    folder = Path(folder)
    hexid, tmp = _stage(folder, ".glb", data)
    try:
        try:
            asset = load_gltf(tmp)
        except InputError as exc:
            raise InputError(f"the GLB does not load: {exc.message}") from None
        except Exception as exc:  # noqa: BLE001 - pygltflib raises many kinds on bad files
            raise InputError(f"the GLB does not load ({type(exc).__name__})") from None
        if not asset.parts:
            raise InputError("the GLB has no triangle meshes to show")
        display = clean_name(filename, "uploaded GLB")
        meta = {"name": display, "uploaded": time.time(), "parts": len(asset.parts),
                "variants": list(asset.variants)}
        (folder / f"{hexid}.json").write_text(json.dumps(meta))  # before the catalogue sees it
        os.replace(tmp, folder / f"{hexid}.glb")
    finally:
        tmp.unlink(missing_ok=True)
    return {"hex": hexid, **meta}


# --- fabric photographs and region masks ---------------------------------------------------------

PHOTO_LIMIT = 20 << 20  # 20 MiB
MASK_LIMIT = 4 << 20
MAX_PHOTO_SIDE = 8192
_IMAGE_MAGIC = {b"\x89PNG\r\n\x1a\n": ".png", b"\xff\xd8\xff": ".jpg", b"II*\x00": ".tif",
                b"MM\x00*": ".tif"}


def _image_kind(data: bytes, allowed: tuple[str, ...]) -> str:
    for magic, suffix in _IMAGE_MAGIC.items():
        if data.startswith(magic) and suffix in allowed:
            return suffix
    names = {".png": "PNG", ".jpg": "JPEG", ".tif": "TIFF"}
    raise InputError(f"not a {' / '.join(names[a] for a in allowed)} image (checked by its "
                     "content, not its name)")


def store_image(data: bytes, filename: str | None, folder: Path, *, what: str = "photo",
                allowed=(".png", ".jpg", ".tif"), limit: int = PHOTO_LIMIT) -> dict:
    """Check an uploaded image (a fabric photograph: PNG, JPEG or TIFF; a region mask: PNG)
    by its content — its signature, its header's sides (at most :data:`MAX_PHOTO_SIDE` pixels,
    checked before any pixel is decoded), then a full decode (:func:`~showroom.io.images.
    read_image`) — and store it as
    ``<uuid><suffix>``; returns ``{"id": "<what>:<hex>", "width", "height", ...}``."""
    if len(data) > limit:
        raise InputError(f"the {what} is {len(data)} bytes; at most {limit} are accepted")
    if not data:
        raise InputError(f"the {what} is empty")
    suffix = _image_kind(data, tuple(allowed))
    folder = Path(folder)
    hexid, tmp = _stage(folder, suffix, data)
    try:
        try:  # the sides from the header first: a small file may claim gigapixels
            w, h = read_image_size(tmp)
        except InputError as exc:
            raise InputError(f"the {what} does not decode: {exc.message}") from None
        if min(h, w) < 8 or max(h, w) > MAX_PHOTO_SIDE:
            raise InputError(f"the {what} is {w} × {h} pixels; each side must lie in 8-"
                             f"{MAX_PHOTO_SIDE}")
        try:
            read_image(tmp)
        except InputError as exc:
            raise InputError(f"the {what} does not decode: {exc.message}") from None
        display = clean_name(filename, what)
        meta = {"name": display, "uploaded": time.time(), "width": int(w), "height": int(h),
                "suffix": suffix}
        (folder / f"{hexid}.json").write_text(json.dumps(meta))
        os.replace(tmp, folder / f"{hexid}{suffix}")
    finally:
        tmp.unlink(missing_ok=True)
    return {"id": f"{what}:{hexid}", **meta}


def stored_image(ref: str, folder: Path, what: str) -> Path:
    """The file of an uploaded image named ``<what>:<hex>`` (:func:`store_image`), or an
    :class:`InputError`; the client's text never becomes a path itself."""
    m = re.fullmatch(rf"{re.escape(what)}:([0-9a-f]{{32}})", str(ref or ""))
    if m is None:
        raise InputError(f"expected an uploaded {what} ('{what}:' and 32 hex digits)")
    try:
        meta = json.loads((Path(folder) / f"{m.group(1)}.json").read_text())
        path = Path(folder) / f"{m.group(1)}{meta['suffix']}"
    except (OSError, ValueError, KeyError):
        raise InputError(f"no uploaded {what} {ref!r}; upload it again") from None
    if meta.get("suffix") not in (".png", ".jpg", ".tif") or not path.is_file():
        raise InputError(f"no uploaded {what} {ref!r}; upload it again")
    return path
