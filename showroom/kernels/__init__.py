"""The fused pixel kernels (docs/architecture.md §Kernels): numba loops over an image's stored
pixels, in parallel over rows, with no float temporaries of the image's size.

What each module owns:

* :mod:`.jit` — numba's settings for every kernel, argued once, and the thread count;
* :mod:`.layout` — an image as the kernels read it: rows of interleaved channels and an optional
  mask;
* :mod:`.code_tables` — IEC 61966-2-1 tables over integer codes: decoding (linear and log) and
  the encoding of ``log U``;
* :mod:`.luma` — brightness of integer pixels: the moments of equation (6.2)'s Y and of linear
  luminance, and the affine maps of (6.3) and (6.4);
* :mod:`.interreflection` — the interreflection method's passes on integer images: code
  histograms, the g-weighted m histogram, the synthesis of the codes;
* :mod:`.deep` — the same passes (and the linear method's synthesis) on 16-bit images, per pixel;
* :mod:`.colour_table` — 8-bit images through a table of the colours they hold;
* :mod:`.linear` — the ``linear`` method's synthesis on integer images;
* :mod:`.floats` — every mapping method's passes on half and float images;
* :mod:`.transfer` — colour transfer's passes: angle keys, the ``R_B`` selection, the two-variable
  non-negative separation and the synthesis.
* :mod:`.ciede2000` — CIEDE2000 between pairs of 8-bit sRGB colours, straight from their codes
  (the product's region check).
* :mod:`.texels` — the preview's base-colour texels: a texture's matrix map, the dither's
  rounding, the mip pyramid and the texel table's colour-matching sums (serial, without
  fastmath: the preview draws beside the renders).

Each kernel takes its mask as ``(mask, use_mask)`` (:func:`.layout.mask_args`) and runs one loop
for both cases: where a per-pixel test of the mask would keep LLVM from vectorising, the flag is a
constant of an inlined row function, so the masked and the unmasked loop compile apart from one
source (the 8-bit synthesis of :mod:`.interreflection` keeps a masked and an unmasked loop around one
inlined pixel body: one loop with the flag a constant measured 3–5 % slower unmasked).  What the methods compute (targets, region
statistics, the body colour) lives in :mod:`showroom.texture` and :mod:`showroom.synthesis`,
which call these.  Importing a module here imports numba (~0.3 s): import them where pixels are
recoloured, not at the package's top.
"""
