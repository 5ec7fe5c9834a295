"""Every report of a real product run is true: each path that ``results.json``, ``index.html``
and the command's output name exists after the run, and each figure they give is recounted here
from the files the pictures are (docs/architecture.md §Errors: no partial output).

One tiny run of the generated cushion (16×12 px, 3 spp; a colourway outside sRGB so that the
clipping counts are not all zero) and one preview-only run; one tiny run (48×36 px, 2 spp) of each
real product of ../shared/data as a user runs it — the shoe's knit by its own cues, the chair's
fabric by its own cues, the sofa's fabric dressed in the chair's fabric photo — each skipped with
the reason where the data is absent.  The recounts use colour-science, not the project's colour
code.
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import numpy as np
import pytest

from showroom.app.cli import main

from conftest import shared_file

FILE = re.compile(r"[\w./-]+\.(?:png|exr|json|html|glb)\b")


@pytest.fixture(scope="module")
def run(llvm, asset_cache, tmp_path_factory):
    """``(out, results, page, printed)`` of one product run into a fresh folder."""
    out = tmp_path_factory.mktemp("reports") / "cushion"
    import io
    from contextlib import redirect_stderr, redirect_stdout

    buf = io.StringIO()
    with redirect_stdout(buf), redirect_stderr(buf):
        rc = main(["-v", "product", "cushion", "-o", str(out), "-c", "navy=lab:25,2,-25",
                   "-c", "cyan=lab:60,-90,-60", "--illuminant", "D65,A", "--size", "16x12",
                   "--spp", "3"])
    assert rc == 0, buf.getvalue()
    res = json.loads((out / "results.json").read_text())
    return out, res, (out / "index.html").read_text(encoding="utf-8"), buf.getvalue()


def _strings(value):
    if isinstance(value, str):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from _strings(v)
    elif isinstance(value, list):
        for v in value:
            yield from _strings(v)


def _exists(name: str, out: Path) -> bool:
    p = Path(name)
    return (p if p.is_absolute() else out / p).exists() or p.exists()


def _check_paths(out: Path, res: dict, page: str, printed: str) -> None:
    named = [s for s in _strings(res) if FILE.fullmatch(s)]
    assert len(named) > 20
    for s in named:
        assert _exists(s, out), f"results.json names {s}, which is not there"
    links = re.findall(r"(?:href|src)=['\"]([^'\"]+)['\"]", page)
    assert len(links) > 20
    for s in links:
        assert (out / s).is_file(), f"index.html links {s}, which is not there"
    # a part's label may name its texture as the product holds it ("fabric · image2.png")
    texture = res["product"]["texture"]
    assert Path(texture).is_file(), texture
    for s in FILE.findall(printed):
        assert _exists(s, out) or s == Path(texture).name, \
            f"the output names {s}, which is not there"
    everything = json.dumps(res) + page + printed
    assert ".partial" not in everything and ".old" not in everything
    assert not [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}")]


def test_every_path_named_exists(run):
    _check_paths(*run)


def _time_stated(page: str, res: dict) -> None:
    """The page gives no run time but the one results.json holds (it said "0 s." of a run of
    many seconds: the page is written before the run's time is known)."""
    said = re.findall(r"<small>(\d+) s\.</small>", page)
    assert said in ([], [f"{res['seconds']:.0f}"]), (said, res["seconds"])


def _grey(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("L")) >= 128


def test_every_figure_is_the_files(run):
    import colour

    from showroom.io.images import read_image

    out, res, page, _ = run
    w, h = res["settings"]["size"]
    f = res["frame"]
    measured, region, part = (_grey(out / f[k]) for k in ("measured_mask", "region_mask",
                                                          "part_mask"))
    assert measured.shape == (h, w)
    assert f["region_pixels"] == int(measured.sum()) > 0
    assert not (measured & ~region).any()  # whole pixels of the region lie inside its mask
    assert abs(f["product_share"] - part.mean()) < 0.1  # coverage against its 0.5 threshold
    for r in res["crossval"]:
        assert r["pixels"] == f["region_pixels"]
    # PNG clipping recounted from the EXR (the D65 renders: no adaptation to undo)
    for e in res["renders"]:
        img = read_image(out / e["physical"])
        assert img.shape == (h, w)
        if e["illuminant"] != "D65":
            continue
        xyz = np.asarray(img.rgb, np.float64)
        rgb = colour.XYZ_to_sRGB(xyz, apply_cctf_encoding=False)
        clearly = int(((rgb < -1e-3) | (rgb > 1 + 1e-3)).any(-1).sum())
        loosely = int(((rgb < -1e-5) | (rgb > 1 + 1e-5)).any(-1).sum())
        assert clearly <= e["png_clipped"] <= loosely, e
    # the texture's mean colour against the Lab asked for, and the gamut said as it is
    for name, lab in (("navy", (25, 2, -25)), ("cyan", (60, -90, -60))):
        cw = res["colourways"][name]
        enc = read_image(out / cw["texture"]).float_rgb()  # codes / (2^bits - 1)
        lin = colour.cctf_decoding(enc, function="sRGB").reshape(-1, 3).mean(0)
        got = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(lin, apply_cctf_decoding=False))
        assert cw["mean_dE00_vs_target"] == pytest.approx(
            float(colour.delta_E(got, _target_lab_2deg(lab), method="CIE 2000")), abs=0.02)
    cyan, navy = res["colourways"]["cyan"], res["colourways"]["navy"]
    assert cyan["in_srgb_gamut"] is False and navy["in_srgb_gamut"] is True
    assert cyan["mean_dE00_vs_target"] > 5  # lab:60,-90,-60 is far outside sRGB
    # the page says what results.json says, with units and method
    assert "target outside sRGB, clipped into it" in page
    assert page.count("target outside sRGB") == 1
    for r in res["crossval"]:
        assert f"{r['dE00_mean']:.2f}</span> (p95 {r['dE00_p95']:.2f}; of the means " \
               f"{r['dE00_of_means']:.2f}" in page
    assert "ΔE00 per pixel" in page and "of the region's mean colours" in page
    for e in res["renders"]:
        if e["png_clipped"]:
            assert f"{e['png_clipped']} px outside sRGB, clipped in the PNG" in page
    s = res["settings"]
    assert s["spp"] == s["spp_requested"] == 3 and "3 samples per pixel" in page
    # what writing the GLB clipped is said where the rest is
    assert isinstance(res["glb"]["notes"], list)
    for n in res["glb"]["notes"]:
        assert f"product.glb: {n}" in res["notes"]
    for n in res["notes"]:
        assert html.escape(n) in page
    _time_stated(page, res)


def test_the_sample_count_is_mitsubas():
    from showroom.pipeline.product import sampler_text

    # Mitsuba 3's multijitter sampler: ⌊√spp⌋ rows × ⌈spp / rows⌉ columns (multijitter.cpp)
    text = sampler_text(32, 35)
    assert text.startswith("35 samples per pixel") and "32 asked for" in text and "5 × 7" in text
    assert "no samples" in sampler_text(32, None)


def test_a_preview_only_run_states_no_sample_count(llvm, asset_cache, tmp_path, capsys):
    out = tmp_path / "pv"
    assert main(["product", "cushion", "-o", str(out), "-c", "navy=lab:25,2,-25",
                 "--illuminant", "D65", "--size", "16x12", "--preview-only"]) == 0
    printed = capsys.readouterr().out
    res = json.loads((out / "results.json").read_text())
    page = (out / "index.html").read_text(encoding="utf-8")
    assert res["settings"]["spp"] is None and res["crossval"] == []
    assert not re.search(r"\d+ spp|samples per pixel,", printed + page)
    assert "previews only" in printed and "no physical render" in page
    for s in re.findall(r"(?:href|src)=['\"]([^'\"]+)['\"]", page):
        assert (out / s).is_file(), s


# --- the real products of ../shared/data -----------------------------------------------------------

REAL = {  # name: (the product, its options as a user gives them; a tuple is a ../shared/data file)
    "shoe": (("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf"),
             ["--variant", "beach", "--regions", "auto"]),
    "sofa": (("glam-velvet-sofa", "GlamVelvetSofa.glb"),
             ["--part", "GlamVelvetSofa_fabric", "--photo",
              ("sheen-chair", "chair_fabric_albedo.png")]),
    "chair": (("sheen-chair", "SheenChair.glb"), ["--part", "SheenChair_fabric", "--regions", "auto"]),
}
REAL_COLOURWAYS = {"navy": (25, 2, -25), "sage": (62, -12, 10)}


@pytest.fixture(scope="module", params=sorted(REAL))
def real_run(request, llvm, asset_cache, tmp_path_factory):
    """``(out, results, page, printed)`` of one tiny run of a real product (one per product)."""
    import io
    from contextlib import redirect_stderr, redirect_stdout

    source, given = REAL[request.param]
    options = [str(shared_file(*o)) if isinstance(o, tuple) else o for o in given]
    out = tmp_path_factory.mktemp("reports") / request.param
    argv = ["-v", "product", str(shared_file(*source)), "-o", str(out), *options,
            "--illuminant", "D65,A", "--size", "48x36", "--spp", "2"]
    for name, lab in REAL_COLOURWAYS.items():
        argv += ["-c", f"{name}=lab:{','.join(map(str, lab))}"]
    buf = io.StringIO()
    with redirect_stdout(buf), redirect_stderr(buf):
        rc = main(argv)
    assert rc == 0, buf.getvalue()
    res = json.loads((out / "results.json").read_text())
    return out, res, (out / "index.html").read_text(encoding="utf-8"), buf.getvalue()


def test_a_real_products_paths_exist(real_run):
    _check_paths(*real_run)


def test_a_real_products_results_follow_their_schema(real_run):
    assert _errors("product", real_run[1]) == []


def _target_lab_2deg(lab) -> np.ndarray:
    """A target's CIELAB (relative to D65 for the 10° observer, ISO 105-J01) as CIELAB of D65
    for the 2° observer, the sRGB it is shown in, after CAT02 (CIE 159:2004)."""
    import colour

    w10 = colour.CCS_ILLUMINANTS["CIE 1964 10 Degree Standard Observer"]["D65"]
    w2 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    xyz10 = colour.Lab_to_XYZ(np.array(lab, float), w10)
    return colour.XYZ_to_Lab(colour.chromatic_adaptation(
        xyz10, colour.xy_to_XYZ(w10), colour.xy_to_XYZ(w2), method="Von Kries",
        transform="CAT02"), w2)


def test_a_real_products_figures_are_its_files(real_run):
    """The counts, the texture against its region and the region in the renders, recounted."""
    import colour
    from scipy.ndimage import binary_dilation, binary_erosion

    from showroom.io.images import read_image

    out, res, page, _ = real_run
    f = res["frame"]
    measured, region, part = (_grey(out / f[k]) for k in ("measured_mask", "region_mask",
                                                          "part_mask"))
    assert f["region_pixels"] == int(measured.sum()) > 0 and not (measured & ~region).any()
    assert abs(f["product_share"] - part.mean()) < 0.1
    assert f"statistics over {f['region_pixels']} pixels wholly inside" in page
    assert f"covers {100 * f['product_share']:.0f} % of the frame" in page
    for r in res["crossval"]:
        assert r["pixels"] == f["region_pixels"]
        assert f"{r['dE00_mean']:.2f}</span> (p95 {r['dE00_p95']:.2f}; of the means " \
               f"{r['dE00_of_means']:.2f}" in page
    # the texture: nothing changed outside its region (the shoe's sole stays white), and the
    # region's mean is the colour asked for as results.json says
    texture_region = _grey(out / "texture_region.png")
    original = np.asarray(read_image(res["product"]["texture"], grey=True).float_rgb(),
                          np.float64)
    for name, lab in REAL_COLOURWAYS.items():
        cw = res["colourways"][name]
        new = np.asarray(read_image(out / cw["texture"], grey=True).float_rgb(), np.float64)
        assert new.shape[:2] == original.shape[:2] == texture_region.shape
        changed = (np.abs(new - original) > 1e-9).any(-1)
        rc = cw["intent"]["region"]
        assert int((changed & ~texture_region).sum()) == rc["changed_outside"] == 0
        assert rc["region_texels"] == int(texture_region.sum())
        lin = colour.cctf_decoding(new, function="sRGB")[texture_region].mean(0)
        got = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(lin, apply_cctf_decoding=False))
        assert cw["mean_dE00_vs_target"] == pytest.approx(
            float(colour.delta_E(got, _target_lab_2deg(lab), method="CIE 2000")), abs=0.02)
    # the renders: the colour changed where the region is, hardly elsewhere on the part
    white_Y = res["colourways"]["navy"]["intent"]["visible"]["D65"]["white_Y"]
    w2 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]

    def lab_mean(name: str, where: np.ndarray) -> np.ndarray:
        xyz = np.asarray(read_image(out / name).rgb, np.float64)
        return colour.XYZ_to_Lab(xyz[where].mean(0) / white_Y, w2)

    # the rest of the part, a pixel away from the region and the part's edge (no mixed pixels):
    # the shoe's sole and trims
    rest = binary_erosion(part) & ~binary_dilation(region)
    for name in REAL_COLOURWAYS:
        inside = colour.delta_E(lab_mean("original_D65.exr", measured),
                                lab_mean(f"{name}_D65.exr", measured), method="CIE 2000")
        assert inside > 10, (name, inside)
        if rest.sum() >= 30:  # its own colour, but for light the region sends it
            outside = colour.delta_E(lab_mean("original_D65.exr", rest),
                                     lab_mean(f"{name}_D65.exr", rest), method="CIE 2000")
            assert outside < 3, (name, outside, int(rest.sum()))
    for n in res["notes"]:
        assert html.escape(n) in page
    _time_stated(page, res)


# --- the documented JSON (showroom/schemas/*.schema.json, docs/outputs.md) ----------------------


def _validator(name: str):
    from importlib.resources import files

    import jsonschema
    from referencing import Registry, Resource

    folder = files("showroom") / "schemas"
    schemas = {p.name: json.loads(p.read_text(encoding="utf-8")) for p in folder.iterdir()
               if p.name.endswith(".schema.json")}
    assert {"product", "crossval", "export", "batch"} <= {k.split(".")[0] for k in schemas}
    registry = Registry().with_resources(
        [(k, Resource.from_contents(v)) for k, v in schemas.items()])
    schema = schemas[f"{name}.schema.json"]
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema, registry=registry)


def _errors(name: str, document) -> list[str]:
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message}"
            for e in _validator(name).iter_errors(document)]


def test_product_results_follow_their_schema(run):
    _, res, _, _ = run
    assert _errors("product", res) == []
    broken = json.loads(json.dumps(res))
    broken["glb"]["colourways"]["navy"]["texture"] = "/tmp/.cushion.1.partial/textures/navy.png"
    del broken["settings"]["spp_requested"]
    assert len(_errors("product", broken)) == 2  # the schema would catch either


def test_crossval_export_and_batch_outputs_follow_their_schemas(run, asset_cache, tmp_path,
                                                                 capsys):
    out = run[0]
    glb = out / "product.glb"  # its own variants: navy and cyan
    cv = tmp_path / "cv"
    assert main(["crossval", str(glb), "--report", str(cv), "--illuminant", "D65", "--size",
                 "16x12", "--spp", "2"]) == 0
    res = json.loads((cv / "results.json").read_text())
    assert set(res["colourways"]) == {"navy", "cyan"}
    assert _errors("crossval", res) == []
    assert _errors("crossval", run[1])  # a product run's new textures are not a crossval's
    capsys.readouterr()

    cw = tmp_path / "cw.toml"
    cw.write_text('[[colourways]]\nname = "sage"\n[colourways.materials]\n'
                  '"cushion/cover" = "lch:58,20,140"\n')
    assert main(["export", str(glb), "-c", str(cw), "-o", str(tmp_path / "x.glb"),
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert _errors("export", report) == [] and report["bytes"] == (tmp_path / "x.glb").stat(
        ).st_size

    cat = tmp_path / "cat.toml"
    cat.write_text(f'[catalogue]\nname = "tiny"\nilluminants = ["D65"]\n\n[render]\nwidth = 16\n'
                   f'height = 12\nspp = 2\n\n[[products]]\nname = "cushion"\n'
                   f'gltf = "{glb}"\ncolourways = ["navy"]\n')
    assert main(["batch", str(cat), "-o", str(tmp_path / "b"), "--workers", "1"]) == 0
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert _errors("batch", manifest) == []
    for entry in manifest["outputs"]:
        for f in entry["outputs"].values():
            assert (tmp_path / "b" / f["path"]).stat().st_size == f["bytes"]
    sheet = (tmp_path / "b" / "index.html").read_text(encoding="utf-8")
    links = re.findall(r"(?:href|src)=['\"]([^'\"#]+)['\"]", sheet)
    assert links and all((tmp_path / "b" / s).is_file() for s in links), links


def test_the_profile_adds_up(run):
    """results.json's profile: every stage timed, the render stage's parts within it, Mitsuba's
    sampling within the parts, the stages within the whole run, and the seconds of the work
    done beside them in other threads."""
    out, results, _, _ = run
    p = results["profile"]
    stages = p["stages"]
    assert set(stages) >= {"load", "recolour", "render", "crossval", "export", "report"}
    render = stages["render"]
    parts = {k: v for k, v in render.items() if k != "total"}
    assert set(parts) == {"masks", "mitsuba_scene", "mitsuba_compile", "mitsuba_sampling",
                          "preview_build", "preview_wait", "writing"}
    assert all(v >= 0 for v in parts.values())
    # the work done in other threads meanwhile: the previews, the checks that need no render,
    # the GLB's export
    assert set(p["overlapped"]) == {"preview", "checks", "export"}
    assert all(v > 0 for v in p["overlapped"].values())
    assert sum(parts.values()) == pytest.approx(render["total"], abs=0.01)
    assert 0 < p["mitsuba_sampling_s"] == parts["mitsuba_sampling"]
    flat = sum(v["total"] if isinstance(v, dict) else v for v in stages.values())
    assert flat <= p["total_s"] + 0.01 and p["total_s"] == results["seconds"]
