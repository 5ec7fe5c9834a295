"""The web showroom's preview service: a new colour on a built product is an image-space change
of the kept preview, and its picture equals one from a preview built afresh with that colour
(to the code value stated), adapted or not; the display transform against colour-science.

Skips where pyrender or an off-screen OpenGL context (EGL) is not available.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

import colour
from fastapi.testclient import TestClient

from showroom.render.preview import configure_environment
from showroom.io.spectrum_syntax import scene_under
from conftest import require_preview

configure_environment()  # EGL before anything imports OpenGL

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "showroom" / "scenes"


def _png(data: bytes) -> np.ndarray:
    from PIL import Image

    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    application = create_app(tmp_path_factory.mktemp("data"), ServerOptions(
        scenes_dir=SCENES, gltf_dirs=(), max_running=1, warm_workers=False, recovery_workers=1))
    with TestClient(application) as client:
        yield client


def test_display_frame_adapts_by_cat02_and_encodes_exactly():
    from showroom.app.server.choices import resolve_illuminant
    from showroom.app.server.preview_service import display_frame

    light = resolve_illuminant("A").spectrum
    rng = np.random.default_rng(3)
    linear = rng.random((8, 8, 3)) * 0.8
    out = display_frame(linear, light, headroom=1.25, adapt=True)
    # colour-science: linear sRGB → XYZ → CAT02 von Kries from A's white to D65 → sRGB.
    from showroom.app.server.metamerism import light_white_XYZ

    xyz = colour.RGB_to_XYZ(linear * 1.25, colour.RGB_COLOURSPACES["sRGB"],
                            apply_cctf_decoding=False)
    d65 = colour.RGB_to_XYZ(np.ones(3), colour.RGB_COLOURSPACES["sRGB"], apply_cctf_decoding=False)
    adapted = colour.chromatic_adaptation(xyz, light_white_XYZ(light), d65, method="Von Kries",
                                          transform="CAT02")
    expected = colour.XYZ_to_RGB(adapted, colour.RGB_COLOURSPACES["sRGB"],
                                 apply_cctf_encoding=True)
    np.testing.assert_allclose(out, np.clip(expected, 0, 1) * 255.0, atol=0.5 + 1e-6)
    plain = display_frame(linear, None, headroom=1.25, adapt=False)
    reference = np.rint(255.0 * colour.models.eotf_inverse_sRGB(np.clip(linear * 1.25, 0, 1)))
    np.testing.assert_array_equal(plain, reference)


@pytest.mark.parametrize("product, part, adapt, image_space", [
    ("scene-cups", "cup", False, True),
    ("scene-cups", "cup", True, True),
    # A sheen the dye tints (the picked sofa's twill): a new frame, the sheen as a fresh build's.
    ("scene-living-room", "sofa", True, False),
])
def test_a_new_colour_is_an_image_space_change_equal_to_a_fresh_preview(app, product, part,
                                                                         adapt, image_space):
    require_preview()
    from showroom.app.server.catalogue import apply_choice
    from showroom.app.server.choices import parse_colour, resolve_illuminant
    from showroom.app.server.preview_service import adaptation_headroom, display_frame
    from showroom.render.preview import Preview

    params = {"product": product, "part": part, "width": 96, "height": 72, "illuminant": "A",
              "adapt": str(adapt).lower()}
    service = app.app.state.previews
    first = app.get("/api/preview.png", params={**params, "colour": "lab:50,45,30"})
    assert first.status_code == 200, first.text
    entry = next(e for k, e in service._previews.items() if k[0] == product
                 and k[4] == "A" and k[5:] == (96, 72))
    picked = list(entry.picked)
    r = app.get("/api/preview.png", params={**params, "colour": "lab:40,-20,-35"})
    assert r.status_code == 200
    assert entry.preview.recolour_fell_back is not image_space  # a GPU frame or none
    served = _png(r.content)
    # The same request built from nothing: the catalogue's scene with the colour applied.
    cat = app.app.state.catalogue
    prod = cat.get(product)
    choice = parse_colour("lab:40,-20,-35", prod.variants)
    scene, _ = apply_choice(cat.scene(prod.id), prod, choice, cat.part(prod.id, part),
                            cat.alpha_dir)
    light = resolve_illuminant("A").spectrum
    headroom = adaptation_headroom(light)
    with Preview(scene_under(scene, light).with_size(96, 72), 96, 72,
                 exposure=1.0 / headroom) as fresh:
        expected = display_frame(fresh.linear(), light, headroom, adapt).astype(int)
    assert picked
    diff = np.abs(served - expected).max()
    print(f"{product} adapt={adapt}: served vs fresh max {diff} codes")
    assert diff <= 1  # measured: 1 (cups, image space), 0 (a new frame)
    assert np.abs(served - _png(first.content)).max() > 30  # the part did change
