"""Regions of a product: which texels (or parts) are the fabric the user means to recolour.

Each cue is its own module and a pure function of arrays and model values
(docs/regions.md):

* :mod:`~showroom.region.variants`: the texels that differ between a glTF's
  KHR_materials_variants textures (the product's own colourways);
* :mod:`~showroom.region.charts`: the UV islands of the mesh rasterised to texel labels, so a
  region is built from whole charts and never bleeds across a chart boundary;
* :mod:`~showroom.region.texture_cues`: fabric or not from texture statistics (W_Y, NGTDM),
  colour clusters and the material maps (roughness, metalness) of the texture;
* :mod:`~showroom.region.parts`: the glTF parts and materials, with their readable names;
* :mod:`~showroom.region.combine`: the numbered candidates of a product and the automatic
  choice with its reason;
* :mod:`~showroom.region.measure`: what a recolouring did against its region (texels changed
  outside it, its share of the atlas, the materials and colour clusters it spans).
"""
