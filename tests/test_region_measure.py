"""What a recolouring did against its region (showroom.region.measure)."""

from __future__ import annotations

import numpy as np

from showroom.region.measure import region_change


def test_changes_outside_the_region_are_counted():
    orig = np.full((10, 10, 3), 0.5)
    orig[:, 5:] = [0.9, 0.9, 0.9]  # a white second colour outside the region
    mask = np.zeros((10, 10), bool)
    mask[:, :5] = True
    new = orig.copy()
    new[mask] = [0.2, 0.2, 0.6]
    new[0, 5:8] = [0.85, 0.9, 0.9]  # three texels of the white part changed
    r = region_change(orig, new, mask)
    assert r.region_texels == 50 and r.share_of_atlas == 0.5
    assert r.changed_outside == 3
    assert abs(r.changed_outside_share - 3 / 50) < 1e-12
    assert r.changed_inside_share == 1.0
    assert r.colour_clusters == 1 and r.warnings and "3 texels" in r.warnings[0]


def test_a_region_spanning_two_colours_and_materials_warns():
    orig = np.full((10, 10, 3), 0.5)
    orig[:, 5:] = [0.9, 0.9, 0.9]
    mask = np.ones((10, 10), bool)
    mats = np.zeros((10, 10, 2))
    mats[:, 5:, 1] = 0.6
    r = region_change(orig, orig, mask, materials=mats)
    assert r.changed_outside == 0
    assert r.colour_clusters == 2 and r.materials == 2
    assert any("colour clusters" in w for w in r.warnings)
    assert any("materials" in w for w in r.warnings)


def test_used_texels_only():
    orig = np.zeros((4, 4, 3))
    used = np.zeros((4, 4), bool)
    used[:2] = True
    mask = np.zeros((4, 4), bool)
    mask[0] = True
    new = orig.copy()
    new[3] = 1.0  # padding: nobody sees it
    r = region_change(orig, new, mask, used=used)
    assert r.texels == 8 and r.changed_outside == 0 and r.share_of_atlas == 0.5
