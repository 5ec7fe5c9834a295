"""One colour, one material on a factor part (the velvet sofa of ../shared/data, skipped where
absent; its fabric's colour is the material's base-colour factor and sheen, no texture): the
pictures the server renders — the pyrender preview, the physical render job and a room job —
dress the velvet in the material ``showroom product`` writes into ``product.glb`` for that
colour, which is also what the page's factor swap (``GET /api/products/{id}/factors``) sets.

The reference is a real ``showroom product`` run (previews only, 16 × 12) with the colourway
``madder=lab:40,52,30``: its GLB's base-colour factor and sheen colour as written, and the
spectrum that GLB is rendered in (the file read back by the glTF reader, in its variant
``madder``).  The jobs are captured as submitted (no worker renders them); the preview is asked
for another colour first, so that madder is the kept preview's recolour, and its picture is
compared with a preview of ``product.glb`` itself in the variant ``madder`` on the same stage.
"""

from __future__ import annotations

import io
import json
import struct

import numpy as np
import pytest

from showroom.app.cli import main

from conftest import require_preview, shared_file

MADDER = "lab:40,52,30"
OTHER = "lab:60,-20,30"
SOFA_COLOURWAYS = ("Champagne", "Navy", "Gray", "Black", "Pale Pink")


def _doc(glb: bytes) -> dict:
    length = struct.unpack_from("<I", glb, 12)[0]
    return json.loads(glb[20:20 + length])


def _madder_material(doc: dict) -> dict:
    """The material product.glb's variant ``madder`` maps the velvet to."""
    names = [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]]
    vi = names.index("madder")
    found = {m["material"] for mesh in doc["meshes"] for prim in mesh["primitives"]
             for m in prim.get("extensions", {}).get("KHR_materials_variants", {}).get(
                 "mappings", []) if vi in m["variants"]
             and doc["materials"][m["material"]]["name"].endswith("madder")}
    assert len(found) == 1, found
    return doc["materials"][found.pop()]


class _Captured(Exception):
    pass


def _product_run(tmp_path_factory, variant: str | None = None):
    """``showroom product``'s madder on the sofa (over ``variant``, None: the file's default):
    (product.glb's path, its material's base factor, its sheen colour, the spectrum the GLB's
    madder velvet is rendered in)."""
    from showroom.io.gltf.to_model import gltf_import

    sofa = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    out = tmp_path_factory.mktemp("product")
    extra = [] if variant is None else ["--variant", variant]
    assert main(["product", str(sofa), "-o", str(out), "-c", f"madder={MADDER}",
                 "--illuminant", "D65", "--size", "16x12", "--preview-only", *extra]) == 0
    glb = out / "product.glb"
    mat = _madder_material(_doc(glb.read_bytes()))
    factor = mat["pbrMetallicRoughness"]["baseColorFactor"]
    sheen = mat["extensions"]["KHR_materials_sheen"]["sheenColorFactor"]
    _, materials = gltf_import(glb, None, group="ref", cache_dir=out / "read")
    back = next(m for m in materials.values() if m.name.endswith("madder"))
    return sofa, glb, factor, sheen, back.dye


@pytest.fixture(scope="module")
def reference(tmp_path_factory, asset_cache):
    """The product run's madder over the file's default colourway (:func:`_product_run`)."""
    return _product_run(tmp_path_factory)


@pytest.fixture(scope="module")
def sofa_app(reference, tmp_path_factory):
    from fastapi.testclient import TestClient

    from showroom.app.server import create_app
    from showroom.app.server.jobs import QueueFull
    from showroom.app.server.options import ServerOptions
    from showroom.io.bundled import scenes_dir

    sofa = reference[0]
    app = create_app(tmp_path_factory.mktemp("server"), ServerOptions(
        scenes_dir=scenes_dir(), gltf_dirs=(sofa.parent,), warm_workers=False,
        recovery_workers=0))
    seen: list[dict] = []
    with TestClient(app) as client:
        def submit(params, payload, task=None, fresh=False):
            seen.append(payload)
            raise QueueFull("captured")

        app.state.jobs.submit = submit
        pid = next(p["id"] for p in client.get("/api/products").json()["products"]
                   if p["kind"] == "gltf")
        part = client.get(f"/api/products/{pid}").json()["default_part"]
        yield client, seen, pid, part


def _same_material(material, reference) -> None:
    """``material`` (a model material) against the product run's madder: its sheen colour the
    GLB's (written to 6 decimals) and its spectrum the GLB's read back."""
    _, _, _, sheen, dye = reference
    assert material.sheen is not None
    np.testing.assert_allclose(material.sheen.colour, sheen, atol=1e-6)
    np.testing.assert_allclose(np.asarray(material.dye.values), np.asarray(dye.values),
                               atol=1e-5)
    np.testing.assert_allclose(np.asarray(material.dye.wavelengths),
                               np.asarray(dye.wavelengths))


@pytest.mark.slow
def test_the_page_swap_sets_the_product_runs_madder(sofa_app, reference):
    client, _, pid, part = sofa_app
    _, _, factor, sheen, _ = reference
    got = client.get(f"/api/products/{pid}/factors", params={"colour": MADDER, "part": part})
    assert got.status_code == 200, got.text[:300]
    assert got.json()["set"] == {
        "pbrMetallicRoughness.baseColorFactor": factor,
        "extensions.KHR_materials_sheen.sheenColorFactor": sheen}
    # the sheen moved to madder's hue from the navy's own, not the source's strength in the
    # target's hue (that old rule gave [0.5, 0.032, 0.035])
    assert sheen[2] > 0.3 and factor[0] > 5 * max(factor[1], factor[2]), (sheen, factor)


@pytest.mark.slow
def test_the_physical_and_room_jobs_dress_the_product_runs_madder(sofa_app, reference):
    from showroom.pipeline.studio import STAGE_FLOOR

    client, seen, pid, part = sofa_app
    r = client.post("/api/jobs", json={"product": pid, "colour": MADDER, "part": part,
                                       "illuminants": ["D65", "A"], "width": 32, "height": 24,
                                       "spp": 1})
    assert r.status_code == 429, r.text  # captured as submitted
    scene, objects = seen[-1]["scene"], seen[-1]["objects"]
    materials = {scene.material_of(scene.object(o)).name for o in objects}
    assert len(materials) == 1, materials
    _same_material(scene.materials[materials.pop()], reference)
    dye = seen[-1]["dye_spectrum"]  # the dye-alone measure of the dye drawn
    np.testing.assert_allclose(np.asarray(dye.values), np.asarray(reference[4].values),
                               atol=1e-5)
    r = client.post("/api/room/jobs", json={
        "room": "scene-living-room", "width": 32, "height": 24, "spp": 1,
        "illuminants": ["D65"], "items": [{"product": pid, "colour": MADDER, "part": part}]})
    assert r.status_code == 429, r.text
    scene, objects = seen[-1]["scene"], seen[-1]["objects"]
    velvet = [scene.material_of(scene.object(o)) for o in objects
              if not o.endswith(STAGE_FLOOR)]
    velvet = [m for m in velvet if m.sheen is not None and m.base_colour is None]
    assert velvet
    for m in velvet:
        _same_material(m, reference)


@pytest.mark.slow
def test_a_job_over_the_colourway_on_show_dresses_that_product_run(sofa_app, tmp_path_factory,
                                                                  asset_cache):
    """The page sends the colourway on show (``base``) with a job, as with its 3-D view: the
    job's velvet is ``showroom product --variant Champagne``'s madder, not the file's default
    colourway's (whose sheen differs); a colourway the product does not have is refused."""
    client, seen, pid, part = sofa_app
    champagne = _product_run(tmp_path_factory, "Champagne")
    job = {"product": pid, "colour": MADDER, "part": part, "illuminants": ["D65"],
           "width": 32, "height": 24, "spp": 1}
    r = client.post("/api/jobs", json={**job, "base": "Champagne"})
    assert r.status_code == 429, r.text  # captured as submitted
    scene, objects = seen[-1]["scene"], seen[-1]["objects"]
    materials = {scene.material_of(scene.object(o)).name for o in objects}
    assert len(materials) == 1, materials
    _same_material(scene.materials[materials.pop()], champagne)
    r = client.post("/api/jobs", json={**job, "base": "Tartan"})
    assert r.status_code == 422, r.text
    assert "Tartan" in r.text


def _png(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)


@pytest.mark.slow
def test_the_preview_draws_the_product_runs_madder(sofa_app, reference, tmp_path):
    require_preview()
    from showroom.app.server.choices import resolve_illuminant
    from showroom.app.server.preview_service import adaptation_headroom, display_frame
    from showroom.io.spectrum_syntax import scene_under
    from showroom.pipeline.studio import studio_scene
    from showroom.render.preview import Preview

    client, _, pid, part = sofa_app
    _, glb, _, _, _ = reference
    params = {"product": pid, "part": part, "width": 64, "height": 48, "illuminant": "D65"}
    first = client.get("/api/preview.png", params={**params, "colour": OTHER})
    assert first.status_code == 200, first.text[:300]
    r = client.get("/api/preview.png", params={**params, "colour": MADDER})
    assert r.status_code == 200, r.text[:300]
    served = _png(r.content)
    # product.glb itself in its variant madder, on the same studio stage, previewed afresh
    scene, variants = studio_scene(glb, "ref", tmp_path / "assets", aspect=64 / 48)
    assert "madder" in variants
    scene = scene.with_gltf_variant("ref", "madder")
    light = resolve_illuminant("D65").spectrum
    headroom = adaptation_headroom(light)
    with Preview(scene_under(scene, light).with_size(64, 48), 64, 48,
                 exposure=1.0 / headroom) as fresh:
        expected = display_frame(fresh.linear(), light, headroom, True).astype(int)
    diff = np.abs(served - expected).max()
    print(f"sofa madder: the served preview vs product.glb's madder afresh, max {diff} codes")
    assert diff <= 1
    assert np.abs(served - _png(first.content)).max() > 30  # the velvet did change
