"""The showroom API's request bodies and limits: what a client may send, checked by pydantic
before a route runs (an invalid value is answered 422 naming the field)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["MAX_JOB_SAMPLES", "MAX_JOB_LIGHTS", "MAX_DRESS_COLOURWAYS", "JOB_ID", "FILE_NAME",
           "PRODUCT_ID", "Lights", "Width", "Height", "Seed", "Tolerance", "RoomItem", "RoomRequest",
           "DressRequest", "JobRequest"]

# A job's width × height × spp at most (about a minute of llvm_ad_spectral on these CPUs).
MAX_JOB_SAMPLES = 40_000_000
# Lights one job renders side by side (each pair compared).
MAX_JOB_LIGHTS = 6
# Colourways one photo-dress job makes (each rendered under each light).
MAX_DRESS_COLOURWAYS = 4
# Path parameters: a job's id, a file a job wrote, a product's id.
JOB_ID = r"^[0-9a-f]{32}$"
FILE_NAME = r"^[a-z0-9][a-z0-9-]*\.(png|exr|json)$"
PRODUCT_ID = r"^[a-z0-9][a-z0-9-]*$"

# The fields every render request shares, with their limits in one place (each request gives
# its own default).
Lights = Annotated[list[str], Field(min_length=1, max_length=MAX_JOB_LIGHTS)]
Width = Annotated[int, Field(ge=16, le=640, strict=True)]
Height = Annotated[int, Field(ge=16, le=480, strict=True)]
Seed = Annotated[int, Field(ge=0, le=2**31 - 1, strict=True)]
Tolerance = Annotated[float, Field(gt=0, le=20, allow_inf_nan=False)]


class RoomItem(BaseModel):
    """A product placed in a room, in its variant or a picked colour on a part."""

    model_config = ConfigDict(extra="forbid")

    product: str = Field(max_length=100)
    colour: str = Field("original", max_length=200)
    part: str | None = Field(None, max_length=200)


class RoomRequest(BaseModel):
    """A room render: the room (a scene product) in one of its colourways, products placed in
    it, under one to six lights."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    room: str = Field(max_length=100)
    room_colour: str = Field("original", max_length=200)
    items: list[RoomItem] = Field(default_factory=list, max_length=3)
    illuminants: Lights = Field(default_factory=lambda: ["D65"])
    width: Width = 160
    height: Height = 120
    spp: int = Field(16, ge=1, le=4096, strict=True)
    seed: Seed = 0
    tolerance: Tolerance = 1.0


class DressRequest(BaseModel):
    """Dress a product with an uploaded fabric photograph (the ``showroom product`` flow)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    product: str = Field(max_length=100)
    photo: str = Field(max_length=80)
    part: str | None = Field(None, max_length=200)
    mask: str | None = Field(None, max_length=80)
    regions: Literal["auto"] | None = None
    colourways: dict[str, str] = Field(min_length=1, max_length=MAX_DRESS_COLOURWAYS)
    illuminants: Lights = Field(default_factory=lambda: ["D65"])
    width: Width = 96
    height: Height = 72
    spp: int = Field(8, ge=1, le=1024, strict=True)
    seed: Seed = 0
    preview_only: bool = Field(False, strict=True)


class JobRequest(BaseModel):
    """A physical render: the product as picked, under one light or two (then compared)."""

    # Numbers are numbers: JSON true or "16" is refused for an integer, NaN and ±Infinity
    # (which Python's JSON reader accepts, and 1e400 becomes) for any number.
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    product: str = Field(max_length=100)
    colour: str = Field("original", max_length=200)
    part: str | None = Field(None, max_length=200)
    # The 3-D view's colourway a picked colour goes over, and the numbered region it dyes
    # (None: the file's default variant, the product's own region), as model.glb takes them.
    base: str | None = Field(None, max_length=200)
    region: int | None = Field(None, ge=1, le=10000)
    illuminants: Lights = Field(default_factory=lambda: ["D65", "A"])
    width: Width = 96
    height: Height = 72
    spp: int = Field(16, ge=1, le=4096, strict=True)
    seed: Seed = 0
    tolerance: Tolerance = 1.0
