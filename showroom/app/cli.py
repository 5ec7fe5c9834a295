"""``showroom`` command line: one sub-command a module, each with ``add_arguments`` and ``run``.

User errors (:class:`showroom.errors.ShowroomError`) are printed as one line naming the file and
the problem, with exit status 2 and no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Iterable, Sequence

from ..errors import ShowroomError
from ..version import __version__

# name → (module, one-line summary).  A command module defines ``add_arguments(parser)``, its
# ``DESCRIPTION`` and ``run(args)`` (or actions, each with its own ``run``: common.add_action);
# build_parser makes each command's parser here, in one place.
# The summary lives here, once: ``showroom --help`` lists the commands without importing them.
COMMANDS: dict[str, tuple[str, str]] = {
    "product": ("showroom.app.cmd_product", "dress a 3-D product in recoloured fabric, render it "
                "under several lights and cross-validate every picture"),
    "regions": ("showroom.app.cmd_regions", "the candidate regions of a product (masks, a "
                "contact sheet, a table) and the automatic choice"),
    "recolour": ("showroom.app.cmd_recolour",
                 "map textured fabric images to a new colour (chapter 6.2-6.4)"),
    "fit-sigma": ("showroom.app.cmd_fit_sigma", "fit σ_n/σ_Y against the mean colour on sample "
                  "images (for 'recolour --method scaled')"),
    "analyse": ("showroom.app.cmd_analyse",
                "texture statistics: correlations, histograms, W_Y (6.5), NGTDM features"),
    "compare": ("showroom.app.cmd_compare", "colour differences between two same-size images "
                "(ΔE76, ΔE94, ΔE00, S-CIELAB)"),
    "separate": ("showroom.app.cmd_separate", "dichromatic separation: V_S, V_B (6.11), V_BR "
                 "and the alpha/beta maps (6.10)"),
    "transfer": ("showroom.app.cmd_transfer", "give a photographed object another body colour "
                 "(dichromatic model, §6.5.4)"),
    "illuminant": ("showroom.app.cmd_illuminant",
                   "fit and apply illuminant transforms T_L (chapter 6.12)"),
    "assets": ("showroom.app.cmd_assets", "generate procedural woven fabrics (height, normal, "
               "alpha, sheen maps and swatches)"),
    "preview": ("showroom.app.cmd_preview", "quick pyrender preview of a scene (headless PNG, "
                "or a window); not colorimetric"),
    "render": ("showroom.app.cmd_render", "render a scene spectrally with Mitsuba 3 (EXR in "
               "CIE XYZ, PNG in sRGB)"),
    "batch": ("showroom.app.cmd_batch", "render a catalogue (products x colourways x "
              "illuminants x views), locally or on Dask"),
    "crossval": ("showroom.app.cmd_crossval",
                 "cross-validate the image pipeline against physical (Mitsuba) renders"),
    "demo": ("showroom.app.cmd_demo",
             "run the main job on generated fabrics and write an HTML report"),
    "characterise": ("showroom.app.cmd_characterise", "characterise a display (GOG, LUT) or a "
                     "camera/scanner (from a chart photograph)"),
    "grade": ("showroom.app.cmd_grade", "textile grading of B against A: ΔE, W_Y, K_W, "
              "texture-adjusted ΔV, ISO 105-A05 grade"),
    "experiment": ("showroom.app.cmd_experiment", "psychophysics kit: generate, serve and "
                   "analyse a grey-scale experiment (§6.4.2)"),
    "serve": ("showroom.app.cmd_serve", "web showroom: products, colours and lights in the "
              "browser, previews and physical renders with their colour error"),
    "export": ("showroom.app.cmd_export",
               "write a GLB with one KHR_materials_variants variant per colourway"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's usage errors: one line, status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The ``showroom`` parser; ``commands`` names the sub-commands whose modules are imported
    and registered in full (default all); the others are listed by their summary only."""
    wanted = set(COMMANDS) if commands is None else set(commands)
    parser = _Parser(
        prog="showroom",
        description="Colour-accurate simulation of textiles: recolour, analyse, compare, render.",
    )
    parser.add_argument("--version", action="version", version=f"showroom {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log more detail")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, (module, summary) in COMMANDS.items():
        if name in wanted:
            command = importlib.import_module(module)
            p = sub.add_parser(name, help=summary,
                               description=getattr(command, "DESCRIPTION", None))
            command.add_arguments(p)
            if hasattr(command, "run"):
                p.set_defaults(run=command.run)
        else:
            sub.add_parser(name, help=summary)
    return parser


def _is_utf8(text: str) -> bool:
    """Whether an argument is text UTF-8 can hold (bytes of another encoding arrive in
    ``sys.argv`` as lone surrogates, PEP 383)."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # Only the command asked for is imported (``showroom --help`` imports none).
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser([command] if command in COMMANDS else [])
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="showroom: %(message)s",
        stream=sys.stderr,
    )
    bad = next((a for a in argv if not _is_utf8(a)), None)
    if bad is not None:  # OpenImageIO, Mitsuba and the reports take UTF-8 text only
        shown = os.fsencode(bad).decode("utf-8", errors="backslashreplace")
        print(f"showroom {args.command}: error: {shown}: not valid UTF-8 (a file name in another "
              "encoding?), which the image and model libraries cannot open; rename the file",
              file=sys.stderr)
        return 2
    try:
        return int(args.run(args) or 0)
    except ShowroomError as exc:
        print(f"showroom {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("showroom: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `showroom ... | head`: the reader left; say nothing more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as exc:  # the system refused a write (disk full, permissions on the way)
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"showroom {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
