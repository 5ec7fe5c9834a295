"""k-means clustering of feature vectors, with the number of clusters chosen by the silhouette
(docs/architecture.md §Synthesis, step 7).

:func:`kmeans_features` is k-means (``scipy.cluster.vq.kmeans2``: Lloyd 1982, k-means++ seeding of
Arthur & Vassilvitskii 2007, a fixed seed so a run is reproducible); with ``k="auto"`` the number of
clusters is the one of ``2..k_max`` with the largest mean silhouette (Rousseeuw 1987,
:func:`silhouette`), kept only where that silhouette reaches :data:`SILHOUETTE_STRUCTURE` = 0.5 ("a
reasonable structure", Kaufman & Rousseeuw 1990 §2.2), one cluster otherwise; a ``k`` with a
cluster smaller than :data:`MIN_CLUSTER_FRACTION` of the points is not considered.  The features
are the caller's: body hue for :mod:`.segmentation`, chromaticity for the dichromatic-planes
estimate of :mod:`.illuminant_colour`, texture cues for the product regions.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import InputError

__all__ = ["SILHOUETTE_STRUCTURE", "MIN_CLUSTER_FRACTION", "SEED", "kmeans_features", "silhouette"]

SILHOUETTE_STRUCTURE = 0.5  # Kaufman & Rousseeuw (1990): 0.51-0.70 "a reasonable structure"
# A k whose smallest cluster holds fewer pixels than this fraction is not considered: slivers of
# edge or highlight-rim pixels would otherwise win the silhouette against one large cluster.
MIN_CLUSTER_FRACTION = 0.02
_FIT_SAMPLES = 20000  # k-means is fitted on at most this many pixels (evenly strided)
_SILHOUETTE_SAMPLES = 1500  # silhouettes on at most this many (O(n²) distances)
SEED = 20261212  # the default seed of k-means++ (a run is reproducible)


def _kmeans(x: np.ndarray, k: int, rng, iterations: int = 100):
    # SciPy's k-means: k-means++ seeding (Arthur & Vassilvitskii 2007), then Lloyd's iterations
    # (Lloyd 1982).  An empty cluster keeps its centre (SciPy warns; nothing is lost).  SciPy is
    # imported here, where it is used: importing it costs more than a command's start-up.
    from scipy.cluster.vq import kmeans2

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "One of the clusters is empty", UserWarning)
        centres, labels = kmeans2(np.asarray(x, dtype=np.float64), int(k), iter=iterations,
                                  minit="++", missing="warn", rng=rng)
    return labels, centres


def silhouette(x: np.ndarray, labels: np.ndarray) -> float:
    """Mean silhouette width (Rousseeuw 1987) of points ``(n, d)`` with cluster ``labels``."""
    ids, own = np.unique(labels, return_inverse=True)
    if len(ids) < 2:
        return 0.0
    x = np.asarray(x, dtype=np.float64)
    sq = (x * x).sum(axis=1)
    d = np.sqrt(np.maximum(sq[:, None] + sq[None, :] - 2.0 * (x @ x.T), 0.0))
    onehot = (own[:, None] == np.arange(len(ids))[None, :]).astype(np.float64)
    sums = d @ onehot  # (n, k): distance sums to each cluster
    sizes = onehot.sum(axis=0)
    rows = np.arange(len(x))
    a = sums[rows, own] / np.maximum(sizes[own] - 1, 1)  # mean distance to the others in its own
    mean_other = sums / sizes[None, :]
    mean_other[rows, own] = np.inf
    b = mean_other.min(axis=1)  # mean distance to the nearest other cluster
    top = np.maximum(a, b)
    s = np.where(top > 0, (b - a) / np.where(top > 0, top, 1.0), 0.0)
    s[sizes[own] == 1] = 0.0  # singletons score 0 (Rousseeuw 1987)
    return float(s.mean())


def kmeans_features(x, k: int | str = "auto", k_max: int = 6, seed: int = SEED):
    """k-means of feature vectors ``(N, d)``; ``k="auto"`` by the silhouette criterion.

    Returns ``(labels (N,), centres (k, d), info)`` with clusters numbered by decreasing size;
    ``info`` holds the criterion and, for ``k="auto"``, the silhouette of each ``k`` tried.
    """
    x = np.asarray(x, dtype=np.float64)
    if len(x) == 0:
        raise InputError("no pixels to segment")
    step = max(len(x) // _FIT_SAMPLES, 1)
    fit = x[::step]
    rng = np.random.default_rng(seed)
    if k == "auto":
        sub = fit[:: max(len(fit) // _SILHOUETTE_SAMPLES, 1)]
        distinct = len(np.unique(np.round(sub, 9), axis=0))
        scores = {}
        best = (1, None)
        for kk in range(2, max(k_max, 2) + 1):
            if kk > distinct:
                break
            labels, centres = _kmeans(fit, kk, np.random.default_rng(seed))
            if np.bincount(labels, minlength=kk).min() < MIN_CLUSTER_FRACTION * len(fit):
                continue  # a sliver (a highlight rim, an edge) is not a dye
            sub_labels = ((sub[:, None, :] - centres[None]) ** 2).sum(-1).argmin(axis=1)
            scores[kk] = silhouette(sub, sub_labels)
            if scores[kk] > (scores[best[0]] if best[0] in scores else -1):
                best = (kk, centres)
        k_chosen = best[0] if best[0] in scores and scores[best[0]] >= SILHOUETTE_STRUCTURE else 1
        info = {"k": k_chosen, "criterion": f"largest mean silhouette over k = 2..{k_max} "
                f"(Rousseeuw 1987) with every cluster ≥ {100 * MIN_CLUSTER_FRACTION:g} % of the "
                f"pixels; one cluster unless it reaches {SILHOUETTE_STRUCTURE}",
                "silhouettes": {str(kk): round(s, 4) for kk, s in scores.items()}}
        centres = best[1] if k_chosen > 1 else fit.mean(axis=0, keepdims=True)
    else:
        try:
            k_chosen = int(k)
        except (TypeError, ValueError):
            raise InputError(f"number of regions {k!r}: expected a whole number or "
                             "'auto'") from None
        if not 1 <= k_chosen <= 32:
            raise InputError(f"number of regions {k_chosen}: expected 1 to 32")
        if k_chosen > len(np.unique(np.round(fit, 9), axis=0)):
            raise InputError(f"{k_chosen} regions asked for but the pixels have fewer distinct "
                             "colours")
        _, centres = _kmeans(fit, k_chosen, rng) if k_chosen > 1 else (None, fit.mean(0)[None])
        info = {"k": k_chosen, "criterion": "given"}
    labels = ((x[:, None, :] - centres[None]) ** 2).sum(-1).argmin(axis=1)
    order = np.argsort(-np.bincount(labels, minlength=len(centres)), kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[labels], centres[order], info
