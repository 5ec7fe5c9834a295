"""The GLB container (glTF 2.0 §4.4): reading glTF/GLB files, the exporter's document, checks.

Reading goes through pygltflib: :func:`parse_gltf` / :func:`read_gltf` give a
:class:`GltfDocument` (pygltflib's document, the file's own JSON and the container's layout
faults) after the checks of the container that pygltflib does not make (see
:func:`glb_layout`); :func:`buffer_data` and :func:`resolve_uri` read the buffers and refuse URIs
that leave the file's folder.  :class:`Glb` is a glTF document (a plain JSON dict) with one
binary buffer that grows 4-byte aligned, written through pygltflib; :func:`glb_from_file` reads
a glTF/GLB file into one (every buffer view repacked, external buffers and images embedded);
:func:`validate_glb` checks a finished GLB.  Embedded images are decoded and encoded here too.
What goes into the document is :mod:`showroom.io.gltf.write` (a scene) and
:mod:`showroom.io.gltf.export` (colourways).
"""

from __future__ import annotations

import base64
import binascii
import copy
import functools
import json
import struct
import tempfile
import warnings
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ...errors import InputError
from ..codec_errors import drain_oiio_error, oiio_module, open_image
from ..images import Image, write_image
from .references import check_references

__all__ = ["VARIANTS_EXT", "SHEEN_EXT", "TRANSFORM_EXT", "GltfDocument", "glb_layout", "gltf_json",
           "parse_gltf", "read_gltf", "buffer_data", "resolve_uri", "uri_bytes", "validate_glb"]

VARIANTS_EXT = "KHR_materials_variants"
SHEEN_EXT = "KHR_materials_sheen"
TRANSFORM_EXT = "KHR_texture_transform"
# glTF 2.0 §4.4 (GLB): header magic, version, chunk types; chunks 4-byte aligned.
_GLB_MAGIC, _JSON_CHUNK, _BIN_CHUNK = b"glTF", 0x4E4F534A, 0x004E4942
_CHUNK_NAMES = {_JSON_CHUNK: "JSON", _BIN_CHUNK: "BIN"}
# Accessor component types and buffer-view targets (glTF 2.0 §3.6.2, §3.6.1).
_FLOAT, _U16, _U32 = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
_COMPONENT_SIZE = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
_N_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_SIGNATURES = {"image/png": b"\x89PNG\r\n\x1a\n", "image/jpeg": b"\xff\xd8\xff"}
SUFFIX_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


# --- the GLB container ---------------------------------------------------------------------------


def _pad4(n: int) -> int:
    return (4 - n % 4) % 4


class Glb:
    """A glTF document (plain JSON dict) with one binary buffer that grows 4-byte aligned."""

    def __init__(self, doc: dict):
        self.doc = doc
        self.bin = bytearray()

    def _list(self, key: str) -> list:
        return self.doc.setdefault(key, [])

    def add_view(self, data: bytes, target: int | None = None) -> int:
        self.bin += b"\0" * _pad4(len(self.bin))
        view = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        self.bin += data
        self._list("bufferViews").append(view)
        return len(self.doc["bufferViews"]) - 1

    def add_accessor(self, array: np.ndarray, kind: str, target: int | None,
                     min_max: bool = False) -> int:
        ctype = {np.dtype(np.float32): _FLOAT, np.dtype(np.uint16): _U16,
                 np.dtype(np.uint32): _U32}[array.dtype]
        flat = np.ascontiguousarray(array).astype(array.dtype.newbyteorder("<"), copy=False)
        acc = {"bufferView": self.add_view(flat.tobytes(), target), "componentType": ctype,
               "count": int(array.shape[0]), "type": kind}
        if min_max:  # required for POSITION (glTF 2.0 §3.7.2.1), exact float32 values
            acc["min"] = [float(v) for v in array.min(axis=0)]
            acc["max"] = [float(v) for v in array.max(axis=0)]
        self._list("accessors").append(acc)
        return len(self.doc["accessors"]) - 1

    def add_image(self, data: bytes, mime: str, name: str | None = None) -> int:
        image = {"bufferView": self.add_view(data), "mimeType": mime}
        if name:
            image["name"] = name
        self._list("images").append(image)
        return len(self.doc["images"]) - 1

    def add_texture(self, image: int, sampler: int | None = None, name: str | None = None) -> int:
        tex: dict[str, int | str] = {"source": image}
        if sampler is not None:
            tex["sampler"] = sampler
        if name:
            tex["name"] = name
        self._list("textures").append(tex)
        return len(self.doc["textures"]) - 1

    def image_bytes(self, image: int) -> tuple[str, bytes]:
        im = self.doc["images"][image]
        view = self.doc["bufferViews"][im["bufferView"]]
        start = view.get("byteOffset", 0)
        return im.get("mimeType", "image/png"), bytes(self.bin[start:start + view["byteLength"]])

    def to_bytes(self) -> bytes:
        """The GLB container through pygltflib (glTF 2.0 §4.4: header, JSON chunk padded with
        spaces, BIN chunk padded with zeros, both 4-byte aligned)."""
        import warnings

        import pygltflib

        self.bin += b"\0" * _pad4(len(self.bin))
        self.doc["buffers"] = [{"byteLength": len(self.bin)}] if self.bin else []
        with warnings.catch_warnings():  # dataclasses_json on a document without a scene
            warnings.simplefilter("ignore", RuntimeWarning)
            gltf = pygltflib.GLTF2().from_dict(self.doc)
        gltf.asset.generator = self.doc.get("asset", {}).get("generator")  # keep ours (or none)
        if self.bin:
            gltf.set_binary_blob(bytes(self.bin))
        return b"".join(gltf.save_to_bytes())


# --- reading: pygltflib, after the checks of the container it does not make ----------------------


class GltfDocument(NamedTuple):
    """A glTF file as read: ``gltf``, pygltflib's document (``gltf.binary_blob()`` is a GLB's
    BIN chunk); ``json``, the file's own JSON as it is written (pygltflib fills in defaults and
    drops what glTF does not define); ``layout``, faults of a GLB container that still read
    (:func:`glb_layout`; :func:`validate_glb` reports them, loading goes on)."""

    gltf: Any
    json: dict
    layout: tuple[str, ...] = ()


def glb_layout(data: bytes, path: Path | str | None = None) -> tuple[bytes, list[str]]:
    """The JSON chunk of a GLB and the faults of its layout that still read (a header length
    short of the data, lengths that are not multiples of 4, the BIN chunk out of place), after
    checking the header and the chunk table (glTF 2.0 §4.4).  :class:`InputError` for a file
    that cannot be read as it stands."""
    # pygltflib's load_from_bytes trusts the header: another version than 2 only warns, a length
    # past the data fails in struct ("unpack requires a buffer"), a chunk cut short is read short
    # without a word, a BIN chunk first fails on None and a file without a JSON chunk gives None.
    # So the 12-byte header and the 8-byte chunk headers are checked here first, walked as
    # pygltflib (and three.js) walk them: each chunk straight after the previous one's data.
    if len(data) < 12:
        raise InputError(f"truncated GLB: {len(data)} bytes, less than the 12-byte GLB header",
                         path)
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    if magic != _GLB_MAGIC:
        raise InputError("not a GLB file: it does not start with the binary glTF magic 'glTF'",
                         path)
    if version != 2:
        raise InputError(f"GLB version {version}; only glTF 2.0 (GLB version 2) is read", path)
    if length > len(data):
        raise InputError(f"truncated GLB: its header gives {length} bytes, the file has "
                         f"{len(data)}", path)
    faults = []
    if length < len(data):
        faults.append(f"the header gives {length} bytes but the file has {len(data)}")
    if length % 4:
        faults.append(f"the file length {length} is not a multiple of 4")
    chunks, off = [], 12
    while off < length:
        if off + 8 > length:
            raise InputError(f"truncated GLB: the chunk header at byte {off} is cut short", path)
        n, kind = struct.unpack_from("<II", data, off)
        name = _CHUNK_NAMES.get(kind, f"0x{kind:08x}")
        if off + 8 + n > length:
            raise InputError(f"truncated GLB: its {name} chunk at byte {off} gives {n} bytes, "
                             f"{length - off - 8} are left", path)
        if n % 4:
            faults.append(f"the {name} chunk length {n} is not a multiple of 4")
        chunks.append((kind, off + 8, n))
        off += 8 + n
    kinds = [c[0] for c in chunks]
    if not kinds:
        raise InputError("the GLB has no chunks (no JSON chunk)", path)
    if kinds[0] != _JSON_CHUNK:
        raise InputError("the GLB's first chunk is not its JSON (glTF 2.0 §4.4.3)", path)
    if kinds.count(_JSON_CHUNK) > 1 or kinds.count(_BIN_CHUNK) > 1:
        raise InputError("the GLB has more than one JSON or BIN chunk (glTF 2.0 §4.4.3)", path)
    if _BIN_CHUNK in kinds and kinds.index(_BIN_CHUNK) != 1:
        faults.append("the BIN chunk is not the second chunk")
    _, start, n = chunks[0]
    return data[start:start + n], faults


def gltf_json(text: bytes, path: Path | str | None = None) -> dict:
    """A glTF file's own JSON (a GLB's JSON chunk): UTF-8, an object, ``asset.version`` 2.0;
    :class:`InputError` with a one-line reason otherwise."""
    # Read here as well as by pygltflib (a fraction of a millisecond against its tens): for
    # one-line reasons where pygltflib raises AttributeError on a JSON that is not an object,
    # and because pygltflib fills in a missing ``asset`` (required, glTF 2.0 §5.2) with its own
    # version "2.0".
    try:
        doc = json.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError("the glTF JSON is not UTF-8 text", path) from None
    except RecursionError:
        raise InputError("the glTF JSON is nested too deeply to read (a glTF needs fewer than "
                         "10 levels)", path) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"the glTF JSON does not parse ({exc})", path) from None
    if not isinstance(doc, dict):
        raise InputError("the glTF JSON is not an object", path)
    asset = doc.get("asset")
    if not isinstance(asset, dict) or str(asset.get("version", "")) != "2.0":
        raise InputError("not a glTF 2.0 file (asset.version is not 2.0)", path)
    return doc


def parse_gltf(data: bytes, path: Path | str | None = None) -> GltfDocument:
    """A glTF (JSON) or GLB file's bytes read through pygltflib, after :func:`glb_layout` and a
    look at the JSON; a GLB by its magic (or a ``.glb`` name).  :class:`InputError` (naming
    ``path``) for a file that is not a readable glTF 2.0."""
    import pygltflib

    binary = data[:4] == _GLB_MAGIC or Path(str(path or "")).suffix.lower() == ".glb"
    if binary:
        text, layout = glb_layout(data, path)
    else:
        text, layout = data, []
    doc = gltf_json(text, path)
    check_references(doc, path)  # before pygltflib: it reads a negative index as it stands
    try:
        with warnings.catch_warnings():
            # pygltflib warns of chunks of unknown types (to be ignored, glTF 2.0 §4.4.3.1) and
            # dataclasses_json of required properties it defaults; neither stops the reading.
            warnings.simplefilter("ignore")
            gltf = (pygltflib.GLTF2.load_from_bytes(data) if binary
                    else pygltflib.GLTF2.gltf_from_json(text.decode("utf-8")))
    except Exception as exc:  # noqa: BLE001 - dataclasses_json raises ValueError, TypeError,
        # KeyError or AttributeError where a value has the wrong type
        raise InputError(f"not a glTF 2.0 document that pygltflib reads ({type(exc).__name__}: "
                         f"{exc})", path) from None
    return GltfDocument(gltf, doc, tuple(layout))


def read_gltf(path: str | Path) -> GltfDocument:
    """:func:`parse_gltf` of a file.  pygltflib's document is cached by path, modification time
    and size and shared (never modify it); ``json`` is the caller's own copy."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such glTF/GLB file", path)
    st = path.stat()
    try:
        read = _read_cached(str(path.resolve()), st.st_mtime_ns, st.st_size)
    except InputError as exc:
        raise InputError(exc.message, path) from None
    return read._replace(json=copy.deepcopy(read.json))


# pygltflib decodes through dataclasses_json at 1-7 ms a JSON object (a GLB of 1000 meshes takes
# seconds: benchmarks/bench_glb_read.py); an export reads its source twice (the document to
# extend, then its parts through load_gltf), so the decoded document is kept for a few files.
@functools.lru_cache(maxsize=4)
def _read_cached(path_str: str, mtime_ns: int, size: int) -> GltfDocument:
    return parse_gltf(Path(path_str).read_bytes(), path_str)


def resolve_uri(path: Path, uri: str, what: str) -> Path:
    """A relative URI resolved in the glTF file's own folder; one that leaves it is refused
    (pygltflib would open it: it joins a buffer's URI to the folder as it stands)."""
    from urllib.parse import unquote

    base = path.parent.resolve()
    f = (base / unquote(uri)).resolve()
    if base != f and base not in f.parents:
        raise InputError(f"{what} URI {uri!r} points outside the file's folder", path)
    return f


def _data_uri(uri: str, path: Path, what: str) -> bytes:
    # Our own: pygltflib's decode_data_uri reads only "data:application/octet-stream;base64,".
    try:
        return base64.b64decode(uri.partition(",")[2])
    except (binascii.Error, ValueError):
        raise InputError(f"{what}: its data: URI is not base64", path) from None


def uri_bytes(path: Path, uri: str, what: str) -> bytes:
    """The bytes of a ``data:`` URI or of a file in the glTF file's own folder."""
    if uri.startswith("data:"):
        return _data_uri(uri, path, what)
    f = resolve_uri(path, uri, what)
    if not f.is_file():
        raise InputError(f"{what} file {uri!r} is missing", path)
    return f.read_bytes()


def buffer_data(gltf, path: Path) -> list[bytes]:
    """Each buffer's bytes, of pygltflib's document ``gltf`` read from ``path``: the GLB's BIN
    chunk (buffer 0 without a URI, glTF 2.0 §4.4.3.3), a ``data:`` URI or a file beside it."""
    out = []
    for i, buf in enumerate(gltf.buffers):
        if buf.uri is None:
            blob = gltf.binary_blob() if i == 0 else None
            if blob is None:
                raise InputError(f"buffer {i} has no data", path)
            out.append(bytes(blob))
        else:
            out.append(uri_bytes(path, buf.uri, f"buffer {i}"))
    return out


def glb_from_file(path: Path) -> Glb:
    """The file's document with every buffer view copied, 4-byte aligned, into one new buffer
    and every image embedded (external files only from the file's own folder).  The document is
    the file's JSON as written (pygltflib's defaults are filled in once, on writing)."""
    read = read_gltf(path)
    doc = read.json
    buffers = buffer_data(read.gltf, path)
    glb = Glb({k: v for k, v in doc.items() if k not in ("buffers", "bufferViews")})
    glb.doc["bufferViews"] = []
    for i, view in enumerate(read.gltf.bufferViews):
        b = view.buffer
        data = buffers[b] if isinstance(b, int) and 0 <= b < len(buffers) else None
        start, n = view.byteOffset or 0, view.byteLength or 0
        if data is None or start < 0 or start + n > len(data):
            raise InputError(f"buffer view {i} lies outside its buffer", path)
        glb.bin += b"\0" * _pad4(len(glb.bin))
        new = dict(doc["bufferViews"][i])
        new.update(buffer=0, byteOffset=len(glb.bin))
        glb.bin += data[start:start + n]
        glb.doc["bufferViews"].append(new)
    for i, im in enumerate(glb.doc.get("images", [])):
        if "uri" in im:
            uri = im.pop("uri")
            mime = im.get("mimeType") or (uri[5:].split(";")[0] if uri.startswith("data:")
                                          else SUFFIX_MIME.get(Path(uri).suffix.lower(), ""))
            im.update(mimeType=mime or "image/png",
                      bufferView=glb.add_view(uri_bytes(path, uri, f"image {i}")))
    return glb


# --- images --------------------------------------------------------------------------------------


def decode_file(path: Path, what: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Stored values in [0, 1] ``(H, W, 3)`` (grey expanded) and alpha ``(H, W, 1)`` or None."""
    oiio = oiio_module()
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # alpha as stored, not premultiplied
    inp = open_image(path, config, label=what)
    if inp is None:
        raise InputError(f"{what}: cannot decode the image ({drain_oiio_error()})")
    try:
        n = inp.spec().nchannels
        pixels = inp.read_image(0, 0, 0, n, "float")
    finally:
        inp.close()
        drain_oiio_error()
    if pixels is None:
        raise InputError(f"{what}: cannot decode the image")
    a = np.asarray(pixels, dtype=np.float64).reshape(pixels.shape[0], pixels.shape[1], -1)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what}: the image holds NaN or infinite values")
    colour = a[..., :3] if a.shape[-1] >= 3 else np.repeat(a[..., :1], 3, axis=-1)
    alpha = a[..., 3:4] if a.shape[-1] == 4 else (a[..., 1:2] if a.shape[-1] == 2 else None)
    return colour, alpha


def decode_image(data: bytes, mime: str, what: str) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`decode_file` of embedded image bytes."""
    suffix = {"image/jpeg": ".jpg"}.get(mime, ".png")
    with tempfile.TemporaryDirectory() as folder:
        f = Path(folder) / f"image{suffix}"
        f.write_bytes(data)
        return decode_file(f, what)


def encode_png(encoded: np.ndarray, alpha: np.ndarray | None = None) -> tuple[bytes, int]:
    """8-bit sRGB PNG bytes of encoded values in [0, 1], and the pixels clipped on writing."""
    image = Image(np.asarray(encoded, dtype=np.float64), "srgb", False,
                  extra=alpha, extra_names=("A",) if alpha is not None else ())
    with tempfile.TemporaryDirectory() as folder:
        f = Path(folder) / "texture.png"
        clipped = write_image(f, image, bit_depth="uint8")
        return f.read_bytes(), clipped


# --- extensions and bounds -----------------------------------------------------------------------


def declare_extensions(doc: dict) -> None:
    """extensionsUsed = every extension the document uses, plus those it already listed."""
    found: set[str] = set()

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if k == "extensions" and isinstance(v, dict):
                    found.update(v)
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk({k: v for k, v in doc.items() if k not in ("extensionsUsed", "extensionsRequired")})
    doc["extensionsUsed"] = sorted(found | set(doc.get("extensionsUsed", [])))
    if not doc.get("extensionsRequired"):
        doc.pop("extensionsRequired", None)


def fix_position_bounds(glb: Glb) -> None:
    """POSITION accessors without min/max (required, glTF 2.0 §3.7.2.1) get them."""
    doc = glb.doc
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            i = prim.get("attributes", {}).get("POSITION")
            if i is None or ("min" in doc["accessors"][i] and "max" in doc["accessors"][i]):
                continue
            values = _accessor_values(doc, bytes(glb.bin), i)
            if values is not None and len(values):
                doc["accessors"][i].update(min=values.min(0).tolist(), max=values.max(0).tolist())



# --- checks --------------------------------------------------------------------------------------


def _pygltflib_problems(gltf) -> list[str]:
    """What ``pygltflib.validator`` finds (each of its checks stops at the first fault)."""
    from pygltflib import validator

    with warnings.catch_warnings():  # it announces itself as provisional on every call
        warnings.simplefilter("ignore")
        return [f"{type(e).__name__}: {e}" for e in validator.validate(gltf, warning=True)]


def _accessor_values(doc: dict, blob: bytes, index: int) -> np.ndarray | None:
    acc = doc["accessors"][index]
    if "bufferView" not in acc or acc.get("componentType") != _FLOAT:
        return None
    view = doc["bufferViews"][acc["bufferView"]]
    n = _N_COMPONENTS[acc["type"]]
    stride = view.get("byteStride") or 4 * n
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    raw = np.frombuffer(blob, np.uint8, count=stride * (acc["count"] - 1) + 4 * n, offset=start)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(acc["count"], 4 * n), strides=(stride, 1))
    return np.ascontiguousarray(rows).view("<f4").reshape(acc["count"], n).astype(np.float64)


def _buffer_problems(doc: dict, blob: bytes) -> list[str]:
    """The binary buffer's length; buffer views inside it and 4-byte aligned."""
    problems = []
    buffers = doc.get("buffers", [])
    if buffers and buffers[0].get("byteLength", -1) > len(blob):
        problems.append("buffers[0].byteLength exceeds the BIN chunk")
    for i, v in enumerate(doc.get("bufferViews", [])):
        off, n = v.get("byteOffset", 0), v.get("byteLength", 0)
        if v.get("buffer") != 0 or not buffers or "uri" in buffers[0]:
            problems.append(f"bufferViews[{i}]: not in the GLB's binary buffer")
        if off % 4:
            problems.append(f"bufferViews[{i}]: byteOffset {off} is not a multiple of 4")
        if off + n > len(blob):
            problems.append(f"bufferViews[{i}]: ends past the buffer")
    return problems


def _accessor_problems(doc: dict) -> list[str]:
    """Accessors of known types, aligned to their component size and inside their views."""
    problems = []
    views = doc.get("bufferViews", [])
    for i, a in enumerate(doc.get("accessors", [])):
        size = _COMPONENT_SIZE.get(a.get("componentType"))
        n = _N_COMPONENTS.get(a.get("type"))
        if size is None or n is None:
            problems.append(f"accessors[{i}]: unknown componentType or type")
            continue
        if "bufferView" not in a:
            continue
        if not 0 <= a["bufferView"] < len(views):
            problems.append(f"accessors[{i}]: bufferView out of range")
            continue
        v = views[a["bufferView"]]
        off = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = v.get("byteStride") or size * n
        if off % size:
            problems.append(f"accessors[{i}]: offset {off} not aligned to its component size")
        if a.get("byteOffset", 0) + stride * (a["count"] - 1) + size * n > v.get("byteLength", 0):
            problems.append(f"accessors[{i}]: reads past its buffer view")
    return problems


def _position_problems(doc: dict, blob: bytes, prim: dict, where: str) -> list[str]:
    """A primitive's POSITION accessor carries min/max, equal to its data (glTF 2.0 §3.7.2.1)."""
    accessors = doc.get("accessors", [])
    pos = prim.get("attributes", {}).get("POSITION")
    if pos is None or not 0 <= pos < len(accessors):
        return []
    a = accessors[pos]
    if "min" not in a or "max" not in a:
        return [f"{where}: POSITION accessor without min/max"]
    try:
        values = _accessor_values(doc, blob, pos)
    except (ValueError, KeyError):  # out of range: reported with the accessors
        values = None
    if values is not None and not (
            np.allclose(values.min(0), a["min"], rtol=1e-6, atol=1e-7)
            and np.allclose(values.max(0), a["max"], rtol=1e-6, atol=1e-7)):
        return [f"{where}: POSITION min/max differ from the data"]
    return []


def _primitive_problems(doc: dict, blob: bytes) -> list[str]:
    """Every primitive's POSITION bounds, material and KHR_materials_variants mappings in range."""
    problems = []
    n_materials = len(doc.get("materials", []))
    n_var = len(doc.get("extensions", {}).get(VARIANTS_EXT, {}).get("variants", []))
    for mi, mesh in enumerate(doc.get("meshes", [])):
        for pj, prim in enumerate(mesh.get("primitives", [])):
            where = f"meshes[{mi}].primitives[{pj}]"
            problems += _position_problems(doc, blob, prim, where)
            if "material" in prim and not 0 <= prim["material"] < n_materials:
                problems.append(f"{where}: material out of range")
            seen: set[int] = set()
            for e in (prim.get("extensions") or {}).get(VARIANTS_EXT, {}).get("mappings", []):
                if not 0 <= e.get("material", -1) < n_materials:
                    problems.append(f"{where}: a variant mapping's material is out of range")
                for var in e.get("variants", []):
                    if not 0 <= var < n_var or var in seen:
                        problems.append(f"{where}: variant {var} out of range or mapped twice")
                    seen.add(var)
    names = [v.get("name") for v in doc.get("extensions", {}).get(VARIANTS_EXT, {}).get(
        "variants", [])]
    if len(set(names)) != len(names) or not all(names):
        problems.append("KHR_materials_variants: variant names must be present and unique")
    return problems


def _image_problems(doc: dict, blob: bytes) -> list[str]:
    """Embedded images with their MIME type's signature; texture sources in range."""
    problems = []
    views = doc.get("bufferViews", [])
    images = doc.get("images", [])
    for i, im in enumerate(images):
        if "bufferView" in im:
            v = views[im["bufferView"]] if 0 <= im["bufferView"] < len(views) else None
            sig = _SIGNATURES.get(im.get("mimeType"))
            head = blob[v.get("byteOffset", 0):v.get("byteOffset", 0) + 8] if v else b""
            if sig is None or not head.startswith(sig):
                problems.append(f"images[{i}]: not a {im.get('mimeType')} image")
    for i, t in enumerate(doc.get("textures", [])):
        if "source" in t and not 0 <= t["source"] < len(images):
            problems.append(f"textures[{i}]: source out of range")
    return problems


def _material_problems(doc: dict) -> list[str]:
    """Every ``…Texture`` index of a material (extensions included) in range; base colour 0–1."""
    problems: list[str] = []
    n_textures = len(doc.get("textures", []))

    def texture_refs(node, where):
        if isinstance(node, dict):
            for k, v in node.items():
                if k.endswith("Texture") and isinstance(v, dict) and "index" in v:
                    if not 0 <= v["index"] < n_textures:
                        problems.append(f"{where}.{k}: texture index out of range")
                texture_refs(v, where)
        elif isinstance(node, list):
            for v in node:
                texture_refs(v, where)

    for i, m in enumerate(doc.get("materials", [])):
        texture_refs(m, f"materials[{i}]")
        factor = m.get("pbrMetallicRoughness", {}).get("baseColorFactor", [1, 1, 1, 1])
        if len(factor) != 4 or not all(0 <= f <= 1 for f in factor):
            problems.append(f"materials[{i}]: baseColorFactor outside 0-1")
    return problems


def _extension_problems(doc: dict) -> list[str]:
    """extensionsUsed lists every extension the document uses; extensionsRequired ⊆ it."""
    problems = []
    before = list(dict.fromkeys(doc.get("extensionsUsed", [])))
    copy_doc = {k: v for k, v in doc.items() if k not in ("extensionsUsed", "extensionsRequired")}
    declare_extensions(copy_doc)
    missing = sorted(set(copy_doc["extensionsUsed"]) - set(before))
    if missing:
        problems.append(f"extensionsUsed does not list {', '.join(missing)}")
    if set(doc.get("extensionsRequired", [])) - set(before):
        problems.append("extensionsRequired lists an extension extensionsUsed does not")
    return problems


def validate_glb(data: bytes) -> list[str]:
    """Structural checks of a GLB (glTF 2.0 §4.4 and §3.6–3.9; KHR_materials_variants): it
    reads through pygltflib (:func:`parse_gltf`), container and chunk alignment, pygltflib's
    own checks (``pygltflib.validator``: component types, min/max lengths, primitive modes,
    buffer-view strides and targets), buffer views 4-byte aligned inside the buffer, accessors
    aligned and inside their views, POSITION min/max present and equal to the data, every index
    to images, textures, materials and variants in range, embedded images with a PNG/JPEG
    signature, extensionsUsed listing every extension used.  Returns the problems found (empty:
    none).  This is not the Khronos glTF validator."""
    if data[:4] != _GLB_MAGIC:
        return ["container: not a GLB file: it does not start with the binary glTF magic 'glTF'"]
    try:
        read = parse_gltf(data, None)
    except InputError as exc:
        return [f"unreadable: {exc.message}"]
    problems = [f"container: {fault}" for fault in read.layout]
    problems += [f"pygltflib: {p}" for p in _pygltflib_problems(read.gltf)]
    doc, blob = read.json, bytes(read.gltf.binary_blob() or b"")
    return (problems + _buffer_problems(doc, blob) + _accessor_problems(doc)
            + _primitive_problems(doc, blob) + _image_problems(doc, blob)
            + _material_problems(doc) + _extension_problems(doc))
