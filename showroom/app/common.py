"""Helpers shared by the sub-commands: safe output paths, loading, JSON, progress."""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from pathlib import Path

from ..characterisation.display_profile import load_display_profile
from ..errors import InputError
from ..io.codec_errors import oiio_name
from ..io.images import BIT_DEPTHS, IMAGE_EXTENSIONS, read_image, read_mask
from ..io.jsonio import to_jsonable  # re-exported: the JSON helpers live in io
from ..texture.mapping import DEFAULT_METHOD, MAPPING_METHODS

__all__ = [
    "check_output",
    "check_writable",
    "progress",
    "print_json",
    "add_display_argument",
    "add_json_argument",
    "add_bit_depth_argument",
    "add_server_arguments",
    "add_image_pair_arguments",
    "add_mapping_method_argument",
    "add_mitsuba_variant_argument",
    "add_deprecated_alias",
    "add_actions",
    "add_action",
    "parse_size",
    "square_size",
    "load_display",
    "encode_for_display",
    "soft_proof",
    "read_image_pair",
    "image_pair_report",
]


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output(out: str | Path, inputs, *, image: bool = False) -> Path:
    """Check an output path before any work: refuse one of the inputs (an input is never
    overwritten) and a location that cannot be written; ``image=True`` also refuses a folder and
    a file type that cannot be written as an image.  Errors name the path as the user gave it."""
    out = Path(out)
    for i in inputs:
        if i is None:
            continue
        i = Path(i)
        if _same(out, i) or out.resolve() == i.resolve():
            raise InputError("output would overwrite an input; choose another -o", out)
    if image:
        oiio_name(out)  # a name the image library cannot write (not UTF-8), before any work
        if out.is_dir():
            raise InputError("is a folder; give an image file name", out)
        if out.suffix.lower() not in IMAGE_EXTENSIONS:
            raise InputError(f"unsupported output format {out.suffix or '(none)'}; use one of "
                             f"{', '.join(IMAGE_EXTENSIONS)}", out)
    check_writable(out)
    return out


def check_writable(out: str | Path) -> None:
    """Refuse an output whose folder cannot be created or written (tried with a probe file in
    the nearest existing folder, which is removed at once)."""
    import tempfile

    out = Path(out)
    probe = out.parent if str(out.parent) else Path(".")
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"cannot write here: {probe} is a file, not a folder", out)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".showroom-probe.", dir=probe)
    except OSError as exc:
        raise InputError(f"cannot write to the folder {probe} ({exc.strerror or exc})",
                         out) from None
    os.close(fd)
    os.unlink(tmp)


def progress(iterable, total=None, desc=None, disable=None):
    """A tqdm progress bar on stderr (quiet when stderr is not a terminal, unless forced)."""
    from tqdm import tqdm

    if disable is None:
        disable = not sys.stderr.isatty()
    return tqdm(iterable, total=total, desc=desc, disable=disable, file=sys.stderr, unit="img")


def print_json(obj) -> None:
    print(json.dumps(to_jsonable(obj), indent=2, ensure_ascii=False))


# --- soft proof on a characterised display ------------------------------------------------------

DISPLAY_NOTE = ("pixels are drive values for the display profiled in {path} ({model}), not sRGB: "
                "show the file on that display without colour management")


class _Deprecated(argparse.Action):
    """An option's old spelling: stores into the new option's ``dest`` with a note on stderr."""
    def __init__(self, option_strings, dest, new: str = "", **kwargs):
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"showroom: {option_string} is deprecated here and will be removed in the next "
              f"release; use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, values)


def add_deprecated_alias(parser, old: str, new: str, dest: str) -> None:
    """Keep ``old`` (hidden from the help) as a spelling of ``new`` for one release."""
    parser.add_argument(old, dest=dest, action=_Deprecated, new=new, help=argparse.SUPPRESS)


def add_actions(parser, dest: str):
    """The actions of a command that has several (``showroom illuminant fit|apply|...``): one
    must be given; each is made by :func:`add_action`."""
    actions = parser.add_subparsers(dest=dest, metavar="ACTION")
    actions.required = True
    return actions


def add_action(actions, name: str, run, **kwargs) -> argparse.ArgumentParser:
    """One action's parser (``help``, ``description`` in ``kwargs``); it runs ``run(args)``, as a
    command's parser runs its module's ``run`` (``showroom.app.cli.build_parser``)."""
    parser = actions.add_parser(name, **kwargs)
    parser.set_defaults(run=run)
    return parser


MAX_SIDE = 16384  # pixels a side that any --size may ask for


def parse_size(text: str | None, option: str = "--size") -> tuple[int, int] | None:
    """``--size`` of every command that renders or writes a picture: ``"640x480"`` → ``(640,
    480)``, ``"256"`` → ``(256, 256)`` (a square); None stays None."""
    if text is None:
        return None
    m = re.fullmatch(r"\s*(\d+)\s*(?:[xX×]\s*(\d+)\s*)?", str(text))
    if not m:
        raise InputError(f"{option} {text!r}: expected WIDTHxHEIGHT, e.g. 640x480 (or one "
                         "number for a square)")
    w = int(m.group(1))
    h = int(m.group(2)) if m.group(2) is not None else w
    if w < 1 or h < 1:
        raise InputError(f"{option} {text!r}: expected WIDTHxHEIGHT, e.g. 640x480 (or one "
                         "number for a square)")
    if w > MAX_SIDE or h > MAX_SIDE:
        raise InputError(f"{option} {text!r}: at most {MAX_SIDE} pixels a side")
    return w, h


def square_size(text: str) -> int:
    """An argparse ``type`` for the commands whose pictures are square (swatches, patches):
    ``"256"`` or ``"256x256"`` → 256, the same syntax as every other ``--size``."""
    try:
        size = parse_size(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[-1]) from None
    assert size is not None
    if size[0] != size[1]:
        raise argparse.ArgumentTypeError(f"{text!r}: these pictures are square; give one "
                                         "number, e.g. 256")
    return size[0]


def add_mitsuba_variant_argument(parser) -> None:
    """``--mitsuba-variant NAME``: the Mitsuba 3 variant to render with (``--variant``, its old
    spelling, still read with a deprecation note)."""
    parser.add_argument("--mitsuba-variant", metavar="NAME", dest="mitsuba_variant",
                        help="Mitsuba 3 variant, e.g. llvm_ad_spectral (default: the automatic "
                        "choice: CUDA, LLVM, else scalar)")
    add_deprecated_alias(parser, "--variant", "--mitsuba-variant (--variant names a glTF "
                         "colourway in product and regions)", "mitsuba_variant")


def add_json_argument(parser, help: str | None = "print a JSON report") -> None:
    """``--json``: print the command's report as JSON (:func:`print_json`) instead of text."""
    parser.add_argument("--json", action="store_true", help=help)


def add_bit_depth_argument(parser, default: str = "as the input") -> None:
    """``--bit-depth``: the output image's bit depth (:data:`~showroom.io.images.BIT_DEPTHS`);
    ``default`` says what it is when not given (:attr:`~showroom.io.images.Image.stored_depth`)."""
    parser.add_argument("--bit-depth", choices=list(BIT_DEPTHS),
                        help=f"output bit depth (default: {default})")


def add_server_arguments(parser, port: int) -> None:
    """``--host`` and ``--port`` of a command that serves a page (``serve``, ``experiment
    serve``): the loopback interface by default, so that only this machine reaches it."""
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default 127.0.0.1: this machine only)")
    parser.add_argument("--port", type=int, default=port,
                        help=f"port (default {port}; 0: any free one)")


def add_image_pair_arguments(parser, a: str, b: str, mask: str) -> None:
    """``A B [--mask M]``: a reference image, one of its size to set against it (both read by
    :func:`read_image_pair`) and the region that counts; the texts say each one's role."""
    parser.add_argument("image_a", metavar="A", help=a)
    parser.add_argument("image_b", metavar="B", help=b)
    parser.add_argument("--mask", help=mask)


def add_mapping_method_argument(parser) -> None:
    """``--method``/``-m``: the 2-D texture mapping method (:data:`~showroom.texture.mapping.
    MAPPING_METHODS`) of the commands that recolour a texture (recolour, product, export)."""
    parser.add_argument("--method", "-m", default=DEFAULT_METHOD,
                        help=f"2-D texture mapping: one of {', '.join(MAPPING_METHODS)} "
                        f"(default {DEFAULT_METHOD})")


def add_display_argument(parser) -> None:
    """``--display display.json``: write drive values for a characterised display (soft proof)."""
    parser.add_argument(
        "--display", metavar="display.json",
        help="soft proof: write the drive values of this characterised display (a profile from "
        "'showroom characterise display') instead of sRGB; white maps to the display's white")


def load_display(path):
    """The :class:`~showroom.characterisation.display.DisplayProfile` at ``path``, or ``None``."""
    if path is None:
        return None

    return load_display_profile(path)


def encode_for_display(linear_or_xyz, profile, *, space: str = "linear-srgb", white_xy=None,
                       dtype=None):
    """Image values → the display's drive values, normalised to [0, 1].

    ``space`` is ``linear-srgb`` (linear sRGB, white = 1: IEC 61966-2-1 to XYZ) or ``xyz``
    (relative XYZ, white ``Y = 1`` at ``white_xy``, default D65).  The route is the profile's
    inverse model (M⁻¹, then each channel's curve), media-relative: the input white becomes the
    display's white (:meth:`DisplayProfile.relative_to_drive`).  ``dtype`` ``uint8``/``uint16``
    quantises.  Returns ``(values, out_of_gamut_pixels)``; out-of-gamut colours are clipped.
    """
    import numpy as np

    v = np.asarray(linear_or_xyz, dtype=np.float64)
    if space == "linear-srgb":
        drive, out = profile.linear_srgb_to_drive(v)
    elif space == "xyz":
        drive, out = profile.relative_to_drive(v, white_xy)
    else:
        raise InputError(f"unknown space {space!r} for a display; use linear-srgb or xyz")
    values = drive / profile.max_drive
    if dtype is not None and np.dtype(dtype).kind == "u":
        top = np.iinfo(np.dtype(dtype)).max
        values = np.rint(np.clip(values, 0, 1) * top).astype(dtype)
    elif dtype is not None:
        values = values.astype(dtype)
    return values, int(np.count_nonzero(out))


def soft_proof(linear, display, profile_path, dtype):
    """Linear sRGB pixels as the drive values of a characterised display (a soft proof,
    :func:`encode_for_display`), quantised to ``dtype``.

    Returns ``(drive, record, notes)``: ``record`` is the JSON report's ``display`` entry
    (profile, model, pixels outside the gamut, the note), ``notes`` the lines that tell the user
    how to show the file.
    """
    drive, outside = encode_for_display(linear, display, dtype=dtype)
    note = DISPLAY_NOTE.format(path=profile_path, model=display.model)
    record = {"profile": str(profile_path), "model": display.model,
              "out_of_gamut_pixels": outside, "note": note}
    notes = [note] + ([f"{outside} pixel(s) outside the display's gamut, clipped"] if outside
                      else [])
    return drive, record, notes


def read_image_pair(path_a, path_b, mask_path=None):
    """Two images of one size and an optional mask; warns where a colour encoding was assumed."""
    import logging


    image_a, image_b = read_image(path_a), read_image(path_b)
    if image_a.shape != image_b.shape:
        (ha, wa), (hb, wb) = image_a.shape, image_b.shape
        raise InputError(f"images differ in size: {path_a} is {wa}x{ha}, {path_b} is {wb}x{hb}")
    mask = read_mask(mask_path, image_a.shape) if mask_path is not None else None
    for name, image in ((path_a, image_a), (path_b, image_b)):
        if image.assumed:
            logging.getLogger("showroom").warning("%s: %s", name, image.colour_note())
    return image_a, image_b, mask


def image_pair_report(args, image_a, image_b, report: dict) -> dict:
    """``report`` headed by what :func:`add_image_pair_arguments` gave and
    :func:`read_image_pair` read: the two files, the mask and each image's colour encoding."""
    return {
        "a": str(args.image_a),
        "b": str(args.image_b),
        "mask": None if args.mask is None else str(args.mask),
        "colour": {"a": image_a.colour_note(), "b": image_b.colour_note()},
        **report,
    }
