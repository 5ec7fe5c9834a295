"""The bad-input corpus: every command given bad input answers as the README promises.

Exactly one line on stderr (the codec libraries' own complaints included: they are read from file
descriptor 2, not from ``sys.stderr``), naming the file or option and the problem; exit status 2;
no traceback; nothing written and no input changed (the folder's files, sizes and modification
times are the same before and after).

Speed: the cases run in one child process (``python -c``: the package is imported once), each with
file descriptors 1 and 2 redirected to files of its own, the logging handlers renewed and the exit
status taken from ``main()`` or ``SystemExit`` (argparse); an exception that escapes ``main`` is
printed as Python would print it and counts as exit status 1.  A few cases run as their own
processes through the installed entry point, to check that path as well.
"""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from showroom.io.images import Image, write_image

ROOT = Path(__file__).resolve().parents[1]

RUNNER = r'''
import json, os, sys, logging, traceback
from pathlib import Path
os.environ.setdefault("MPLBACKEND", "Agg")
from showroom.app.cli import main

def snapshot(root):
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            p = os.path.join(dirpath, n)
            st = os.lstat(p)
            out[os.path.relpath(p, root)] = (st.st_size, st.st_mtime_ns)
    return out

cases = json.load(open(sys.argv[1]))
root = sys.argv[2]
results = {}
saved1, saved2 = os.dup(1), os.dup(2)
for case in cases:
    before = snapshot(root)
    out_f = open(os.path.join(sys.argv[3], case["id"] + ".out"), "w+b")
    err_f = open(os.path.join(sys.argv[3], case["id"] + ".err"), "w+b")
    sys.stdout.flush(); sys.stderr.flush()
    os.dup2(out_f.fileno(), 1); os.dup2(err_f.fileno(), 2)
    for h in list(logging.getLogger().handlers):
        logging.getLogger().removeHandler(h)
    cwd = os.getcwd()
    os.chdir(root)
    try:
        rc = main(case["argv"])
    except SystemExit as exc:
        rc = exc.code if isinstance(exc.code, int) else 1
    except BaseException:
        traceback.print_exc()
        rc = 1
    finally:
        os.chdir(cwd)
        sys.stdout.flush(); sys.stderr.flush()
        os.dup2(saved1, 1); os.dup2(saved2, 2)
    out_f.seek(0); err_f.seek(0)
    after = snapshot(root)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    results[case["id"]] = {"rc": rc, "stdout": out_f.read().decode("utf-8", "replace"),
                           "stderr": err_f.read().decode("utf-8", "replace"),
                           "changed": changed}
    out_f.close(); err_f.close()
json.dump(results, open(sys.argv[4], "w"))
'''


def _png(path: Path, width: int, height: int) -> None:
    """A PNG whose header claims ``width``×``height`` (its data are a few bytes)."""
    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
                     + chunk(b"IDAT", zlib.compress(b"\0" + b"\x80" * 48)) + chunk(b"IEND", b""))


def icc_profile(primaries_xy, white_xy=(0.3127, 0.3290), name="Display P3") -> bytes:
    """A minimal ICC v2 RGB matrix/TRC display profile (ICC.1:2001-04): header, desc, wtpt, the
    colorants (Bradford-adapted to the D50 PCS, as ICC requires) and a gamma-2.2 curve."""
    import colour

    m = colour.normalised_primary_matrix(np.asarray(primaries_xy), np.asarray(white_xy))
    d50 = colour.xy_to_XYZ(colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D50"])
    cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(
        colour.xy_to_XYZ(white_xy), d50, transform="Bradford")
    colorants = (cat @ m).T  # rows: the XYZ of R, G, B

    def s15(v):
        return struct.pack(">i", int(round(v * 65536)))

    def xyz(v):
        return b"XYZ \0\0\0\0" + b"".join(s15(c) for c in v)

    text = name.encode("ascii") + b"\0"
    desc = b"desc\0\0\0\0" + struct.pack(">I", len(text)) + text + b"\0" * 12 + b"\0" * 67
    curve = b"curv\0\0\0\0" + struct.pack(">I", 1) + struct.pack(">H", int(2.2 * 256)) + b"\0\0"
    tags = [(b"desc", desc), (b"wtpt", xyz(d50)), (b"rXYZ", xyz(colorants[0])),
            (b"gXYZ", xyz(colorants[1])), (b"bXYZ", xyz(colorants[2])), (b"rTRC", curve),
            (b"gTRC", curve), (b"bTRC", curve)]
    offset = 128 + 4 + 12 * len(tags)
    table, data = b"", b""
    for sig, body in tags:
        body += b"\0" * (-len(body) % 4)
        table += sig + struct.pack(">II", offset + len(data), len(body))
        data += body
    size = offset + len(data)
    header = (struct.pack(">I", size) + b"none" + bytes([2, 0x10, 0, 0]) + b"mntr" + b"RGB "
              + b"XYZ " + b"\0" * 12 + b"acsp" + b"\0" * 28 + xyz(d50)[8:] + b"\0" * 48)
    assert len(header) == 128
    return header + struct.pack(">I", len(tags)) + table + data


def write_with_icc(path: Path, rgb8: np.ndarray, icc: bytes) -> None:
    import OpenImageIO as oiio

    spec = oiio.ImageSpec(rgb8.shape[1], rgb8.shape[0], 3, "uint8")
    spec.attribute("ICCProfile", oiio.TypeDesc(f"uint8[{len(icc)}]"), np.frombuffer(icc, np.uint8))
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(rgb8)
    out.close()


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp("corpus")
    rng = np.random.default_rng(13)
    y = 0.5 + 0.1 * rng.standard_normal((48, 64, 1))
    tex = np.clip(np.array([0.6, 0.45, 0.38]) * y / 0.5, 0, 1)
    write_image(d / "good.png", Image(tex), bit_depth="uint8")
    write_image(d / "good2.png", Image(np.clip(tex * 0.9, 0, 1)), bit_depth="uint8")
    write_image(d / "good.exr", Image(tex.astype(np.float32) ** 2.2, encoding="linear",
                                      assumed=False), bit_depth="float")
    write_image(d / "small.png", Image(tex[:10, :10]), bit_depth="uint8")
    write_image(d / "flat.png", np.full((8, 8, 3), 0.5), bit_depth="uint8")
    write_image(d / "mask10.png", np.ones((10, 10, 3)), bit_depth="uint8")
    write_image(d / "black_mask.png", np.zeros((48, 64, 3)), bit_depth="uint8")
    good = (d / "good.png").read_bytes()
    (d / "trunc.png").write_bytes(good[: len(good) // 2])
    jpg = d / "good.jpg"
    write_image(jpg, Image(tex), bit_depth="uint8")
    (d / "trunc.jpg").write_bytes(jpg.read_bytes()[:600])
    (d / "garbage.png").write_bytes(b"this is not an image at all" * 10)
    (d / "empty.png").write_bytes(b"")
    (d / "folder.png").mkdir()
    _png(d / "huge.png", 100000, 100000)
    _png(d / "big.png", 40000, 40000)
    p3 = icc_profile([[0.680, 0.320], [0.265, 0.690], [0.150, 0.060]], name="Display P3")
    write_with_icc(d / "p3.png", np.rint(tex * 255).astype(np.uint8), p3)
    nan = tex.astype(np.float32)
    nan[3, 3] = np.nan
    write_image(d / "nan.exr", Image(nan, encoding="linear", assumed=False), bit_depth="float")
    (d / "binary.csv").write_bytes(bytes(range(256)) * 4)
    (d / "words.csv").write_text("colour is not a number\nnor is this\n")
    (d / "spd.csv").write_text("wavelength,value\n400,0.2\n500,0.4\n600,0.6\n700,0.7\n")
    (d / "T_bad.json").write_text('{"format": "showroom illuminant transform", '
                                  '"method": "3x3", "matrix": [[1, 0], [0, 1]]}')
    (d / "scene_passwd.toml").write_text(
        (ROOT / "showroom" / "scenes" / "cups.toml").read_text().replace(
            'dye = "colorchecker:red"', 'dye = "../../../../../../../../../etc/passwd"', 1))
    (d / "readme.txt").write_text("a file, not a folder\n")
    for name, content in (
            ("m_cols", "R,G,B,X,Y\n0,0,0,1,1\n"), ("m_nan", "R,G,B,X,Y,Z\n0,0,0,1,1,nan\n"),
            ("m_few", "R,G,B,X,Y,Z\n0,0,0,1,1,1\n255,0,0,40,20,2\n0,255,0,30,60,10\n"
                      "0,0,255,20,10,90\n"),
            ("m_word", "R,G,B,X,Y,Z\n0,0,0,1,1,1\nfoo,0,0,1,1,1\n")):
        (d / f"{name}.csv").write_text(content)
    return d


def _transforms(d: Path) -> None:
    from showroom.app.cli import main

    for device in ("srgb", "xyz"):
        out = d / f"T_{device}.json"
        if not out.exists():
            assert main(["illuminant", "fit", "--to", "A", "--device", device, "-o",
                         str(out)]) == 0


G = "good.png"
# (id, argv, text the one line must contain)
CASES = [
    # spectrum files that are not spectra (a traceback before), as targets and as scene dyes
    ("target-spectrum-passwd", ["recolour", G, "-t", "spectrum:/etc/passwd", "-o", "o.png"],
     "not a spectrum file"),
    ("target-spectrum-words", ["recolour", G, "-t", "spectrum:words.csv", "-o", "o.png"],
     "words.csv: not a spectrum file"),
    ("target-spectrum-binary", ["recolour", G, "-t", "spectrum:binary.csv", "-o", "o.png"],
     "not a text spectrum file"),
    ("target-spectrum-devnull", ["recolour", G, "-t", "spectrum:/dev/null", "-o", "o.png"],
     "not a regular file"),
    ("target-spectrum-missing", ["recolour", G, "-t", "spectrum:none.csv", "-o", "o.png"],
     "no such spectrum file"),
    ("transfer-body-spectrum-passwd", ["transfer", G, "-o", "o.png", "--body",
                                       "spectrum:/etc/passwd"], "not a spectrum file"),
    ("render-dye-passwd", ["render", "scene_passwd.toml", "-o", "r", "--size", "8x8", "--spp",
                           "1"], "passwd: not a spectrum file"),
    ("preview-dye-passwd", ["preview", "scene_passwd.toml", "-o", "p.png"],
     "passwd: not a spectrum file"),
    # outputs that cannot be written: checked before any work, under the user's name
    ("out-sys", ["recolour", G, "-t", "lab:50,20,20", "-o", "/sys/out.png"],
     "/sys/out.png: cannot write to the folder /sys"),
    ("out-under-a-file", ["recolour", G, "-t", "lab:50,20,20", "-o", "readme.txt/o.png"],
     "is a file, not a folder"),
    ("out-ext-xyz", ["recolour", G, "-t", "lab:50,20,20", "-o", "out.xyz"],
     "error: out.xyz: unsupported output format .xyz"),
    ("out-ext-none", ["recolour", G, "-t", "lab:50,20,20", "-o", "out"],
     "out: unsupported output format (none)"),
    ("transfer-out-xyz", ["transfer", G, "-o", "t.xyz", "--body", "#808080"],
     "t.xyz: unsupported output format"),
    ("transfer-out-sys", ["transfer", G, "-o", "/sys/t.png", "--body", "#808080"],
     "cannot write"),
    ("apply-out-xyz", ["illuminant", "apply", "T_srgb.json", G, "-o", "a.xyz"],
     "a.xyz: unsupported output format"),
    ("apply-out-sys", ["illuminant", "apply", "T_srgb.json", G, "-o", "/sys/a.png"],
     "cannot write"),
    ("fit-out-sys", ["illuminant", "fit", "--to", "A", "-o", "/sys/T.json"], "cannot write"),
    ("compare-map-sys", ["compare", G, "good2.png", "--map", "/sys/m.png"], "cannot write"),
    ("analyse-plots-sys", ["analyse", G, "--plots", "/sys/plots"], "cannot write"),
    ("separate-plots-sys", ["separate", G, "--illuminant-colour", "1,1,1", "--plots",
                            "/sys/plots"], "cannot write"),
    ("fit-sigma-out-sys", ["fit-sigma", G, "good2.png", "-o", "/sys/rel.json"], "cannot write"),
    # several targets or images need a folder
    ("two-targets-one-file", ["recolour", G, "-t", "lab:50,20,20", "-t", "lab:40,0,0", "-o",
                              "cw.png"], "several targets need an output folder"),
    ("two-images-one-file", ["recolour", G, "good2.png", "-t", "mean", "-o", "out.png"],
     "several images need an output folder"),
    ("two-images-existing-file", ["recolour", G, "good2.png", "-t", "mean", "-o", "readme.txt"],
     "need an output folder, not a file"),
    ("repeated-target-names", ["recolour", G, "-t", "a=lab:50,20,20", "-t", "a=lab:40,0,0",
                               "-o", "cw"], "names repeat (a)"),
    ("bad-target-name", ["recolour", G, "-t", "1x=lab:50,20,20", "-o", "o.png"],
     "a colourway name"),
    ("same-name-inputs", ["recolour", G, "sub/good.png", "-t", "mean", "-o", "outdir"],
     "share a file name"),
    # damaged images in every image command: one line, the codec's reason inside it
    *[(f"trunc-png-{c[0]}", [*c, "trunc.png", *rest], "trunc.png: damaged or truncated image "
       "(libpng: IDAT") for c, rest in (
        (("recolour",), ["-t", "mean", "-o", "o.png"]),
        (("analyse",), []),
        (("separate",), []),
        (("transfer",), ["--body", "#808080", "-o", "o.png"]),
        (("compare", G), []),
        (("grade", G), []),
        (("fit-sigma", G), ["-o", "rel.json"]),
    )],
    ("trunc-png-apply", ["illuminant", "apply", "T_srgb.json", "trunc.png", "-o", "a.png"],
     "trunc.png: damaged or truncated image (libpng"),
    ("trunc-png-mask", ["recolour", G, "-t", "mean", "--mask", "trunc.png", "-o", "o.png"],
     "trunc.png: cannot read mask pixels (libpng"),
    ("trunc-jpg", ["recolour", "trunc.jpg", "-t", "mean", "-o", "o.jpg"],
     "trunc.jpg: cannot read image (JPEG error: Premature end"),
    ("trunc-in-batch", ["recolour", G, "trunc.png", "-t", "mean", "-o", "batch"],
     "trunc.png: damaged"),
    # headers claiming huge images: one message for both sizes
    ("huge-header", ["recolour", "huge.png", "-t", "mean", "-o", "o.png"],
     "huge.png: cannot read image (header claims a 28610 MB image"),
    ("big-header", ["analyse", "big.png"], "big.png: cannot read image (header claims a 4577 MB"),
    ("huge-header-mask", ["recolour", G, "-t", "mean", "--mask", "huge.png", "-o", "o.png"],
     "header claims"),
    # colour profiles that are not sRGB
    ("icc-display-p3", ["recolour", "p3.png", "-t", "mean", "-o", "o.png"],
     "ICC profile 'Display P3', which is not sRGB"),
    ("icc-display-p3-analyse", ["analyse", "p3.png"], "not sRGB"),
    # messages that misled
    ("srgb-decimals-over-1", ["transfer", G, "-o", "o.png", "--body",
                              "srgb:46.55,73.84,110.34"], "srgb255:r,g,b"),
    ("transfer-body-mean", ["transfer", G, "-o", "o.png", "--body", "mean"], "--body-from"),
    ("apply-xyz10-on-srgb", ["illuminant", "apply", "T_xyz.json", G, "-o", "a.png"],
     "device xyz (CIE XYZ, 1964 10° observer)"),
    ("negative-ridge", ["recolour", G, "-t", "mean", "--ridge", "-1", "-o", "o.png"], "--ridge"),
    # the bad inputs the command tests already had (kept here so every one is counted)
    ("target-two-numbers", ["recolour", G, "--target", "lab:1,2", "-o", "o.png"],
     "expected 3 numbers"),
    ("unknown-method", ["recolour", G, "-t", "#808080", "--method", "magic", "-o", "o.png"],
     "unknown mapping method"),
    ("mask-size", ["recolour", G, "-t", "#808080", "--mask", "mask10.png", "-o", "o.png"],
     "mask is 10x10 but the image is 64x48"),
    ("mask-black", ["recolour", G, "-t", "#808080", "--mask", "black_mask.png", "-o", "o.png"],
     "selects no pixels"),
    ("mask-missing", ["recolour", G, "-t", "#808080", "--mask", "none.png", "-o", "o.png"],
     "no such mask file"),
    ("sigma-not-number", ["recolour", G, "-t", "#808080", "--sigma", "x", "-o", "o.png"],
     "--sigma"),
    ("constant-image", ["recolour", "flat.png", "-t", "#808080", "-o", "o.png"], "constant"),
    ("overwrite-input", ["recolour", G, "-t", "#808080", "-o", G], "overwrite an input"),
    ("image-missing", ["recolour", "none.png", "-t", "#808080", "-o", "o.png"], "no such file"),
    ("image-empty", ["recolour", "empty.png", "-t", "#808080", "-o", "o.png"], "empty file"),
    ("image-garbage", ["recolour", "garbage.png", "-t", "#808080", "-o", "o.png"],
     "cannot read image"),
    ("image-folder", ["analyse", "folder.png"], "is a folder"),
    ("image-nan", ["separate", "nan.exr"], "NaN"),
    ("fit-sigma-one", ["fit-sigma", G, "-o", "rel.json"], "at least two"),
    ("unknown-illuminant", ["illuminant", "fit", "--to", "D66"], "unknown illuminant 'D66'"),
    ("unknown-device", ["illuminant", "fit", "--to", "A", "--device", "rgb"],
     "unknown device 'rgb'"),
    ("unknown-training", ["illuminant", "fit", "--to", "A", "--training", "munsell"],
     "unknown training set 'munsell'"),
    ("not-fitted", ["illuminant", "fit", "--to", "A", "--method", "spectral"],
     "not a fitted transform"),
    ("degree-7", ["illuminant", "fit", "--to", "A", "--method", "root-polynomial", "--degree",
                  "7"], "degree must be 2 or 3"),
    ("apply-bad-matrix", ["illuminant", "apply", "T_bad.json", G, "-o", "a.png"],
     "matrix must be 3×3"),
    ("apply-missing-image", ["illuminant", "apply", "T_srgb.json", "none.png", "-o", "a.png"],
     "no such file"),
    ("apply-overwrite", ["illuminant", "apply", "T_srgb.json", G, "-o", G], "overwrite an input"),
    ("separate-both-vs", ["separate", "good.exr", "--white-box", "20,20,40,40",
                          "--illuminant-colour", "1,1,1"], "not allowed with"),
    ("separate-box-outside", ["separate", "good.exr", "--white-box", "60,40,90,60"], "outside"),
    ("separate-estimate", ["separate", "good.exr", "--estimate", "magic"], "choose one of"),
    ("separate-missing", ["separate", "none.png"], "no such file"),
    ("transfer-target-two", ["transfer", "good.exr", "-o", "o.png", "--body", "lab:1,2"],
     "expected 3 numbers"),
    ("transfer-overwrite", ["transfer", "good.exr", "-o", "good.exr", "--body", "#808080"],
     "overwrite"),
    ("transfer-two-bodies", ["transfer", "good.exr", "-o", "o.png", "--body", "#808080",
                             "--body", "#102030", "--illuminant-colour", "1,1,1"],
     "2 --body colours for 1 regions"),
    ("compare-size", ["compare", G, "small.png"], "differ in size"),
    ("compare-mask-size", ["compare", G, "good2.png", "--mask", "mask10.png"], "mask is 10x10"),
    ("compare-missing", ["compare", G, "none.png"], "no such file"),
    ("compare-map-overwrite", ["compare", G, "good2.png", "--map", G], "overwrite an input"),
    ("compare-map-jpg", ["compare", G, "good2.png", "--map", "m.jpg"], ".png or .exr"),
    ("compare-dpi", ["compare", G, "good2.png", "--scielab", "--dpi", "0"], "--dpi"),
    ("compare-distance", ["compare", G, "good2.png", "--scielab", "--viewing-distance", "-1"],
     "--viewing-distance"),
    ("grade-size", ["grade", G, "small.png"], "differ in size"),
    ("grade-missing", ["grade", G, "none.png"], "no such file"),
    ("grade-nan", ["grade", "good.exr", "nan.exr"], "NaN"),
    ("grade-mask-size", ["grade", G, "good2.png", "--mask", "mask10.png"], "mask is 10x10"),
    ("display-missing-column", ["characterise", "display", "m_cols.csv", "-o", "d.json"],
     "missing column(s) Z"),
    ("display-nan", ["characterise", "display", "m_nan.csv", "-o", "d.json"], "line 2: Z is nan"),
    ("display-few", ["characterise", "display", "m_few.csv", "-o", "d.json"], "too few patches"),
    ("display-word", ["characterise", "display", "m_word.csv", "-o", "d.json"],
     "line 3: R is 'foo'"),
    ("display-out-sys", ["characterise", "display", "m_few.csv", "-o", "/sys/d.json"],
     "cannot write"),
    ("analyse-constant", ["analyse", "flat.png"], "constant"),
    ("argparse-unknown-option", ["recolour", G, "-t", "mean", "-o", "o.png", "--colour", "x"],
     "unrecognized arguments"),
    ("argparse-missing-target", ["recolour", G, "-o", "o.png"], "--target"),
]


@pytest.fixture(scope="module")
def results(corpus, tmp_path_factory):
    _transforms(corpus)
    (corpus / "sub").mkdir(exist_ok=True)
    if not (corpus / "sub" / "good.png").exists():
        (corpus / "sub" / "good.png").write_bytes((corpus / "good.png").read_bytes())
    work = tmp_path_factory.mktemp("runner")
    spec = work / "cases.json"
    spec.write_text(json.dumps([{"id": i, "argv": argv} for i, argv, _ in CASES]))
    out = work / "results.json"
    r = subprocess.run([sys.executable, "-c", RUNNER, str(spec), str(corpus), str(work), str(out)],
                       capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(out.read_text())


def clean(res: dict, message: str) -> list[str]:
    """What is wrong with one answer (empty: handled cleanly)."""
    problems = []
    lines = [ln for ln in res["stderr"].splitlines() if ln.strip()]
    if res["rc"] != 2:
        problems.append(f"exit status {res['rc']}")
    if len(lines) != 1:
        problems.append(f"{len(lines)} stderr lines")
    if "Traceback" in res["stderr"]:
        problems.append("traceback")
    if message not in res["stderr"]:
        problems.append(f"message lacks {message!r}")
    if res["changed"]:
        problems.append(f"files changed: {res['changed']}")
    return problems


@pytest.mark.parametrize("case_id, message", [(c[0], c[2]) for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_input_gets_one_line_exit_2_and_writes_nothing(results, case_id, message):
    res = results[case_id]
    if case_id.startswith(("render-", "preview-")) and "not available" in res["stderr"]:
        pytest.skip(f"renderer not available here: {res['stderr'].strip()}")
    assert clean(res, message) == [], res["stderr"]


def test_corpus_count(results):
    """The figure the README quotes: bad inputs tried / handled cleanly."""
    ok = sum(not clean(results[i], m) for i, _, m in CASES)
    print(f"bad-input corpus: {ok} of {len(CASES)} handled cleanly")
    assert ok == len(CASES)


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "showroom", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


def test_entry_point_gets_one_line_for_codec_noise_and_a_bad_spectrum(corpus):
    """Through the real process: libpng's own stderr line is folded into ours."""
    for args, message in ((["analyse", "trunc.png"], "libpng: IDAT"),
                          (["recolour", G, "-t", "spectrum:/etc/passwd", "-o", "o.png"],
                           "not a spectrum file")):
        r = run_cli(*args, cwd=corpus)
        assert r.returncode == 2 and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and message in r.stderr, r.stderr


def test_mapping_refuses_integer_arrays():
    """An 8-bit array given to the library's recolour is refused, not read as [0, 1] floats."""
    from showroom.io.targets import parse_target
    from showroom.errors import InputError
    from showroom.texture.mapping import map_pixels, recolour

    px = np.full((4, 4, 3), 128, dtype=np.uint8)
    px[0, 0] = 100
    with pytest.raises(InputError, match="uint8 array"):
        recolour(px, parse_target("lab:50,0,0"))
    with pytest.raises(InputError, match="uint16 array"):
        map_pixels(px.reshape(-1, 3).astype(np.uint16), "additive", target_encoded=[0.5] * 3)
    # the same values as floats are accepted (the check is on the type, not the values)
    assert recolour(px / 255.0, parse_target("lab:50,0,0")).clipped_pixels == 0


def test_icc_profile_check_recognises_srgb_and_refuses_p3():
    """Profiles built from primaries (colour-science): sRGB's pass, Display P3 and Adobe RGB do
    not; a file with sRGB's profile reads as sRGB from its metadata."""
    from showroom.io.icc import icc_profile_check

    srgb = icc_profile([[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]], name="my monitor")
    adobe = icc_profile([[0.64, 0.33], [0.21, 0.71], [0.15, 0.06]], name="Adobe RGB (1998)")
    p3 = icc_profile([[0.680, 0.320], [0.265, 0.690], [0.150, 0.060]])
    assert icc_profile_check(srgb) == ("my monitor", True)
    assert icc_profile_check(adobe) == ("Adobe RGB (1998)", False)
    assert icc_profile_check(p3) == ("Display P3", False)


def test_icc_srgb_file_reads_as_tagged_srgb(tmp_path):
    from showroom.io.images import read_image

    srgb = icc_profile([[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]], name="sRGB IEC61966-2.1")
    px = np.full((4, 4, 3), 77, dtype=np.uint8)
    write_with_icc(tmp_path / "s.png", px, srgb)
    img = read_image(tmp_path / "s.png")
    assert img.encoding == "srgb" and not img.assumed
    assert np.array_equal(img.rgb, px)


def _textures(tmp_path, n=12, size=192):
    rng = np.random.default_rng(6)
    paths = []
    for k in range(n):
        y = 0.5 + 0.1 * rng.standard_normal((size, size, 1))
        p = tmp_path / f"in{k:02d}.png"
        write_image(p, Image(np.clip(np.array([0.6, 0.4, 0.3]) * y / 0.5, 0, 1)),
                    bit_depth="uint8")
        paths.append(p)
    return paths


def test_kill_9_leaves_partials_that_the_next_run_cleans_and_completes(tmp_path):
    """A multi-image recolour killed with SIGKILL leaves hidden temporary files; the next run in
    that folder removes them, writes every output and skips outputs already complete."""
    paths = _textures(tmp_path)
    out = tmp_path / "out"
    # 'linear' (numpy only, no kernels to compile) keeps the test quick
    cmd = [sys.executable, "-m", "showroom", "recolour", *map(str, paths), "-m", "linear",
           "-t", "lab:40,20,-20", "-o", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if out.is_dir() and len([f for f in out.iterdir() if f.name.startswith(".")]) >= 3:
            break
        time.sleep(0.02)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be killed (machine too fast)")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    left = [f for f in out.iterdir() if f.name.startswith(".")]
    assert left, "kill -9 should leave hidden partial files"
    assert not [f for f in out.iterdir() if not f.name.startswith(".")]  # nothing published
    r = subprocess.run(cmd + ["--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    names = sorted(f.name for f in out.iterdir())
    assert names == sorted(p.name for p in paths), names  # partials gone, all outputs there
    statuses = [x["status"] for x in json.loads(r.stdout)["images"]]
    assert "finished by an interrupted run" in statuses and "written" in statuses
    # a rerun recomputes nothing: every output records this job
    r = subprocess.run(cmd + ["--json"], capture_output=True, text=True)
    assert {x["status"] for x in json.loads(r.stdout)["images"]} == {"up to date"}
    mtimes = {f.name: f.stat().st_mtime_ns for f in out.iterdir()}
    # another target is another job: every output is made again
    r = subprocess.run(cmd[:-4] + ["-t", "lab:60,0,20", "-o", str(out), "--json"],
                       capture_output=True, text=True)
    assert {x["status"] for x in json.loads(r.stdout)["images"]} == {"written"}
    assert all(f.stat().st_mtime_ns != mtimes[f.name] for f in out.iterdir())


def test_server_texture_reader_gives_one_line_for_a_huge_header(corpus):
    """The web showroom's texture reader (a GLB's embedded picture) says what the command line
    says: OpenImageIO's three lines become one."""
    from showroom.app.server.catalogue import _texture_luminance
    from showroom.errors import InputError

    with pytest.raises(InputError) as err:
        _texture_luminance(corpus / "huge.png", "srgb")
    text = str(err.value)
    assert "\n" not in text and "header claims a 28610 MB image" in text
    assert "raise the OIIO attribute" not in text


def test_server_refuses_a_black_texture_like_the_shading_core(tmp_path):
    """α = Y/mean(Y) is undefined for a black picture: an error, not a silent α = 1."""
    from showroom.app.server.catalogue import luminance_alpha
    from showroom.errors import InputError
    from showroom.model.materials import Texture
    from showroom.shading import alpha_from_luminance

    black = tmp_path / "black.png"
    write_image(black, np.zeros((8, 8, 3)), bit_depth="uint8")
    with pytest.raises(InputError, match="black"):
        alpha_from_luminance(np.zeros((4, 3)))
    with pytest.raises(InputError, match="black") as err:
        luminance_alpha(Texture(black, encoding="srgb"), tmp_path / "alpha")
    assert "black.png" in str(err.value)
    assert not (tmp_path / "alpha").exists()


def test_help_says_what_the_code_does():
    """--help once said the ridge default was 0.05 (the code: 0.02) and offered --body mean,
    which transfer refuses."""
    from showroom.app.cli import build_parser
    from showroom.texture.mapping import RIDGE

    sub = next(a for a in build_parser()._actions if a.dest == "command").choices
    recolour = sub["recolour"].format_help()
    assert f"(default {RIDGE:g})" in " ".join(recolour.split())
    body = next(a for a in sub["transfer"]._actions if a.dest == "body")
    assert "| mean" not in body.help and "mean" in sub["recolour"].format_help()


def test_codec_capture_is_safe_from_threads(corpus):
    """Images read from many threads at once (the web showroom) leave fd 2 where it was."""
    from concurrent.futures import ThreadPoolExecutor

    from showroom.errors import InputError
    from showroom.io.images import read_image

    before = os.fstat(2)

    def read(k):
        try:
            read_image(corpus / ("trunc.png" if k % 2 else "good.png"))
        except InputError as exc:
            return str(exc)
        return "ok"

    with ThreadPoolExecutor(8) as pool:
        answers = list(pool.map(read, range(64)))
    after = os.fstat(2)
    assert (before.st_dev, before.st_ino) == (after.st_dev, after.st_ino)
    assert answers.count("ok") == 32 and all("damaged" in a for a in answers if a != "ok")
