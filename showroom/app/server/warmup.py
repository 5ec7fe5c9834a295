"""The showroom made ready before its first visitor: :class:`Warmup`.

A colour picked on a glTF product is made by the product flow's own stage (:mod:`.pick_view`):
the product loaded, its fabric region found (15–25 s on a 2-core machine the first time), the
recolour kernels loaded from numba's on-disk cache, the texture decoded.  Left to the first
request, a visitor waited 20–28 s for the first colour.  ``showroom serve`` starts a
:class:`Warmup` with the application (``ServerOptions.warm_up``): in a thread of its own it

1. loads the scene of every glTF product (what the page asks for first, its parts and
   variants),
2. loads every glTF product of the catalogue as the pick loads it (:func:`~.pick_view.
   pick_setup`: kept in memory for the route) in the file's own colourway, and makes one colour
   on the first of them as the page asks for it (its GLB, then a further colour's preview and
   texture for the swap, :mod:`.texture_swap`, whose kept work on the region is then ready:
   the kernels, the PNG writer and the GLB writer run once); a product whose part has no
   texture (its colour is its material's factor, as the velvet sofa's) is loaded, one GLB of
   it made (:func:`~.viewer.product_glb`) and one factor swap asked under the reference light
   and under A (:func:`~.texture_swap.view_factors`: a light's adaptation of a material loads
   the texels' spectral tables with its first call, 0.4-0.6 s); then it starts the
   colour-recovery workers (:class:`~.choices.DyeRecovery`: a spawned process each, whose
   first recovery imports the colour science: a named dye waits for it, a colour text does
   not), after the first colour's work so that they do not take its cores,
3. finds the region of every other colourway of each product, which the on-disk cache of
   :mod:`showroom.pipeline.disk_cache` keeps (keyed by the files' content), so a later pick in
   that colourway loads it in a fraction of a second,
4. lists each product's candidate regions, which pointing at the product picks from
   (:func:`~.region_pick.product_regions`, on disk too),
5. once ready and the recovery workers have made their first colour, warms the render workers
   (Mitsuba, a spawned process each: :meth:`~.jobs.JobQueue.warm_all`), whose imports and first
   render would otherwise take the two cores from the first colours.

Its progress is logged (``showroom.server.warmup``, shown by ``serve`` without ``--verbose``) and
is :meth:`Warmup.status`, which ``GET /api/health`` reports as ``warmup``: ``warming`` with the
steps done and the one under way, then ``ready``.  A request that arrives meanwhile is answered
as before; one that needs a region being found waits for that one search
(:func:`~showroom.pipeline.disk_cache.cached` runs each step once at a time).  A product that
fails to load is noted in the status and skipped.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from concurrent.futures import wait as wait_futures
from dataclasses import dataclass
from typing import Any

from ...errors import InputError, ShowroomError
from ...pipeline.load import load_product
from ...pipeline.options import ProductOptions
from ...pipeline.texture import REFERENCE_LIGHT
from .choices import canonical_colour, parse_colour, resolve_illuminant
from .pick_view import PICK_REGIONS, part_key, pick_applies, pick_glb, pick_setup
from .region_pick import product_regions
from .texture_swap import view_factors, view_texture
from .viewer import product_glb

__all__ = ["Warmup", "WARM_COLOURS"]

log = logging.getLogger("showroom.server.warmup")

# Colours made once while warming (a mid grey and a mid blue in CIELAB), one per recovery worker
# too: what they make is thrown away.
WARM_COLOURS = ("lab:50,0,0", "lab:50,0,-30", "lab:50,20,0", "lab:50,-20,0")
LATER_WAIT_S = 60.0  # the longest :attr:`Warmup.later` waits for the recovery workers


@dataclass(frozen=True)
class _Step:
    """One unit of warming: ``what`` in words; ``product``, its ``part`` and ``base`` (its
    colourway; None: the file's own); ``mode`` ``pick`` (loaded into the pick's own store),
    ``disk`` (its region found for the on-disk cache only), ``point`` (its candidate regions,
    which pointing at the product picks from, :mod:`.region_pick`) or ``plain`` (a product the
    pick does not dress, its colour a material's factor: one GLB made)."""
    what: str
    product: Any = None
    part: Any = None
    base: str | None = None
    mode: str = "pick"


class Warmup:
    """Warms ``catalogue`` (a :class:`~.catalogue.Catalogue`) and ``dyes`` (a
    :class:`~.choices.DyeRecovery`, or None) in a daemon thread from :meth:`start` (module
    docstring); ``later``: callables run once warming has ended and the recovery workers have
    made their first colour (the render workers' warming, :meth:`~.jobs.JobQueue.warm_all`)."""

    def __init__(self, catalogue: Any, dyes: Any = None, later: tuple = ()) -> None:
        self.catalogue = catalogue
        self.dyes = dyes
        self.later = tuple(later)
        self._recovering: list = []  # the recovery workers' first colours (futures)
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._state: dict[str, Any] = {"state": "off", "done": 0, "total": 0, "step": "",
                                       "seconds": 0.0, "failed": []}
        self._t0 = time.monotonic()

    # -- the status ------------------------------------------------------------------------

    def status(self) -> dict:
        """``{"state", "done", "total", "step", "seconds", "failed": [text, ...]}``: ``state``
        ``off`` (not started), ``warming`` or ``ready``; ``seconds`` since the start, or what
        warming took."""
        with self._lock:
            out = dict(self._state, failed=list(self._state["failed"]))
        if out["state"] == "warming":
            out["seconds"] = round(time.monotonic() - self._t0, 2)
        return out

    def _set(self, **values: Any) -> None:
        with self._lock:
            self._state.update(values)

    def wait(self, timeout: float | None = None) -> bool:
        """Whether warming has ended (waiting up to ``timeout`` seconds)."""
        return self._ready.wait(timeout)

    # -- running ---------------------------------------------------------------------------

    def start(self) -> None:
        """Start warming in a daemon thread (once)."""
        if self._thread is not None:
            return
        _show_progress()
        self._t0 = time.monotonic()
        self._set(state="warming", step="starting")
        self._thread = threading.Thread(target=self._run, name="showroom-warmup", daemon=True)
        self._thread.start()

    def close(self, timeout: float = 1.0) -> None:
        """Stop after the step under way (a region search is not interrupted: the thread is a
        daemon and ends with the process)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

    def _run(self) -> None:
        try:
            # the products' scenes first (what the page asks for first), then each product's
            # pick made ready; the recovery workers (a dye's reflectance: a spawned process
            # importing the colour science each, which a colour text on a texture does not
            # wait for) only then, so that they do not take the cores from the first colour;
            # one at once where a product's colour is a factor (its first colour waits for it)
            steps = self._plan()
            self._set(total=len(steps))
            picks = sum(1 for s in steps if s.mode in ("pick", "plain"))
            started = 1 if any(s.mode == "plain" for s in steps) else 0
            workers = max(1, int(getattr(self.dyes, "workers", 1)))
            if started:
                self._start_recovery(0, 1)
            made = False
            for i, step in enumerate(steps):
                if self._stop.is_set():
                    break
                if i == picks:
                    self._start_recovery(started, workers)
                self._set(step=step.what)
                t = time.monotonic()
                try:
                    self._load(step)
                    if not made and step.mode == "pick":
                        self._colour(step)
                        made = True
                except ShowroomError as exc:
                    self._failed(f"{step.what}: {exc}")
                except Exception as exc:  # noqa: BLE001 - a product that fails is noted
                    self._failed(f"{step.what}: {type(exc).__name__}: {exc}")
                self._set(done=i + 1)
                log.info("showroom: warm-up %d/%d %s (%.1f s)", i + 1, len(steps), step.what,
                         time.monotonic() - t)
            if picks >= len(steps):
                self._start_recovery(started, workers)
        finally:
            seconds = round(time.monotonic() - self._t0, 2)
            self._set(state="ready", step="", seconds=seconds)
            self._ready.set()
            log.info("showroom: ready for visitors (warm-up %.1f s)", seconds)
        self._run_later()

    def _failed(self, text: str) -> None:
        log.warning("showroom: warm-up: %s", text)
        with self._lock:
            self._state["failed"].append(text)

    def _run_later(self) -> None:
        """:attr:`later`, once the recovery workers have made their first colour (each imports
        the colour science: a product's first factor colour waits for the first of them) or a
        minute has passed."""
        wait_futures(self._recovering, timeout=LATER_WAIT_S)
        for call in self.later:
            if self._stop.is_set():
                return
            try:
                call()
            except Exception as exc:  # noqa: BLE001 - noted, the warm-up goes on
                self._failed(f"{getattr(call, '__name__', call)}: {type(exc).__name__}: {exc}")

    def _start_recovery(self, first: int, end: int) -> None:
        """Recovery workers ``first`` to ``end - 1`` started, each by a recovery of its own (a
        spawned process imports what recovering needs with its first)."""
        if self.dyes is None:
            return
        for key in WARM_COLOURS[first:end]:
            try:
                self._recovering.append(self.dyes.submit(key))
            except Exception as exc:  # noqa: BLE001 - a pool that will not start: noted
                self._failed(f"colour recovery: {type(exc).__name__}: {exc}")
                return

    def _plan(self) -> list[_Step]:
        """Every glTF product: its own colourway first (all products), then each variant of
        those whose first part the pick dresses, then their candidate regions."""
        cat = self.catalogue
        first, later, last = [], [], []
        for product in cat.products():
            if product.kind != "gltf":
                continue
            try:
                scene = cat.scene(product.id)
                part = cat.part(product.id, None)
            except Exception as exc:  # noqa: BLE001 - a product that does not load is noted
                self._failed(f"{product.id}: {type(exc).__name__}: {exc}")
                continue
            if not pick_applies(scene, part):
                first.append(_Step(f"{product.id}: a colour", product, part, None, "plain"))
                continue
            first.append(_Step(f"{product.id}: region", product, part, None, "pick"))
            later += [_Step(f"{product.id} ({v}): region", product, part, v, "disk")
                      for v in product.variants]
            last.append(_Step(f"{product.id}: candidate regions", product, part, None,
                              "point"))
        return first + later + last

    def _load(self, step: _Step) -> None:
        cat = self.catalogue
        cache = cat.cache_dir / "product"
        if step.mode == "pick":  # in the route's own store
            pick_setup(step.product, step.part, step.base, cache)
        elif step.mode == "disk":  # on disk only: the route's store keeps a few, the visitor's
            load_product(step.product.path, cache, ProductOptions(
                part=part_key(step.part), regions=PICK_REGIONS, variant=step.base))
        elif step.mode == "point":  # what pointing at the product picks from (hover)
            product_regions(step.product.path, step.base)
        else:  # the GLB writer of a factor colour, and a recovered dye's colour science
            product_glb(cat, step.product, parse_colour(WARM_COLOURS[0], step.product.variants),
                        step.part)
            self._factors(step)

    def _factors(self, step: _Step) -> None:
        """One factor swap as the page asks for it (``GET /api/products/{id}/factors``) under
        the reference light and under A, whose adaptation of the material loads the colour
        tables a first request under a light other than the reference would wait for."""
        choice = canonical_colour(WARM_COLOURS[1], step.product.variants)
        for key in (REFERENCE_LIGHT, "A"):
            try:
                view_factors(self.catalogue, step.product, choice, step.part, None,
                             resolve_illuminant(key))
            except InputError:  # not one factor material: the page loads GLBs
                return

    def _colour(self, step: _Step) -> None:
        """One colour made as the page asks for it: its GLB (the first colour on a product),
        then a further colour's preview and texture (the texture swap): the kernels, the PNG
        and GLB writers, and the region's kept work (:func:`~.texture_swap.kept_region`)."""
        choice = canonical_colour(WARM_COLOURS[0], step.product.variants)
        pick_glb(self.catalogue, step.product, choice, step.part, "warm-up", step.base)
        again = canonical_colour(WARM_COLOURS[1], step.product.variants)
        light = resolve_illuminant(REFERENCE_LIGHT)
        for preview in (True, False):
            try:
                view_texture(self.catalogue, step.product, again, step.part, step.base, None,
                             light, preview)
            except InputError:  # the pick is more than a texture: the page loads GLBs
                return


def _show_progress() -> None:
    """Warm-up progress on standard error where nothing above shows INFO (``serve`` logs
    warnings only unless ``--verbose``)."""
    if log.isEnabledFor(logging.INFO) or log.handlers:
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
