"""Previews that share one OpenGL context (PreviewContext): a preview drawn in a context that
other previews, under other lights, drew in before shows what a fresh preview of its scene in a
context of its own shows; a product run's previews (PreviewWork) over three lights and two
colourways make one context, compile no shader program twice and upload a normal map once.

Rendering tests skip where pyrender or an off-screen OpenGL context (EGL) is not available.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from showroom.render.preview import configure_environment

from conftest import require_preview

configure_environment()  # EGL before anything imports OpenGL

SCENES = Path(__file__).resolve().parents[1] / "showroom" / "scenes"
LIGHTS = ("D65", "A", "FL11")
NORMAL_SHAPE = (8, 16)  # the normal map's size: no other texture of the scene has it


def _write(path: Path, codes: np.ndarray) -> Path:
    from PIL import Image

    Image.fromarray(codes).save(path)
    return path


def _cups(tmp_path):
    """The cups at 64×48 (the table under them: the ground) with the cup in a textured material
    with a normal map, and the same cup in a second colourway (another dye)."""
    from showroom.io.scene_toml import load_scene
    from showroom.model.materials import Texture
    from showroom.model.spectrum import Spectrum

    yy, xx = np.mgrid[0:32, 0:32]
    ramp = np.stack([30 + 200 * xx / 31, 60 + 150 * yy / 31, 220 - 170 * xx / 31], -1)
    ramp_path = _write(tmp_path / "ramp.png", np.rint(ramp).astype(np.uint8))
    h, w = NORMAL_SHAPE
    tilt = np.stack(np.broadcast_arrays(128 + 40 * np.sin(np.arange(w) / 2)[None, :],
                                        np.full((h, w), 128.0), np.full((h, w), 230.0)), -1)
    normal_path = _write(tmp_path / "normal.png", np.rint(tilt).astype(np.uint8))
    place = (1.0, 0, 0, 0, 1.0, 0)
    scene = load_scene(SCENES / "cups.toml").with_size(64, 48)
    cup = scene.materials[scene.object("cup").material]
    base = replace(cup, name="cup@ramp", base_colour=Texture(ramp_path, "srgb", 1.0, place),
                   normal=Texture(normal_path, "linear", 1.0, place),
                   dye=Spectrum.constant(0.9, name="pale"))
    second = replace(base, name="cup@deep", dye=Spectrum.constant(0.35, name="deep"))
    first_cw = scene.with_materials(base).with_material("cup", base.name)
    second_cw = scene.with_materials(second).with_material("cup", second.name)
    return first_cw, second_cw


def _under(scene, light):
    from showroom.io.spectrum_syntax import scene_under

    return scene_under(scene, light)


def test_a_preview_in_a_shared_context_draws_as_a_fresh_one(tmp_path):
    require_preview()
    from showroom.render.preview import Preview, PreviewContext

    first, second = _cups(tmp_path)
    with PreviewContext(64, 48) as context:
        with Preview(_under(first, "D65"), context=context) as p:
            p.render()  # the context's programs compiled, its normal map uploaded, under D65
        p = Preview(_under(first, "A"), context=context)
        shared_a = p.linear()
        p.dress(_under(second, "A"), ["cup"])
        shared_dressed = p.linear()
        p.close()
        assert context.renderer is not None  # a preview leaves a shared context open
        assert context.contexts_made == 1
    assert context.renderer is None  # closed by its owner
    with Preview(_under(first, "A")) as fresh:  # a context of its own
        expected_a = fresh.linear()
    with Preview(_under(second, "A")) as fresh:
        expected_dressed = fresh.linear()
    # equal to float32 rounding of the frame (its values reach ~0.9: 1 ulp 6e-8)
    assert np.abs(shared_a - expected_a).max() <= 1e-6
    assert np.abs(shared_dressed - expected_dressed).max() <= 1e-6
    assert np.abs(shared_dressed - shared_a).max() > 0.05  # the dye did change the cup


def test_a_context_takes_only_previews_of_its_size_and_mode(tmp_path):
    require_preview()
    from showroom.render.preview import Preview, PreviewContext

    first, _ = _cups(tmp_path)
    with PreviewContext(32, 24) as context, pytest.raises(ValueError, match="64x48"):
        Preview(_under(first, "D65"), context=context)
    with PreviewContext(64, 48, samples=4) as context, pytest.raises(ValueError, match="samples"):
        Preview(_under(first, "D65"), context=context, samples=8)


def test_a_product_runs_previews_make_one_context(tmp_path, monkeypatch):
    require_preview()
    import pyrender.platforms.egl as egl
    import pyrender.shader_program as sp
    import pyrender.texture as pt

    from showroom.pipeline.previews import PreviewWork

    first, second = _cups(tmp_path)
    contexts, programs, normal_uploads = [], [], []
    init_context, compile_program = egl.EGLPlatform.init_context, sp.ShaderProgram._add_to_context
    upload = pt.Texture._add_to_context

    def counted_context(self):
        contexts.append(self)
        return init_context(self)

    def counted_program(self):
        programs.append((self.vertex_shader, self.fragment_shader, self.geometry_shader,
                         tuple(sorted((self.defines or {}).items()))))
        return compile_program(self)

    def counted_upload(self):
        if self.source is not None and np.shape(self.source)[:2] == NORMAL_SHAPE:
            normal_uploads.append(self)
        return upload(self)

    monkeypatch.setattr(egl.EGLPlatform, "init_context", counted_context)
    monkeypatch.setattr(sp.ShaderProgram, "_add_to_context", counted_program)
    monkeypatch.setattr(pt.Texture, "_add_to_context", counted_upload)
    scenes = {(cw, ill): _under(s, ill) for cw, s in (("pale", first), ("deep", second))
              for ill in LIGHTS}
    stems = {key: f"{key[0]}_{key[1]}" for key in scenes}
    written = []
    lights = {ill: SimpleNamespace(white_xy=(0.3127, 0.329)) for ill in LIGHTS}
    work = PreviewWork(scenes, ["cup"], tmp_path, stems,
                       lambda path, xyz, xy: written.append(path.name), lights)
    frames = work.result()
    assert sorted(frames) == sorted(scenes)
    assert sorted(written) == sorted(f"{s}_preview.png" for s in stems.values())
    assert len(contexts) == 1  # one OpenGL context for 3 lights x 2 colourways
    assert programs and len(programs) == len(set(programs))  # no program compiled twice
    assert len(normal_uploads) == 1  # the normal map, which no light changes, uploaded once
    # the frames are the lights' own: A's warmer white than D65's (X/Z of the cups' frame)
    ratio = {ill: frames[("pale", ill)][..., 0].sum() / frames[("pale", ill)][..., 2].sum()
             for ill in LIGHTS}
    assert ratio["A"] > 2 * ratio["D65"]


def test_a_replaced_gl_call_answers_the_replacing_thread_only():
    """The stand-ins of gl_calls_replaced (a texture upload without the GPU's mip-maps, a float
    framebuffer) are the process's module attributes while they last: another thread calling
    the same function meanwhile (another preview uploading its texture) must get pyrender's own,
    or its texture would have no mip-maps and sample black."""
    import threading

    import pyrender.texture

    from showroom.render.preview.shader import gl_calls_replaced

    data = np.zeros((2, 2, 3), np.uint8)
    want = pyrender.texture.format_texture_source(data, "RGB")  # pyrender's own answer
    got = {}
    with gl_calls_replaced("texture", format_texture_source=lambda original, *a: "stand-in"):
        got["here"] = pyrender.texture.format_texture_source(data, "RGB")
        t = threading.Thread(target=lambda: got.setdefault(
            "there", pyrender.texture.format_texture_source(data, "RGB")))
        t.start()
        t.join()
    assert got["here"] == "stand-in"
    assert isinstance(got["there"], np.ndarray) and np.array_equal(got["there"], want)
    assert pyrender.texture.format_texture_source(data, "RGB") is not None  # put back
