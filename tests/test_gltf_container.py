"""Reading glTF/GLB files through pygltflib behind the container checks it does not make.

Every file here is built by hand with ``struct`` from glTF 2.0 §4.4 (a 12-byte header: magic
``glTF``, version 2, the total length; then chunks of an 8-byte header, length and type, and
their data, the JSON chunk first), not by the code under test.  Each fault must give one line
naming the file and the problem (through the ``export`` command: exit status 2, no traceback,
nothing written); faults pygltflib reads past in silence (a version other than 2, a length past
the data, a chunk cut short) are among them.  Faults that still read (a chunk length that is not
a multiple of 4) load, are reported by ``validate_glb`` and refused for a web upload.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from showroom.app.cli import main
from showroom.errors import InputError
from showroom.io.gltf.container import glb_layout, parse_gltf, read_gltf, validate_glb
from showroom.io.gltf.read import load_gltf

JSON, BIN = 0x4E4F534A, 0x004E4942
SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"

# One triangle: three float32 VEC3 positions and three uint16 indices (padded to 4 bytes).
POSITIONS = np.array([[-0.5, 0, 0], [0.5, 0, 0], [0, 1, 0]], "<f4")
BLOB = POSITIONS.tobytes() + np.array([0, 1, 2], "<u2").tobytes() + b"\0\0"


def triangle_doc(buffer: dict | None = None) -> dict:
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0, "name": "tri"}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
            "buffers": [buffer or {"byteLength": len(BLOB)}],
            "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                            {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [-0.5, 0, 0], "max": [0.5, 1, 0]},
                          {"bufferView": 1, "componentType": 5123, "count": 3,
                           "type": "SCALAR"}]}


def chunk(kind: int, data: bytes) -> bytes:
    return struct.pack("<II", len(data), kind) + data


def json_bytes(doc, pad: bool = True) -> bytes:
    text = doc if isinstance(doc, bytes) else json.dumps(doc).encode()
    return text + b" " * (-len(text) % 4) if pad else text


def glb(*chunks: bytes, magic: bytes = b"glTF", version: int = 2, length: int | None = None,
        tail: bytes = b"") -> bytes:
    body = b"".join(chunks)
    total = 12 + len(body) if length is None else length
    return struct.pack("<4sII", magic, version, total) + body + tail


def good_glb() -> bytes:
    return glb(chunk(JSON, json_bytes(triangle_doc())), chunk(BIN, BLOB))


def test_a_hand_built_glb_reads_as_written():
    read = parse_gltf(good_glb(), "tri.glb")
    assert read.json == triangle_doc() and read.layout == ()
    assert bytes(read.gltf.binary_blob()) == BLOB
    assert read.gltf.accessors[0].count == 3 and read.gltf.bufferViews[1].byteOffset == 36
    assert validate_glb(good_glb()) == []


def test_loading_goes_by_content_not_by_name(tmp_path):
    # a GLB named .gltf and a glTF (JSON, data: URI buffer) named .gltf both load
    as_gltf = tmp_path / "binary.gltf"
    as_gltf.write_bytes(good_glb())
    import base64

    uri = "data:application/octet-stream;base64," + base64.b64encode(BLOB).decode()
    text = tmp_path / "text.gltf"
    text.write_text(json.dumps(triangle_doc({"byteLength": len(BLOB), "uri": uri})))
    for path in (as_gltf, text):
        part = load_gltf(path).parts[0]
        np.testing.assert_array_equal(part.vertices, POSITIONS.astype(np.float64))
        np.testing.assert_array_equal(part.faces, [[0, 1, 2]])


# (name, bytes, what the one line must say)
BAD = [
    ("short", b"glTF\x02\x00\x00\x00", "truncated GLB: 8 bytes"),
    ("magic", glb(chunk(JSON, json_bytes(triangle_doc())), magic=b"glTf"),
     "does not start with the binary glTF magic"),
    ("version", glb(chunk(JSON, json_bytes(triangle_doc())), chunk(BIN, BLOB), version=1),
     "GLB version 1"),
    ("cut", good_glb()[:-8], "truncated GLB: its header gives"),
    ("chunk-past-end", glb(chunk(JSON, json_bytes(triangle_doc())),
                           struct.pack("<II", len(BLOB) + 64, BIN) + BLOB),
     "its BIN chunk at byte"),
    ("bin-first", glb(chunk(BIN, BLOB), chunk(JSON, json_bytes(triangle_doc()))),
     "first chunk is not its JSON"),
    ("no-chunks", glb(), "the GLB has no chunks"),
    ("two-json", glb(chunk(JSON, json_bytes(triangle_doc())), chunk(BIN, BLOB),
                     chunk(JSON, json_bytes({"asset": {"version": "2.0"}}))),
     "more than one JSON or BIN chunk"),
    ("latin-1", glb(chunk(JSON, json_bytes(b'{"asset": {"version": "2.0", "copyright": "\xa9"}}'))),
     "not UTF-8 text"),
    ("deep", glb(chunk(JSON, json_bytes(b'{"asset": {"version": "2.0"}, "extras": '
                                        + b"[" * 100_000 + b"]" * 100_000 + b"}"))),
     "nested too deeply"),
    ("array", glb(chunk(JSON, json_bytes(b"[1, 2]"))), "not an object"),
    ("no-asset", glb(chunk(JSON, json_bytes({"scenes": []}))), "asset.version is not 2.0"),
    ("broken-json", glb(chunk(JSON, json_bytes(b'{"asset": {"version": "2.0"},'))),
     "does not parse"),
    ("wrong-type", glb(chunk(JSON, json_bytes({**triangle_doc(), "bufferViews": [
        {"buffer": 0, "byteLength": "thirty-six"}, triangle_doc()["bufferViews"][1]]})),
        chunk(BIN, BLOB)),
     "not a glTF 2.0 document that pygltflib reads (ValueError"),
    ("index-not-a-number", glb(chunk(JSON, json_bytes({**triangle_doc(), "bufferViews": [
        {"buffer": "zero", "byteLength": 36}, triangle_doc()["bufferViews"][1]]})),
        chunk(BIN, BLOB)),
     "bufferViews[0].buffer = 'zero' is not an index of buffers (0–0)"),
    ("index-out-of-range", glb(chunk(JSON, json_bytes({**triangle_doc(),
                                                       "nodes": [{"mesh": 5}]})),
                               chunk(BIN, BLOB)),
     "nodes[0].mesh = 5 is not an index of meshes (0–0)"),
    # A negative index would take the last object (Python's lists count from the end).
    ("negative-mesh", glb(chunk(JSON, json_bytes({**triangle_doc(), "nodes": [{"mesh": -1}]})),
                          chunk(BIN, BLOB)),
     "nodes[0].mesh = -1 is not an index of meshes"),
    ("negative-accessor", glb(chunk(JSON, json_bytes({**triangle_doc(), "meshes": [
        {"primitives": [{"attributes": {"POSITION": 0}, "indices": -1}]}]})), chunk(BIN, BLOB)),
     "meshes[0].primitives[0].indices = -1 is not an index of accessors (0–1)"),
    ("bool-index", glb(chunk(JSON, json_bytes({**triangle_doc(), "scene": True})),
                       chunk(BIN, BLOB)),
     "scene = True is not an index of scenes"),
    ("child-past-end", glb(chunk(JSON, json_bytes({**triangle_doc(), "nodes": [
        {"mesh": 0, "children": [0, 3]}]})), chunk(BIN, BLOB)),
     "nodes[0].children[1] = 3 is not an index of nodes (0–0)"),
    ("texture-source", glb(chunk(JSON, json_bytes({
        **triangle_doc(), "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {
            "index": 0}}}], "textures": [{"source": -2}]})), chunk(BIN, BLOB)),
     "textures[0].source = -2 is not an index of images (none: the document has no images)"),
    ("sheen-texture", glb(chunk(JSON, json_bytes({
        **triangle_doc(), "materials": [{"extensions": {"KHR_materials_sheen": {
            "sheenColorTexture": {"index": 4}}}}]})), chunk(BIN, BLOB)),
     "materials[0].extensions.KHR_materials_sheen.sheenColorTexture.index = 4 is not an index "
     "of textures"),
    ("variant-mapping", glb(chunk(JSON, json_bytes({
        **triangle_doc(), "extensions": {"KHR_materials_variants": {"variants": [{"name": "a"}]}},
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "extensions": {
            "KHR_materials_variants": {"mappings": [{"material": 0, "variants": [1]}]}}}]}]})),
        chunk(BIN, BLOB)),
     "mappings[0].material = 0 is not an index of materials"),
    ("component-type", glb(chunk(JSON, json_bytes({**triangle_doc(), "accessors": [
        {**triangle_doc()["accessors"][0], "componentType": 9999},
        triangle_doc()["accessors"][1]]})), chunk(BIN, BLOB)),
     "malformed glTF: KeyError"),
]


@pytest.mark.parametrize("name, data, message", BAD, ids=[b[0] for b in BAD])
def test_each_bad_file_is_one_line_naming_it(name, data, message, tmp_path):
    path = tmp_path / f"{name}.glb"
    path.write_bytes(data)
    with pytest.raises(InputError) as info:
        load_gltf(path)
    assert info.value.path == str(path) and message in info.value.message, str(info.value)
    assert "\n" not in str(info.value)


def test_the_export_command_says_it_in_one_line_and_writes_nothing(tmp_path, capsys):
    colourways = tmp_path / "colourways.toml"
    colourways.write_text('[[colourways]]\nname = "Red"\n[colourways.materials]\n'
                          'default = "#a02020"\n')
    out = tmp_path / "out.glb"
    for name, data, message in BAD:
        if name in ("index-out-of-range", "component-type"):
            continue  # the document reads; these faults lie in what load_gltf decodes
        path = tmp_path / f"{name}.glb"
        path.write_bytes(data)
        assert main(["export", str(path), "-c", str(colourways), "-o", str(out)]) == 2, name
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err, err
        assert f"{name}.glb" in err and message in err, err
        assert path.read_bytes() == data
    assert not out.exists() and not list(tmp_path.glob(".out*"))


def test_uris_that_leave_the_folder_or_are_missing(tmp_path):
    (tmp_path / "secret.bin").write_bytes(BLOB)
    sub = tmp_path / "product"
    sub.mkdir()
    cases = {
        "up.gltf": (triangle_doc({"byteLength": len(BLOB), "uri": "../secret.bin"}),
                    "buffer 0 URI '../secret.bin' points outside the file's folder"),
        "encoded.gltf": (triangle_doc({"byteLength": len(BLOB), "uri": "%2E%2E/secret.bin"}),
                         "points outside the file's folder"),
        "missing.gltf": (triangle_doc({"byteLength": len(BLOB), "uri": "gone.bin"}),
                         "buffer 0 file 'gone.bin' is missing"),
        "image.gltf": ({**triangle_doc({"byteLength": len(BLOB), "uri": "ok.bin"}),
                        "images": [{"uri": "../../etc/passwd"}]},
                       "image 0 URI '../../etc/passwd' points outside the file's folder"),
    }
    (sub / "ok.bin").write_bytes(BLOB)
    for name, (doc, message) in cases.items():
        (sub / name).write_text(json.dumps(doc))
        with pytest.raises(InputError, match=message):
            load_gltf(sub / name)
        with pytest.raises(InputError, match=message):  # the exporter's reader as well
            from showroom.io.gltf.container import glb_from_file

            glb_from_file(sub / name)


def test_faults_that_still_read_load_and_are_reported(tmp_path):
    # The JSON chunk's length not a multiple of 4 with the BIN chunk straight after it reads as
    # pygltflib and three.js read it (each chunk after the previous one's data); trailing bytes
    # past the header's length are left alone.
    data = glb(chunk(JSON, json_bytes(triangle_doc(), pad=False)), chunk(BIN, BLOB),
               tail=b"\0" * 4)
    data = data[:8] + struct.pack("<I", len(data) - 4) + data[12:]
    path = tmp_path / "loose.glb"
    path.write_bytes(data)
    assert load_gltf(path).parts[0].faces.tolist() == [[0, 1, 2]]
    layout = read_gltf(path).layout
    assert any("JSON chunk length" in f and "not a multiple of 4" in f for f in layout)
    assert any("header gives" in f for f in layout)
    problems = validate_glb(data)
    assert any(p.startswith("container: the JSON chunk length") for p in problems), problems
    _, faults = glb_layout(good_glb())
    assert faults == []


def test_validate_glb_reports_what_pygltflib_finds():
    doc = triangle_doc()
    doc["bufferViews"][0]["byteStride"] = 3  # glTF 2.0 §5.11: 4-252, a multiple of 4
    doc["meshes"][0]["primitives"][0]["mode"] = 9  # §5.24.4: 0-6
    problems = validate_glb(glb(chunk(JSON, json_bytes(doc)), chunk(BIN, BLOB)))
    assert any(p.startswith("pygltflib: InvalidValueError") and "byteStride 3" in p
               for p in problems), problems
    assert any(p.startswith("pygltflib: InvalidMeshPrimitiveMode") for p in problems), problems
    assert validate_glb(b"glTF") == ["unreadable: truncated GLB: 4 bytes, less than the "
                                     "12-byte GLB header"]


def test_uploads_must_be_well_formed(tmp_path):
    from showroom.app.server.uploads import check_glb_header, store_glb

    assert check_glb_header(good_glb()) == triangle_doc()
    loose = glb(chunk(JSON, json_bytes(triangle_doc(), pad=False)), chunk(BIN, BLOB))
    refused = {
        "loose": (loose, "the GLB.s container is malformed: "),
        "version": (BAD[2][1], "GLB version 1"),
        "bin-first": (BAD[5][1], "first chunk is not its JSON"),
        "deep": (glb(chunk(JSON, json_bytes(b'{"asset": {"version": "2.0"}, "extras": '
                                            + b"[" * 100 + b"]" * 100 + b"}"))),
                 "nested 101 levels deep"),
        "outside": (glb(chunk(JSON, json_bytes(triangle_doc(
            {"byteLength": 44, "uri": "../../x.bin"})))), "refers to an outside file"),
    }
    for name, (data, message) in refused.items():
        with pytest.raises(InputError, match=message):
            store_glb(data, f"{name}.glb", tmp_path)
    assert list(tmp_path.iterdir()) == []  # nothing stored, not even a partial file


def test_the_real_products_read_and_their_exports_validate():
    files = sorted(SHARED_DATA.glob("*/*.glb")) + sorted(SHARED_DATA.glob("*/glTF/*.gltf"))
    if not files:
        pytest.skip("real data not present: ../shared/data")
    from showroom.io.gltf.container import declare_extensions, fix_position_bounds, glb_from_file

    for path in files:
        read = read_gltf(path)
        raw = path.read_bytes()
        if raw[:4] == b"glTF":  # the JSON chunk as the file has it, read here with struct
            n = struct.unpack_from("<I", raw, 12)[0]
            assert read.json == json.loads(raw[20:20 + n]) and read.layout == ()
            assert len(read.gltf.binary_blob()) == struct.unpack_from("<I", raw, 20 + n)[0]
        assert len(read.gltf.accessors) == len(read.json["accessors"])
        out = glb_from_file(path)
        fix_position_bounds(out)
        declare_extensions(out.doc)
        assert validate_glb(out.to_bytes()) == [], path.name


def test_read_gltf_shares_the_decoded_document_not_the_json(tmp_path):
    import os

    path = tmp_path / "tri.glb"
    path.write_bytes(good_glb())
    first, second = read_gltf(path), read_gltf(path)
    assert first.gltf is second.gltf  # decoded once
    first.json["nodes"][0]["name"] = "changed"
    assert read_gltf(path).json == triangle_doc()  # each caller its own JSON
    doc = triangle_doc()
    doc["nodes"][0]["name"] = "another"
    mtime = path.stat().st_mtime_ns
    path.write_bytes(glb(chunk(JSON, json_bytes(doc)), chunk(BIN, BLOB)))
    os.utime(path, ns=(mtime + 10**9, mtime + 10**9))
    assert read_gltf(path).gltf.nodes[0].name == "another"  # a changed file is read again


def test_a_zero_scale_node_draws_nothing_and_the_rest_loads(tmp_path):
    # glTF 2.0 §5.25 allows any scale; a node scaled to 0 (a hidden part) has no area and no
    # inverse for its normals: it is skipped, and the visible node loads as written.
    doc = triangle_doc()
    doc["scenes"] = [{"nodes": [0, 1]}]
    doc["nodes"] = [{"mesh": 0, "name": "tri"},
                    {"mesh": 0, "name": "hidden", "scale": [0.0, 0.0, 0.0]}]
    path = tmp_path / "hidden.glb"
    path.write_bytes(glb(chunk(JSON, json_bytes(doc)), chunk(BIN, BLOB)))
    parts = load_gltf(path).parts
    assert [p.name for p in parts] == ["tri"]
    np.testing.assert_array_equal(parts[0].vertices, POSITIONS.astype(np.float64))
