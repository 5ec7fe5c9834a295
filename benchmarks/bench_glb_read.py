"""Reading GLB files through pygltflib against the hand-written chunk splitter it replaced.

For each real glTF/GLB in ../shared/data, and for generated GLBs of many objects:

* ``split``: the baseline, timed in this process: the hand-written reader the project had
  (``struct`` over the header and chunks, ``json.loads`` of the JSON chunk), kept here only;
* ``pygltflib``: ``pygltflib.GLTF2.load_from_bytes`` alone;
* ``parse_gltf``: what the project now does (the container checks, ``json.loads`` for the
  file's own JSON, then pygltflib);
* ``load_gltf``: the whole import (accessors decoded, parts built; its cache bypassed);
* ``validate_glb``: the checks of a written GLB (a re-export of the file).

The cost of pygltflib is its dataclasses_json decoding, per JSON object, not per byte: the
generated files have ``n`` nodes, meshes and accessors over one small buffer.

Run: .venv/bin/python benchmarks/bench_glb_read.py [--repeat 5]
"""

from __future__ import annotations

import json
import platform
import struct
import warnings

import numpy as np

from common import SHARED_DATA, bench_parser, best_of, write_results
from showroom.io.gltf import container as G
from showroom.io.gltf import read as gltf_read


def hand_split(data: bytes) -> tuple[dict, bytes | None]:
    """The project's former reader: header, then chunk by chunk (padding skipped)."""
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2
    off, doc, blob = 12, None, None
    while off + 8 <= min(length, len(data)):
        n, kind = struct.unpack_from("<II", data, off)
        piece = data[off + 8:off + 8 + n]
        if kind == 0x4E4F534A and doc is None:
            doc = json.loads(piece.decode("utf-8"))
        elif kind == 0x004E4942 and blob is None:
            blob = piece
        off += 8 + n + (-n % 4)
    return doc, blob


def many_objects(n: int) -> bytes:
    """A GLB of ``n`` one-triangle meshes, each with its own node and accessors."""
    blob = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4").tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(n))}],
           "nodes": [{"mesh": i, "translation": [i, 0, 0]} for i in range(n)],
           "meshes": [{"primitives": [{"attributes": {"POSITION": i}}]} for i in range(n)],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [1, 1, 0]} for _ in range(n)],
           "bufferViews": [{"buffer": 0, "byteLength": len(blob)}],
           "buffers": [{"byteLength": len(blob)}]}
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    body += struct.pack("<II", len(blob), 0x004E4942) + blob
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def measure(name: str, data: bytes, path, repeat: int, whole: bool) -> dict:
    def pyg():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import pygltflib

            return pygltflib.GLTF2.load_from_bytes(data)

    row = {"file": name, "bytes": len(data)}
    binary = data[:4] == b"glTF"
    row["json_bytes"] = struct.unpack_from("<I", data, 12)[0] if binary else len(data)
    if binary:
        row["split_ms"] = best_of(lambda: hand_split(data), repeat) * 1e3
        row["pygltflib_ms"] = best_of(pyg, repeat) * 1e3
    row["parse_gltf_ms"] = best_of(lambda: G.parse_gltf(data, path), repeat) * 1e3
    if whole and path is not None:
        st = path.stat()
        def load():  # both caches bypassed: the read's decoding and load_gltf's parts
            G._read_cached.cache_clear()
            gltf_read._load_cached.__wrapped__(str(path.resolve()), st.st_mtime_ns, st.st_size)

        row["load_gltf_ms"] = best_of(load, max(1, repeat // 2)) * 1e3
        out = G.glb_from_file(path)
        G.fix_position_bounds(out)
        G.declare_extensions(out.doc)
        written = out.to_bytes()
        row["validate_glb_ms"] = best_of(lambda: G.validate_glb(written), repeat) * 1e3
        row["validate_glb_problems"] = len(G.validate_glb(written))
    if binary:
        row["parse_over_split"] = row["parse_gltf_ms"] / row["split_ms"]
    return row


def main(argv=None) -> int:
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    rows = []
    files = sorted(SHARED_DATA.glob("*/*.glb")) + sorted(SHARED_DATA.glob("*/glTF/*.gltf"))
    if not files:
        print("real data not present: ../shared/data (only the generated files are timed)")
    for path in files:
        rows.append(measure(path.name, path.read_bytes(), path, args.repeat, True))
    for n in (10, 100, 1000):  # seconds a read at 1000: timed once
        rows.append(measure(f"generated: {n} meshes", many_objects(n), None,
                            args.repeat if n < 1000 else 1, False))
    print(f"{'file':<28}{'MB':>6}{'JSON kB':>9}{'split ms':>10}{'pygltflib':>11}"
          f"{'parse_gltf':>12}{'ratio':>8}{'load_gltf':>11}{'validate':>10}")
    for r in rows:
        def f(key, fmt="{:.2f}"):
            return fmt.format(r[key]) if key in r else "-"

        print(f"{r['file']:<28}{r['bytes'] / 1e6:>6.2f}{r.get('json_bytes', 0) / 1e3:>9.1f}"
              f"{f('split_ms'):>10}{f('pygltflib_ms', '{:.1f}'):>11}"
              f"{f('parse_gltf_ms', '{:.1f}'):>12}{f('parse_over_split', '{:.0f}x'):>8}"
              f"{f('load_gltf_ms', '{:.0f}'):>11}{f('validate_glb_ms', '{:.1f}'):>10}")
    write_results("glb_read", {"rows": rows, "repeat": args.repeat,
                               "python": platform.python_version()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
