"""render/mitsuba/masks.primary_hits: the hits of a scene cast again in the same process are the
ones cast before (a product's next run casts no rays), and a scene whose camera or size differs
is cast anew: checked against hits cast by Mitsuba for each scene."""

from __future__ import annotations

import numpy as np

from showroom.io.bundled import scenes_dir


def test_hits_are_kept_per_scene_and_cast_anew_for_another_view():
    from dataclasses import replace

    from showroom.io.scene_toml import load_scene
    from showroom.render.mitsuba.masks import forget_hits, primary_hits

    scene = load_scene(scenes_dir() / "cups.toml").with_render(width=40, height=30)
    first = primary_hits(scene, k=2)
    again = primary_hits(scene, k=2)
    assert again is first and not first.shape.flags.writeable
    assert (first.shape >= 0).any() and (first.shape < 0).any()  # cups and background
    # another size and another camera: cast anew, as Mitsuba sees them
    small = primary_hits(scene, (20, 15), k=2)
    assert small.shape.shape == (15, 20, 4)
    cam = scene.camera
    moved = replace(scene, camera=replace(cam, fov=float(cam.fov) * 0.7))
    zoomed = primary_hits(moved, k=2)
    assert zoomed is not first and not np.array_equal(zoomed.shape, first.shape)
    forget_hits()
    fresh = primary_hits(moved, k=2)  # its rays cast again
    assert fresh is not zoomed
    assert np.array_equal(zoomed.shape, fresh.shape) and np.array_equal(zoomed.uv, fresh.uv)
