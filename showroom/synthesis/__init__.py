"""Dichromatic colour synthesis of photographed 3-D objects (chapter §6.5, docs/architecture.md §Synthesis).

A photograph of a product mixes the body (dye) colour with highlights that carry the light's colour,
``V(p) = α(p)·V_B + β(p)·V_S`` (6.10) in linear device values.  The steps, one module each:

* :mod:`.illuminant_colour` — ``V_S`` from a white patch, a user value or a named estimate;
* :mod:`.body_colour` — ``R_B``, the slopes ``η21``, ``η31``, ``V_B`` (6.11) and ``V_BR``;
* :func:`showroom.shading.separate` — ``α``, ``β`` per pixel by non-negative least squares;
* :mod:`.transfer` — the synthesis ``I1' = α1·V_B2 + β1·V_S'`` (§6.5.4), region by region, and
  :mod:`.transfer_fast`, the same by the fused kernels of :mod:`showroom.kernels.transfer`;
* :mod:`.segmentation` — regions of a multi-coloured object by clustering their body hue
  (:mod:`.clustering`, k-means with the silhouette);
* :mod:`.illuminant` — transforms to another illuminant, ``V' = T_L·V`` (6.12), and
  :mod:`.spectral`, the exact responses of known reflectances (the spectral route);
* :mod:`.plots` — the α and β maps (Fig. 6.13) and the ``R_B`` scatter with its line (Fig. 6.12).

Submodules are imported on use; this package imports nothing heavy.
"""
