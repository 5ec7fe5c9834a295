"""The real shoe (../shared/data/materials-variants-shoe) as the region benchmark and the region
tests use it: the truth its own colourways give, and a copy with its variants stripped.

Truth: the texels where any two of the shoe's three base-colour textures (Beach, Midnight,
Street) differ by more than 20 8-bit codes in some channel (the knit and the trims dyed with
it; the white sole and the black trims are kept by every colourway), from the files alone.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

VARIANTS = ("Beach", "Midnight", "Street")
GLTF = "MaterialsVariantsShoe.gltf"


def truth_mask(folder: Path) -> np.ndarray:
    """The texels the colourways change (module docstring), ``folder`` the shoe's glTF folder."""
    from showroom.io.images import read_image

    ims = [read_image(folder / f"diffuse{v}.jpg").encoded_rgb() * 255 for v in VARIANTS]
    diff = np.zeros(ims[0].shape[:2])
    for i in range(3):
        for j in range(i + 1, 3):
            diff = np.maximum(diff, np.abs(ims[i] - ims[j]).max(-1))
    return diff > 20


def stripped_shoe(source: Path, folder: Path, image: str) -> Path:
    """A copy in ``folder`` of the shoe in ``source`` with KHR_materials_variants removed and one
    material whose base colour is ``image``: what most users' own products look like."""
    doc = json.loads((source / GLTF).read_text())
    doc.pop("extensions", None)
    doc["extensionsUsed"] = [e for e in doc.get("extensionsUsed", [])
                             if e != "KHR_materials_variants"]
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            prim.pop("extensions", None)
    src = next(i for i, im in enumerate(doc["images"]) if im["uri"] == image)
    tex = next(i for i, t in enumerate(doc["textures"]) if t["source"] == src)
    doc["materials"] = doc["materials"][:1]
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = tex
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "shoe.gltf").write_text(json.dumps(doc))
    for f in ("MaterialsVariantsShoe.bin", "occlusionRougnessMetalness.jpg", "normal.jpg", image):
        shutil.copyfile(source / f, folder / f)
    return folder / "shoe.gltf"
