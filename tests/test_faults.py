"""The fault table: hostile or broken inputs, what each must give, what it gives.

Each row is (case, expected) and the test checks what is seen.  Inputs are made in the test and
are small: a decompression bomb is a PNG header claiming 12000 x 12000 pixels over a 64 KiB body
(no pixel is ever decoded, so the body need not even be valid deflate); a file name that is not
UTF-8 is ``os.fsencode`` bytes.

| case                                         | expected                                       |
|----------------------------------------------|------------------------------------------------|
| PNG header claims 144 Mpix (read_image)      | one line naming the file and the pixel limit   |
| the same, read as a mask                     | the same                                       |
| 64 x 64 PNG with SHOWROOM_MAX_PIXELS=1000    | refused: the limit is configurable             |
| SHOWROOM_MAX_PIXELS=abc                      | one line naming the variable                   |
| upload: a 9000 x 9000 photo / mask header    | 422 "9000 × 9000 pixels" before any decode     |
| lone surrogate in /api/jobs, dress, room     | 422 naming the field, never 500                |
| non-UTF-8 name: analyse, compare, mask, regions, recolour, separate, transfer, illuminant apply, export, product (GLB, --photo) | exit 2, one line, the name with \\xe9, no trace; nothing written |
| non-UTF-8 output name                        | refused before any work                        |
| glTF image data: URI of garbage              | error names the glTF; nothing left in the cache|
| the same, for the product's regions          | the error names the glTF, not a temporary file |
| showroom.recolour of a constant image file   | the error names the file                       |
"""

from __future__ import annotations

import base64
import json
import os
import struct
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from showroom.errors import InputError
from showroom.io.images import read_image, read_mask, write_image

ROOT = Path(__file__).resolve().parents[1]


def _chunk(kind: bytes, data: bytes) -> bytes:
    """A PNG chunk: length, type, data, CRC-32 of type and data (PNG spec §5.3)."""
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))


def bomb_png(width: int, height: int, body: int = 64 << 10) -> bytes:
    """A PNG whose IHDR claims ``width`` x ``height`` RGB 8-bit over ``body`` bytes of IDAT."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    idat = np.random.default_rng(7).integers(0, 256, body, dtype=np.uint8).tobytes()
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", idat)
            + _chunk(b"IEND", b""))


def textured(path: Path, size: int = 64) -> Path:
    write_image(path, np.random.default_rng(3).random((size, size, 3)))
    return path


@pytest.fixture(autouse=True)
def _default_limit(monkeypatch):
    monkeypatch.delenv("SHOWROOM_MAX_PIXELS", raising=False)


# --- decompression bombs -------------------------------------------------------------------------

BOMB_CASES = {
    "image": (read_image, "12000x12000 image (144,000,000 pixels)"),
    "mask": (read_mask, "12000x12000 image (144,000,000 pixels)"),
}


@pytest.mark.parametrize("case", sorted(BOMB_CASES))
def test_a_header_over_the_pixel_limit_is_refused_before_decoding(case, tmp_path):
    reader, expected = BOMB_CASES[case]
    f = tmp_path / "bomb.png"
    f.write_bytes(bomb_png(12000, 12000))
    with pytest.raises(InputError) as info:
        reader(f)
    seen = str(info.value)
    assert expected in seen and "SHOWROOM_MAX_PIXELS" in seen, seen
    assert seen.startswith(str(f)) and "\n" not in seen, seen


def test_the_pixel_limit_is_set_by_the_environment(tmp_path, monkeypatch):
    f = textured(tmp_path / "small.png")
    assert read_image(f).shape == (64, 64)
    monkeypatch.setenv("SHOWROOM_MAX_PIXELS", "1000")
    with pytest.raises(InputError, match=r"64x64 image \(4,096 pixels\), over the limit of 1,000"):
        read_image(f)
    monkeypatch.setenv("SHOWROOM_MAX_PIXELS", "abc")
    with pytest.raises(InputError, match="SHOWROOM_MAX_PIXELS='abc' is not a positive whole"):
        read_image(f)
    monkeypatch.setenv("SHOWROOM_MAX_PIXELS", "1e9")
    assert read_image(f).shape == (64, 64)


def test_the_cli_says_one_line_for_a_bomb(tmp_path, capsys):
    from showroom.app.cli import main

    f = tmp_path / "bomb.png"
    f.write_bytes(bomb_png(12000, 12000))
    assert main(["analyse", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bomb.png" in err[0] and "pixels" in err[0], err


# --- uploads: sides from the header before any decode ---------------------------------------------

UPLOAD_CASES = {"photo": ("/api/uploads/photo", "photo"), "mask": ("/api/uploads/mask", "mask")}


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    from fastapi.testclient import TestClient

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    app = create_app(tmp_path_factory.mktemp("faults-data"), ServerOptions(
        scenes_dir=ROOT / "showroom" / "scenes", gltf_dirs=(), max_running=1, max_queued=1,
        warm_workers=False))
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


def test_an_upload_too_large_a_side_is_refused_from_its_header(tmp_path, monkeypatch):
    from showroom.app.server import uploads
    from showroom.io import images

    def no_decode(*_a, **_k):
        raise AssertionError("the pixels were decoded before the side check")

    monkeypatch.setattr(images, "read_image", no_decode)
    for what in ("photo", "mask"):
        with pytest.raises(InputError) as info:
            uploads.store_image(bomb_png(9000, 9000), "big.png", tmp_path, what=what)
        assert f"the {what} is 9000 × 9000 pixels" in str(info.value), info.value
    assert list(tmp_path.iterdir()) == []  # nothing stored


@pytest.mark.parametrize("case", sorted(UPLOAD_CASES))
def test_the_server_answers_a_bomb_upload_422(case, client):
    url, what = UPLOAD_CASES[case]
    r = client.post(url, files={"file": ("big.png", bomb_png(9000, 9000), "image/png")})
    assert r.status_code == 422, (r.status_code, r.text)
    assert "9000 × 9000 pixels" in r.text, r.text


# --- JSON strings UTF-8 cannot hold ----------------------------------------------------------------

SURROGATE_CASES = [
    ("/api/jobs", '{"product": "\\ud800"}', ["body", "product"]),
    ("/api/jobs", '{"product": "scene-cups", "colour": "\\udfff"}', ["body", "colour"]),
    ("/api/dress/jobs", '{"product": "\\ud800"}', ["body", "product"]),
    ("/api/room/jobs", '{"room": "\\ud800"}', ["body", "room"]),
    ("/api/room/jobs", '{"room": "scene-living-room", "illuminants": ["\\ud800"]}',
     ["body", "illuminants", 0]),
]


@pytest.mark.parametrize("url,body,loc", SURROGATE_CASES)
def test_a_lone_surrogate_is_422_naming_the_field(url, body, loc, client):
    r = client.post(url, content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422, (r.status_code, r.text)
    assert loc in [e["loc"] for e in r.json()["detail"]], r.text


def test_json_safe_escapes_what_utf8_cannot_hold():
    from showroom.app.server.api_common import json_safe

    got = json_safe({"loc": ["body", "\ud800"], "input": {"\udfff": "a\ud800b"}})
    assert got == {"loc": ["body", "\\ud800"], "input": {"\\udfff": "a\\ud800b"}}
    json.dumps(got, ensure_ascii=False).encode("utf-8")


# --- file names that are not UTF-8 -----------------------------------------------------------------

def _bytes_name(folder: Path, name: bytes) -> Path:
    path = Path(os.fsdecode(os.fsencode(folder) + b"/" + name))
    try:
        path.write_bytes(b"")
    except (OSError, UnicodeError) as exc:
        pytest.skip(f"this file system takes no such name: {exc}")
    path.unlink()
    return path


NAME_CASES = {  # command line (IN: the non-UTF-8 input, OK: a good image, OUT: a non-UTF-8 output)
    "analyse": ["analyse", "IN"],
    "compare": ["compare", "IN", "OK"],
    "analyse --mask": ["analyse", "OK", "--mask", "IN"],
    "recolour -o": ["recolour", "OK", "--target", "lab:50,0,0", "-o", "OUT"],
    "regions": ["regions", "GLB", "-o", "DIR"],  # was a traceback from matplotlib's title
    "recolour": ["recolour", "IN", "--target", "lab:50,0,0", "-o", "GOOD_OUT"],
    "separate": ["separate", "IN"],
    "transfer": ["transfer", "IN", "--body", "lab:50,0,0", "-o", "GOOD_OUT"],
    "illuminant apply": ["illuminant", "apply", "JSON", "IN", "-o", "GOOD_OUT"],
    "export": ["export", "GLB", "--colourways", "TOML", "-o", "DIR"],
    "product": ["product", "GLB", "-o", "DIR", "-c", "navy=lab:25,2,-25"],
    "product --photo": ["product", "cushion", "--photo", "IN", "-o", "DIR", "-c", "a=lab:50,0,0"],
}


@pytest.mark.skipif(sys.platform == "darwin", reason="macOS file names are UTF-8 by force")
@pytest.mark.parametrize("case", sorted(NAME_CASES))
def test_a_file_name_that_is_not_utf8_gives_one_line(case, tmp_path, capsys):
    from showroom.app.cli import main

    bad = _bytes_name(tmp_path, b"caf\xe9.png")
    ok = textured(tmp_path / "ok.png")
    bad.write_bytes(ok.read_bytes())
    out = _bytes_name(tmp_path, b"out\xe9.png")
    glb = _bytes_name(tmp_path, b"p\xe9.glb")
    glb.write_bytes((ROOT / "showroom" / "scenes" / "README.md").read_bytes())
    (tmp_path / "t.json").write_text("{}")
    (tmp_path / "c.toml").write_text('[[colourways]]\nname = "a"\n')
    names = {"IN": str(bad), "OK": str(ok), "OUT": str(out), "GLB": str(glb),
             "DIR": str(tmp_path / "regions"), "GOOD_OUT": str(tmp_path / "good.png"),
             "JSON": str(tmp_path / "t.json"), "TOML": str(tmp_path / "c.toml")}
    argv = [names.get(a, a) for a in NAME_CASES[case]]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    shown = next(s for k, s in (("OUT", "out\\xe9.png"), ("GLB", "p\\xe9.glb"),
                                ("IN", "caf\\xe9.png")) if k in NAME_CASES[case])
    assert len(err) == 1 and shown in err[0] and "not valid UTF-8" in err[0], err
    assert not out.exists() and not (tmp_path / "good.png").exists()
    assert not (tmp_path / "regions").exists()


@pytest.mark.skipif(sys.platform == "darwin", reason="macOS file names are UTF-8 by force")
def test_the_readers_name_a_non_utf8_file(tmp_path):
    bad = _bytes_name(tmp_path, b"caf\xe9.png")
    textured(tmp_path / "ok.png").rename(bad)
    for reader in (read_image, read_mask):
        with pytest.raises(InputError, match=r"caf\\xe9\.png: the file name is not valid UTF-8"):
            reader(bad)
    with pytest.raises(InputError, match="not valid UTF-8"):
        write_image(_bytes_name(tmp_path, b"w\xe9.png"), np.zeros((8, 8, 3)))


# --- a glTF's embedded image that is not an image --------------------------------------------------

def textured_gltf(image_uri: str) -> dict:
    """A one-triangle glTF (glTF 2.0 §5) with a base-colour texture at ``image_uri``."""
    pos = np.array([[-0.5, 0, 0], [0.5, 0, 0], [0, 1, 0]], "<f4").tobytes()
    uv = np.array([[0, 0], [1, 0], [0, 1]], "<f4").tobytes()
    idx = np.array([0, 1, 2], "<u2").tobytes() + b"\0\0"
    blob = pos + uv + idx
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0, "name": "tri"}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                        "indices": 2, "material": 0}]}],
            "materials": [{"name": "cloth", "pbrMetallicRoughness": {
                "baseColorTexture": {"index": 0}, "metallicFactor": 0.0}}],
            "textures": [{"source": 0}], "images": [{"uri": image_uri}],
            "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                         + base64.b64encode(blob).decode()}],
            "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                            {"buffer": 0, "byteOffset": 36, "byteLength": 24},
                            {"buffer": 0, "byteOffset": 60, "byteLength": 6}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [-0.5, 0, 0], "max": [0.5, 1, 0]},
                          {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
                          {"bufferView": 2, "componentType": 5123, "count": 3,
                           "type": "SCALAR"}]}


GLTF_CASES = {
    "garbage": (b"not an image at all " * 50, "image 0 (embedded) is not a readable image"),
    "bomb": (bomb_png(12000, 12000, 4096), "144,000,000 pixels"),
}


@pytest.mark.parametrize("case", sorted(GLTF_CASES))
def test_a_gltf_image_that_does_not_open_names_the_gltf(case, tmp_path):
    from showroom.io.gltf.to_model import gltf_materials

    data, expected = GLTF_CASES[case]
    f = tmp_path / "shirt.gltf"
    f.write_text(json.dumps(textured_gltf("data:image/png;base64,"
                                          + base64.b64encode(data).decode())))
    cache = tmp_path / "cache"
    with pytest.raises(InputError) as info:
        gltf_materials(f, cache_dir=cache)
    seen = str(info.value)
    assert seen.startswith(str(f)) and expected in seen, seen
    assert not cache.exists() or not any(cache.rglob("*")), list(cache.rglob("*"))


@pytest.mark.parametrize("case", sorted(GLTF_CASES))
def test_the_regions_of_a_gltf_whose_image_does_not_open_name_the_gltf(case, tmp_path):
    from showroom.region.combine import find_regions

    data, expected = GLTF_CASES[case]
    f = tmp_path / "shirt.gltf"
    f.write_text(json.dumps(textured_gltf("data:image/png;base64,"
                                          + base64.b64encode(data).decode())))
    with pytest.raises(InputError) as info:
        find_regions(f)
    seen = str(info.value)
    assert seen.startswith(f"{f}: image 0 (embedded)"), seen


# --- errors about an image's content name the image -----------------------------------------------

def test_the_api_names_a_constant_image(tmp_path):
    import showroom

    flat = tmp_path / "flat.png"
    write_image(flat, np.full((16, 16, 3), 0.4))
    with pytest.raises(InputError) as info:
        showroom.recolour(flat, "lab:50,0,0")
    assert str(info.value).startswith(f"{flat}: the image is constant"), info.value
