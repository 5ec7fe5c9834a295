"""Server-side previews: pyrender frames of a product as the visitor picked it, as PNG.

One thread owns OpenGL (an EGL context is current in one thread at a time; keeping every context
in one thread avoids switching them between threads).  A built :class:`~showroom.render.preview.
Preview` is kept per *structure* (product, variant, recoloured part, illuminant, size), its
part's colour layers rendered with its first frame: a new colour on the same structure is a
:meth:`~showroom.render.preview.Preview.recolour` in image space (milliseconds, within a code
value of a new frame: :mod:`showroom.render.preview.update`), or one frame where the part
needs it (a dye-mapped texture, the ground).  Frames stay in linear light up to the display
transform, which is applied once and encoded exactly.  Finished PNGs are kept by their full
request, identical requests in flight share one render, and at most ``max_pending`` distinct
renders wait (:class:`Busy` beyond: the caller answers 429).

By default a frame is shown as an eye adapted to the light sees it (CAT02 to D65 for the
display, as the physical renders' pictures are: :func:`adapt_to_d65`); ``adapt=False`` shows
the light's own colour cast.  The whole frame (background, stage and product) is adapted by the
one transform, and clipped only after it: frames are rendered with exposure headroom
(:func:`adaptation_headroom`) so that the light's cast does not clip a channel first.

A preview is for looking, not measuring (:data:`~showroom.render.preview.colour.PREVIEW_NOTE`):
the PNG says so in a ``tEXt`` chunk and the response in a header.
"""

from __future__ import annotations

import concurrent.futures
import functools
import hashlib
import logging
import struct
import threading
import zlib
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...colour.spaces import XYZ_to_linear_srgb, linear_srgb_to_XYZ
from ...io.spectrum_syntax import scene_under
from ...render.preview import Preview, preview_available
from ...render.preview.colour import PREVIEW_NOTE, srgb8_to_linear
from ...render.preview.update import encode_pixels
from .metamerism import light_white_XYZ
from .pick_view import dressed_materials, flow_scene, pick_applies

__all__ = ["PreviewRequest", "PreviewService", "Busy", "encode_png", "adapt_to_d65", "unadapted",
           "adaptation_headroom", "display_frame", "display_matrix"]

log = logging.getLogger("showroom.server")


class Busy(Exception):
    """Too many previews waiting."""

def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def encode_png(rgb8: np.ndarray, text: dict[str, str] | None = None, level: int = 6) -> bytes:
    """An ``(H, W, 3)`` uint8 sRGB image as PNG bytes (ISO/IEC 15948: 8-bit truecolour, filter
    0 on every row, an ``sRGB`` chunk with perceptual intent, optional Latin-1 ``tEXt``)."""
    img = np.ascontiguousarray(rgb8)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[-1] != 3:
        raise ValueError("image must be (H, W, 3) uint8!")
    h, w, _ = img.shape
    rows = np.zeros((h, w * 3 + 1), dtype=np.uint8)  # a leading 0: filter type None
    rows[:, 1:] = img.reshape(h, w * 3)
    out = [b"\x89PNG\r\n\x1a\n",
           _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)),
           _chunk(b"sRGB", b"\x00")]
    for key, value in (text or {}).items():
        out.append(_chunk(b"tEXt", key.encode("latin-1", "replace") + b"\x00"
                          + value.encode("latin-1", "replace")))
    out.append(_chunk(b"IDAT", zlib.compress(rows.tobytes(), level)))
    out.append(_chunk(b"IEND", b""))
    return b"".join(out)


@functools.lru_cache(maxsize=64)
def _adaptation_matrix(spectrum) -> np.ndarray:
    """Linear sRGB under a light → linear sRGB as seen adapted to D65: IEC 61966-2-1's
    matrices around CAT02 von Kries (CIE 159:2004) from the light's white to D65's."""
    import colour


    white = light_white_XYZ(spectrum)
    d65 = linear_srgb_to_XYZ(np.ones(3))  # sRGB's own white, Y = 1
    cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(white, d65, transform="CAT02")
    to_xyz = linear_srgb_to_XYZ(np.eye(3)).T  # columns: the primaries' XYZ
    from_xyz = XYZ_to_linear_srgb(np.eye(3)).T
    return from_xyz @ cat @ to_xyz


def adapt_to_d65(rgb8: np.ndarray, spectrum, headroom: float = 1.0) -> np.ndarray:
    """An 8-bit sRGB frame lit by ``spectrum`` shown as an eye adapted to that light sees it
    (:func:`_adaptation_matrix`; the physical renders' display images are adapted the same
    way), clipped to the sRGB gamut.  ``headroom``: the frame was rendered at ``1/headroom``
    of its exposure (:func:`adaptation_headroom`), so its linear values are multiplied back
    before the adaptation and only the adapted picture is clipped."""
    return display_frame(srgb8_to_linear(rgb8), spectrum, headroom, adapt=True)


def unadapted(rgb8: np.ndarray, headroom: float = 1.0) -> np.ndarray:
    """The frame at its full exposure (``headroom`` as in :func:`adapt_to_d65`), clipped."""
    if headroom == 1.0:
        return rgb8

    return display_frame(srgb8_to_linear(rgb8), None, headroom, adapt=False)


def display_frame(linear: np.ndarray, spectrum, headroom: float = 1.0,
                  adapt: bool = True) -> np.ndarray:
    """A frame in linear light (a preview's :meth:`~showroom.render.preview.Preview.linear`,
    rendered at ``1/headroom`` of its exposure) as the 8-bit sRGB picture shown: multiplied
    back by ``headroom``, adapted to D65 from ``spectrum``'s white where ``adapt``
    (:func:`adapt_to_d65`), clipped and encoded (IEC 61966-2-1, exactly:
    :func:`~showroom.render.preview.update.encode_srgb8`)."""
    linear = np.asarray(linear, dtype=np.float64)
    flat = np.ascontiguousarray(linear.reshape(-1, 3))
    out = np.empty(flat.shape, dtype=np.uint8)
    encode_pixels(flat, None, display_matrix(spectrum, headroom, adapt), out)
    return out.reshape(linear.shape)


def display_matrix(spectrum, headroom: float = 1.0, adapt: bool = True) -> np.ndarray:
    """The 3×3 linear map from a frame rendered with ``headroom`` to the display's linear sRGB
    (:func:`display_frame`)."""
    m = _adaptation_matrix(spectrum) if adapt else np.eye(3)
    return m * float(headroom)


@functools.lru_cache(maxsize=64)
def adaptation_headroom(spectrum) -> float:
    """How far below full exposure a frame lit by ``spectrum`` is rendered so that nothing
    the adapted picture shows within the sRGB gamut is clipped before the adaptation: with
    ``M`` of :func:`_adaptation_matrix`, an adapted pixel ``a`` in ``[0, 1]³`` comes from
    ``u = M⁻¹ a``, whose largest channel is at most ``max_i Σ_j max(M⁻¹_ij, 0)``.  Clipping the
    unadapted frame first (the light's cast takes a channel past 1 on a bright floor or
    background under A) would tint what should look neutral after adaptation: the red channel
    of a white under A clipped, then lowered by the adaptation, shows cyan."""
    inverse = np.linalg.inv(_adaptation_matrix(spectrum))
    return float(max(1.0, np.clip(inverse, 0.0, None).sum(axis=1).max()))


@dataclass(frozen=True)
class PreviewRequest:
    """What to preview: a :class:`~.catalogue.Product`, a :class:`~.catalogue.Part`, a
    :class:`~.choices.ColourChoice`, an :class:`~.choices.Illuminant`, a frame size and, for a
    picked colour on a glTF product, the variant ``base`` it goes over (None: the default) and
    the numbered candidate ``region`` it dyes (None: the product's own region), as the 3-D
    view's."""
    product: Any
    part: Any
    colour: Any
    illuminant: Any
    width: int
    height: int
    adapt: bool = True
    base: str | None = None
    region: int | None = None

    @property
    def structure(self) -> tuple:
        c = self.colour  # the variant on show: the product's, or the one a dye goes over
        variant = c.variant if c.kind == "variant" else self.base if c.kind == "dye" else None
        return (self.product.id, variant, self.part.id if c.kind == "dye" else None,
                self.region if c.kind == "dye" else None, self.illuminant.key, self.width,
                self.height)

    @property
    def key(self) -> tuple:
        return (*self.structure, self.colour.key, self.adapt)


class _Entry:
    def __init__(self, preview, picked, headroom: float = 1.0):
        self.preview = preview
        self.picked = picked  # the materials a picked dye dresses (pick_view.dressed_materials)
        self.headroom = headroom
        self.shown: dict[bool, np.ndarray] = {}  # adapt → the picture of the preview's frame
        self.reference = preview.info()["reference_illuminant"]

    def picture(self, spectrum, adapt: bool, changed) -> np.ndarray:
        """The frame as shown (:func:`display_frame`), the kept picture brought up to date
        on the ``changed`` flat pixel indices only (None: the whole frame changed)."""
        p = self.preview
        if p.colour != "exact":
            frame = p.frame()
            return (adapt_to_d65(frame, spectrum, self.headroom) if adapt
                    else unadapted(frame, self.headroom))
        if changed is None:
            self.shown.clear()
        shown = self.shown.get(adapt)
        if shown is None:
            shown = self.shown[adapt] = display_frame(p.linear_view(), spectrum,
                                                      self.headroom, adapt)
        elif len(changed):
            encode_pixels(p.linear_view().reshape(-1, 3), changed,
                          display_matrix(spectrum, self.headroom, adapt), shown.reshape(-1, 3))
        for other in [k for k in self.shown if k != adapt]:  # brought up to date when asked
            self.shown.pop(other)
        return shown.copy()


class PreviewService:
    """Previews for a :class:`~.catalogue.Catalogue` (module docstring).

    ``max_scenes`` built previews are kept (least recently used dropped), ``max_images`` PNGs,
    and at most ``max_pending`` distinct renders wait.  :meth:`submit` returns a
    ``concurrent.futures.Future`` of ``(png bytes, etag, info)``.
    """
    def __init__(self, catalogue, *, max_scenes: int = 4, max_images: int = 256,
                 max_pending: int = 64):
        self.catalogue = catalogue
        self.max_scenes = int(max_scenes)
        self.max_images = int(max_images)
        self.max_pending = int(max_pending)
        self._executor = concurrent.futures.ThreadPoolExecutor(
            max_workers=1, thread_name_prefix="showroom-preview")
        # PNG encoding beside the OpenGL thread (zlib lets go of the interpreter lock).
        self._encoder = concurrent.futures.ThreadPoolExecutor(
            max_workers=2, thread_name_prefix="showroom-png")
        self._lock = threading.Lock()
        self._previews: OrderedDict[tuple, _Entry] = OrderedDict()  # touched in the GL thread
        self._images: OrderedDict[tuple, tuple] = OrderedDict()
        self._inflight: dict[tuple, concurrent.futures.Future] = {}
        self._closed = False
        self.rendered = 0

    # -- the API (any thread)

    def cached(self, request: PreviewRequest):
        with self._lock:
            hit = self._images.get(request.key)
            if hit is not None:
                self._images.move_to_end(request.key)
            return hit

    def submit(self, request: PreviewRequest) -> concurrent.futures.Future:
        key = request.key
        with self._lock:
            if self._closed:
                raise Busy("the preview service is shutting down")
            hit = self._images.get(key)
            if hit is not None:
                done: concurrent.futures.Future = concurrent.futures.Future()
                done.set_result(hit)
                return done
            shared = self._inflight.get(key)
            if shared is not None:
                return shared
            if len(self._inflight) >= self.max_pending:
                raise Busy(f"{len(self._inflight)} previews are waiting; try again shortly")
            fut: concurrent.futures.Future = concurrent.futures.Future()
            self._executor.submit(self._render, request, fut)
            self._inflight[key] = fut
        fut.add_done_callback(functools.partial(self._finished, key))
        return fut

    def available(self) -> tuple[bool, str]:
        """Whether pyrender can render here (checked once, in the OpenGL thread)."""
        return self._executor.submit(preview_available).result()

    def close(self) -> None:
        with self._lock:
            self._closed = True
        try:
            self._executor.submit(self._close_all).result(timeout=10)
        except Exception:  # noqa: BLE001 - shutting down: nothing more to do
            log.debug("preview contexts not closed cleanly", exc_info=True)
        self._executor.shutdown(wait=False, cancel_futures=True)
        self._encoder.shutdown(wait=False, cancel_futures=True)
        with self._lock:
            waiting = list(self._inflight.values())
        for fut in waiting:  # their jobs were dropped with the executors
            if not fut.done():
                try:
                    fut.set_exception(Busy("the preview service is shutting down"))
                except concurrent.futures.InvalidStateError:  # finished meanwhile
                    pass

    # -- internals

    def _finished(self, key, fut) -> None:
        with self._lock:
            self._inflight.pop(key, None)
            if fut.cancelled() or fut.exception() is not None:
                return
            self._images[key] = fut.result()
            while len(self._images) > self.max_images:
                self._images.popitem(last=False)

    def _close_all(self) -> None:
        while self._previews:
            _, entry = self._previews.popitem()
            entry.preview.close()

    def _entry(self, request: PreviewRequest) -> _Entry:
        """The kept preview of the request's structure, or a new one: a glTF product on the
        product flow's stage, a picked colour on a textured part as the product flow's own
        texture (:func:`~.pick_view.flow_scene`: one preview per colour, since the texture is
        the colour), on a part without one as the product flow's factor stage dresses it
        (recoloured in image space: :func:`~.pick_view.dressed_materials`)."""
        cat = self.catalogue
        textured = request.colour.kind == "dye" and request.product.kind == "gltf" and \
            pick_applies(cat.scene(request.product.id), request.part)
        skey = (*request.structure, request.colour.key) if textured else request.structure
        entry = self._previews.get(skey)
        if entry is not None:
            self._previews.move_to_end(skey)
            return entry
        flow = flow_scene(cat, request.product, request.colour, request.part, request.base,
                          request.width / request.height, request.region)
        scene, picked = flow.scene, list(flow.dyed)
        scene = scene_under(scene, request.illuminant.spectrum).with_size(request.width,
                                                                             request.height)
        # Both views come from one frame rendered with headroom (adaptation_headroom).
        headroom = adaptation_headroom(request.illuminant.spectrum)
        entry = _Entry(Preview(scene, request.width, request.height, exposure=1.0 / headroom),
                       picked, headroom)
        if request.colour.kind == "dye":  # the part's colour layers, once, with the first frame
            for name in picked:
                entry.preview.prepare_recolour(name)
        self._previews[skey] = entry
        while len(self._previews) > self.max_scenes:
            _, old = self._previews.popitem(last=False)
            old.preview.close()
        return entry

    def _render(self, request: PreviewRequest, fut: concurrent.futures.Future) -> None:
        """In the OpenGL thread: the picture of ``request``, handed to an encoder thread that
        completes ``fut`` with ``(png, etag, info)``."""
        if not fut.set_running_or_notify_cancel():
            return
        try:
            entry = self._entry(request)
            preview = entry.preview
            changed = None
            if request.colour.kind == "dye" and entry.picked:
                # each dressed material's dye and sheen as flow_scene makes them for this
                # colour: image space where it can be; a changed sheen: a frame
                dressed, parts = dressed_materials(self.catalogue, request.product,
                                                   request.colour, request.part,
                                                   request.base), []
                for name in entry.picked:
                    preview.recolour(name, dressed[name].dye, sheen=dressed[name].sheen)
                    parts.append(preview.last_changed)
                if parts and all(p is not None for p in parts):
                    changed = np.unique(np.concatenate(parts)) if len(parts) > 1 else parts[0]
            image = entry.picture(request.illuminant.spectrum, request.adapt, changed)
            info = {"clipped": preview.clipped_materials(),
                    "reference_illuminant": entry.reference}
            self.rendered += 1
            self._encoder.submit(self._encode, image, info, fut)
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting request
            fut.set_exception(exc)

    @staticmethod
    def _encode(image: np.ndarray, info: dict, fut: concurrent.futures.Future) -> None:

        try:
            # zlib level 3: a third of level 6's time for a third more bytes, on loopback
            png = encode_png(image, {"Software": "showroom", "Comment": PREVIEW_NOTE}, level=3)
            etag = '"' + hashlib.sha1(png).hexdigest()[:20] + '"'
            fut.set_result((png, etag, info))
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting request
            fut.set_exception(exc)
