"""glTF 2.0 / GLB files, read and written: geometry, PBR materials, KHR_materials_sheen and
KHR_materials_variants.

The file's JSON is read with pygltflib; the geometry of every primitive of every node in the
default scene is decoded from its accessors here (numpy views of the binary buffers) and handed
over as a ``trimesh.Trimesh`` with the node's world matrix baked in.  Doing the accessors here,
rather than through ``trimesh.load``, keeps an explicit (node, primitive) ↔ material ↔ variant
mapping, which trimesh's geometry naming does not expose; tests/test_gltf.py checks the geometry
against trimesh's own loader.

Conventions carried into :mod:`showroom.model`:

* texture coordinates are flipped to a bottom-left origin, ``v = 1 − v_glTF`` (as trimesh does);
  ``KHR_texture_transform`` is conjugated by that flip so that a texture lands where it did;
* ``baseColorFactor`` is linear Rec. 709 RGB (glTF 2.0 §3.9.2); as a dye it becomes the constant
  spectrum of its value where the three channels are equal, else a reflectance recovered from it
  (Jakob 2019, D65, 2°: marked ``estimated``);
* ``roughnessFactor`` is perceptual roughness r; the GGX α is r² (glTF 2.0 Appendix B);
* a material with KHR_materials_sheen becomes a ``"fabric"``, any other a ``"plastic"`` (the glTF
  dielectric BRDF is a diffuse base under a GGX coat of IOR 1.5, or KHR_materials_ior's), both
  with ``brdf = "gltf"`` (renderers use glTF's Fresnel-mix BRDF, not a layered coat);
* ``metallicRoughnessTexture`` (green: roughness, blue: metallic), ``occlusionTexture`` (with its
  strength and texture-coordinate set: TEXCOORD_1 is kept for it), ``sheenRoughnessTexture``
  are carried as textures; ``normalTexture.scale`` as the normal map's factor.

Embedded images (GLB buffer views, data URIs) are written once into a cache folder named after the
file's content hash, so that every back-end can open them by path.

One module a step: :mod:`~showroom.io.gltf.container` (the GLB container, its checks and the
low-level editing of a document), :mod:`~showroom.io.gltf.references` (index references checked),
:mod:`~showroom.io.gltf.read` (the records and the reader), :mod:`~showroom.io.gltf.to_model` (the
step into the scene model), :mod:`~showroom.io.gltf.write` (a scene model as GLB),
:mod:`~showroom.io.gltf.colourways` (the colourways file), :mod:`~showroom.io.gltf.export`
(colourways as KHR_materials_variants) and :mod:`~showroom.io.gltf.product` (a dressed product as
GLB).  Import from the module that owns a name; this package's ``__init__`` imports nothing.
"""

