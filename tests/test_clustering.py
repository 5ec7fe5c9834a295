"""k-means with the silhouette criterion (showroom.synthesis.clustering) on points whose clusters
and silhouette are known by hand (Rousseeuw 1987: s = (b − a)/max(a, b) per point)."""

import numpy as np
import pytest

from showroom.errors import InputError
from showroom.synthesis.clustering import kmeans_features, silhouette


def test_silhouette_by_hand():
    # Two tight pairs far apart: a = the pair distance, b ≈ the gap, s = 1 − a/b per point.
    x = np.array([[0.0], [0.1], [10.0], [10.1]])
    s = silhouette(x, np.array([0, 0, 1, 1]))
    by_hand = np.mean([1 - 0.1 / 10.05, 1 - 0.1 / 9.95, 1 - 0.1 / 9.95, 1 - 0.1 / 10.05])
    assert s == pytest.approx(by_hand, abs=1e-12)
    assert silhouette(x, np.zeros(4, int)) == 0.0  # one cluster: no structure


def test_given_k_and_auto_find_two_blobs():
    # Two round blobs (σ = 0.05) a distance 1.4 apart: two clusters, each one blob, by either k.
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.normal(0.0, 0.05, (60, 2)), rng.normal(1.0, 0.05, (40, 2))])
    for k in (2, "auto"):
        labels, centres, info = kmeans_features(x, k)
        assert info["k"] == 2 and len(centres) == 2
        assert (labels[:60] == 0).all() and (labels[60:] == 1).all()  # numbered by size
        np.testing.assert_allclose(centres, [[0, 0], [1, 1]], atol=0.03)


def test_bad_k_is_an_input_error():
    x = np.array([[0.0], [1.0], [2.0]])
    with pytest.raises(InputError, match="regions"):
        kmeans_features(x, "x")
    with pytest.raises(InputError, match="expected 1 to 32"):
        kmeans_features(x, 40)
    with pytest.raises(InputError, match="no pixels"):
        kmeans_features(np.zeros((0, 2)))
