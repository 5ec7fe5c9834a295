"""The page's physical jobs stage a picked colour as the product flow does: on the knit shoe
(../shared/data, skipped where absent) a render job's scene for sage carries, on the job's
objects, the very texture ``showroom.colourway_texture`` makes for that product, region and
colour (byte for byte), on the flow's studio stage; a room job places the same textured shoe
without the stage's floor.  The jobs are captured as submitted (no worker renders them)."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import shared_file

ROOT = Path(__file__).resolve().parents[1]
SAGE = "lab:62,-12,10"


class _Captured(Exception):
    pass


@pytest.fixture
def shoe_app(tmp_path, monkeypatch):
    from fastapi.testclient import TestClient

    from showroom.app.server import create_app
    from showroom.app.server.jobs import QueueFull
    from showroom.app.server.options import ServerOptions

    shoe = shared_file("materials-variants-shoe", "glTF", "MaterialsVariantsShoe.gltf")
    app = create_app(tmp_path / "data", ServerOptions(
        scenes_dir=ROOT / "showroom" / "scenes", gltf_dirs=(shoe.parent.parent,),
        warm_workers=False, recovery_workers=0))
    seen: list[dict] = []
    with TestClient(app) as client:
        def submit(params, payload, task=None, fresh=False):
            seen.append(payload)
            raise QueueFull("captured")

        monkeypatch.setattr(app.state.jobs, "submit", submit)
        yield shoe, client, seen


def _textures(scene, objects) -> set:
    return {scene.material_of(scene.object(o)).base_colour.path for o in objects}


@pytest.mark.slow
def test_a_jobs_picked_colour_is_the_product_flows_texture(shoe_app, tmp_path):
    import showroom
    from showroom.pipeline.studio import STAGE_FLOOR

    shoe, client, seen = shoe_app
    r = client.post("/api/jobs", json={"product": "gltf-materialsvariantsshoe", "colour": SAGE,
                                       "illuminants": ["D65", "A"], "width": 32, "height": 24,
                                       "spp": 1})
    assert r.status_code == 429, r.text  # captured as submitted
    payload = seen[-1]
    scene, objects = payload["scene"], payload["objects"]
    assert objects and all(scene.object(o) is not None for o in objects)
    textured = _textures(scene, objects)
    assert len(textured) == 1
    api = showroom.colourway_texture(shoe, SAGE, regions="auto", cache=tmp_path / "api")
    assert Path(next(iter(textured))).read_bytes() == api.png
    assert any(o.name.endswith(STAGE_FLOOR) for o in scene.objects)  # the flow's stage
    assert "area" in {light.kind for light in scene.lights}  # the studio's soft key


@pytest.mark.slow
def test_a_room_places_the_product_flows_texture_without_its_stage(shoe_app, tmp_path):
    import showroom
    from showroom.pipeline.studio import STAGE_FLOOR

    shoe, client, seen = shoe_app
    r = client.post("/api/room/jobs", json={
        "room": "scene-living-room", "width": 32, "height": 24, "spp": 1,
        "illuminants": ["D65"], "items": [{"product": "gltf-materialsvariantsshoe",
                                           "colour": SAGE}]})
    assert r.status_code == 429, r.text
    payload = seen[-1]
    scene, objects = payload["scene"], payload["objects"]
    assert objects and not any(o.endswith(STAGE_FLOOR) for o in objects)
    assert not any(o.name.endswith(STAGE_FLOOR) for o in scene.objects)
    api = showroom.colourway_texture(shoe, SAGE, regions="auto", cache=tmp_path / "api")
    textures = {t for t in _textures(scene, objects) if t is not None}
    assert any(Path(t).read_bytes() == api.png for t in textures)


@pytest.mark.slow
def test_a_jobs_colourway_is_staged_in_the_studio_for_its_pictures(shoe_app):
    from showroom.pipeline.studio import STAGE_FLOOR

    _, client, seen = shoe_app
    r = client.post("/api/jobs", json={"product": "gltf-materialsvariantsshoe",
                                       "colour": "variant:beach", "illuminants": ["D65"],
                                       "width": 32, "height": 16, "spp": 1})
    assert r.status_code == 429, r.text
    scene, objects = seen[-1]["scene"], seen[-1]["objects"]
    assert objects and all(scene.object(o) is not None for o in objects)
    assert any(o.name.endswith(STAGE_FLOOR) for o in scene.objects)
    # the file's own Beach colourway on the part (its texture in the glTF file)
    assert {Path(t).name for t in _textures(scene, objects)} == {"diffuseBeach.jpg"}
