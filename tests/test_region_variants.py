"""The product's colourways as a cue (showroom.region.variants)."""

from __future__ import annotations

import numpy as np

from conftest import shared_file
from showroom.region.variants import variant_difference, varying_parts


def test_the_texels_that_differ_between_variants(rng):
    base = np.full((16, 16, 3), 0.5) + 0.003 * rng.standard_normal((16, 16, 3))  # JPEG-like noise
    other = base.copy()
    other[4:8, 2:10] = [0.2, 0.3, 0.7]
    differ = variant_difference([base, other])
    expected = np.zeros((16, 16), bool)
    expected[4:8, 2:10] = True
    np.testing.assert_array_equal(differ, expected)
    assert not variant_difference([base]).any()


def test_parts_whose_material_changes():
    mappings = {"fabric": {"navy": 3, "grey": 4}, "legs": {}, "wood": {"a": 1, "b": 1}}
    default = {"fabric": 3, "legs": 0, "wood": 1}
    assert varying_parts(mappings, default) == {"fabric": True, "legs": False, "wood": False}


def test_sofa_and_chair_variants():
    """The files' own mappings: the sofa's colourways change its fabric only; the chair's its
    fabric and its wood (so the variants alone cannot pick the chair's fabric)."""
    from showroom.io.gltf.read import load_gltf

    for folder, name, expected in (
            ("glam-velvet-sofa", "GlamVelvetSofa.glb", {"GlamVelvetSofa_fabric"}),
            ("sheen-chair", "SheenChair.glb", {"SheenChair_fabric", "SheenChair_wood"})):
        asset = load_gltf(shared_file(folder, name))
        vary = varying_parts({p.name: dict(p.variant_materials) for p in asset.parts},
                             {p.name: p.material for p in asset.parts})
        assert {k for k, v in vary.items() if v} == expected
