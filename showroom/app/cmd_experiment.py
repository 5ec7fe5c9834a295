"""``showroom experiment generate|serve|analyse``: the psychophysics kit (Shen & Xin §6.4.2).

``serve`` runs the grading page on FastAPI and uvicorn, as ``showroom serve`` does, bound to the
loopback interface by default.  It serves the experiment folder's page, ``design.json`` and ``images/``
(nothing else), gives each observer their trial order (``GET /api/session?observer=ID``) and
takes answers (``POST /api/answers``), saved atomically under ``answers/<observer>.json``.  Bad
requests get ``{"error": ..., "field": ...}`` with status 400.
"""

from __future__ import annotations

import logging
from pathlib import Path

from ..characterisation.display_profile import load_display_profile
from ..errors import InputError
from ..perception.experiment import (
    DEFAULT_TEXTURES,
    ExperimentOptions,
    generate_experiment,
    load_design,
)
from ..perception.experiment_analysis import analyse_experiment, write_experiment_plots
from ..perception.experiment_answers import load_all_answers
from .common import (
    add_action,
    add_actions,
    add_json_argument,
    add_server_arguments,
    print_json,
    progress,
    square_size,
)

log = logging.getLogger("showroom")


DESCRIPTION = """
Texture and perceived colour difference (Shen & Xin §6.4.2): generate stimuli (colour centres ×
textures × ΔL* pairs) and the ISO 105-A02 grey scale through a display profile, run the grading
page on a local server, and analyse the answers (ΔV_t,W (6.7), K_W (6.8), Table 6.2 slopes, PF/3
accuracy and repeatability).
"""


def add_arguments(p) -> None:
    ex = add_actions(p, "action")

    g = add_action(ex, "generate", run_generate, help="write the stimuli, design.json and the page")
    g.add_argument("-o", "--output", required=True, metavar="EXPDIR",
                   help="new (or empty) experiment folder")
    g.add_argument("--display", metavar="PROFILE",
                   help="display profile JSON (showroom characterise display); default sRGB")
    g.add_argument("--repeats", type=int, default=2, help="gradings of each pair (default 2)")
    g.add_argument("--seed", type=int, default=0, help="seed of textures and orders")
    g.add_argument("--centres", help="comma-separated colour centres (grey,red,yellow,green,"
                   "blue, or NAME=L/a/b); default all five")
    g.add_argument("--textures", default=",".join(DEFAULT_TEXTURES),
                   help="comma-separated textures: flat, PATTERN[@STRENGTH] "
                   f"(default {','.join(DEFAULT_TEXTURES)})")
    g.add_argument("--steps", default="5", help="comma-separated |ΔL*| of the pairs (default 5)")
    g.add_argument("--size", type=square_size, metavar="N", default=160,
                   help="patch size in pixels, a square (default 160)")
    g.add_argument("--yarn-px", type=float, default=10.0, help="yarn spacing in pixels")
    g.add_argument("--grade-step", type=float, default=0.5, choices=[0.5, 0.25],
                   help="grades offered: half steps (default) or quarter steps")
    g.add_argument("--observers", default="",
                   help="comma-separated observer ids whose orders to record in the design")
    g.add_argument("--blank-ms", type=int, default=500,
                   help="blank interval before each pair in ms (default 500)")
    add_json_argument(g, "print a JSON summary")

    s = add_action(ex, "serve", run_serve, help="serve the page and collect answers")
    s.add_argument("expdir", metavar="EXPDIR")
    add_server_arguments(s, 8765)

    a = add_action(ex, "analyse", run_analyse,
                   help="ΔV_t,W, K_W, Table 6.2 slopes, accuracy, repeatability")
    a.add_argument("expdir", metavar="EXPDIR")
    add_json_argument(a, "print one JSON object")
    a.add_argument("--plots", metavar="DIR", help="write Figs 6.9 and 6.10 as PNG into DIR")


def _split(text: str) -> list[str]:
    return [t.strip() for t in str(text).split(",") if t.strip()]


def run_generate(args) -> int:

    profile = None
    if args.display:
        profile = load_display_profile(args.display)
    try:
        steps = [float(s) for s in _split(args.steps)]
    except ValueError:
        raise InputError(f"--steps {args.steps!r}: expected comma-separated numbers") from None
    centres = None
    if args.centres:
        # NAME=L/a/b on the command line (commas separate centres)
        centres = [c.replace("/", ",") for c in _split(args.centres)]
    options = ExperimentOptions(
        centres=centres, textures=_split(args.textures), steps=steps, repeats=args.repeats,
        seed=args.seed, size=args.size, yarn_px=args.yarn_px, grade_step=args.grade_step,
        observers=_split(args.observers), blank_ms=args.blank_ms)
    design = generate_experiment(
        args.output, options, display=profile,
        display_source=Path(args.display).name if args.display else "",
        progress=lambda jobs: progress(jobs, desc="stimuli"),
    )
    for note in design["notes"]:
        log.warning("%s", note)
    summary = {
        "experiment": str(args.output),
        "design_id": design["id"],
        "pairs": len(design["pairs"]),
        "gradings_per_observer": len(design["pairs"]) * design["repeats"],
        "screen": design["screen"]["kind"],
        "W_Y": {t: v["W_Y_by_centre"] for t, v in design["textures"].items()},
        "notes": design["notes"],
    }
    if args.json:
        print_json(summary)
    else:
        print(f"{args.output}: {summary['pairs']} pairs × {design['repeats']} repeats, "
              f"screen {summary['screen']}; serve with: showroom experiment serve {args.output}")
    return 0


# --- server ---------------------------------------------------------------------------------


def make_server(expdir, host: str = "127.0.0.1", port: int = 0):
    """The experiment in ``expdir`` on FastAPI and uvicorn, like ``showroom serve`` (not started:
    call ``serve_forever``); ``port`` 0 picks a free port (``server.server_address``).  See
    :mod:`showroom.app.experiment_server`."""
    from .experiment_server import ExperimentServer  # FastAPI and uvicorn: only to serve

    return ExperimentServer(expdir, host, port)


def run_serve(args) -> int:
    server = make_server(args.expdir, args.host, args.port)
    host, port = server.server_address[:2]
    print(f"experiment {server.design['id']} at http://{host}:{port}/ (Ctrl-C stops); answers "
          f"go to {Path(args.expdir) / 'answers'}", flush=True)
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        log.warning("listening on %s: other machines can reach this server", args.host)
    try:
        server.serve_forever()
    finally:
        server.server_close()
    return 0


# --- analysis ---------------------------------------------------------------------------------


def run_analyse(args) -> int:

    design = load_design(args.expdir)
    answers, notes = load_all_answers(args.expdir, design)
    result = analyse_experiment(design, answers, notes)
    plots = []
    if args.plots:
        plots = [str(p) for p in write_experiment_plots(result, args.plots)]
    out = result.to_dict()
    out["plots"] = plots
    if args.json:
        print_json(out)
        return 0
    print(f"{len(result.observers)} observer(s): {', '.join(result.observers)}")
    print(f"{'centre':8} {'texture':10} {'|ΔL*|':>5} {'W_Y':>7} {'ΔV_t,W':>7} {'K_W':>6}")
    for r in result.K_W:
        kw = "-" if r["K_W"] is None else f"{r['K_W']:.3f}"
        print(f"{r['centre']:8} {r['texture']:10} {r['abs_delta_L']:5g} {r['W_Y']:7.2f} "
              f"{r['delta_V_tw']:7.3f} {kw:>6}")
    fit_sets = [("K_W", result.slopes["K_W"])] + [
        (f"ΔV_t,W (|ΔL*| {m})", f) for m, f in result.slopes["delta_V_tw"].items()]
    for what, fits in fit_sets:
        for scope, f in fits.items():
            r_text = "-" if f["r"] is None else f"{f['r']:.3f}"
            print(f"slope of {what} against W_Y, {scope}: {10 * f['slope']:+.4f} per 10 units "
                  f"(intercept {f['intercept']:.3f}, r {r_text})")

    def pf(res) -> str:
        return "-" if res is None else f"{res['PF3']:.1f}"

    for o in result.observers:
        print(f"observer {o}: accuracy PF/3 {pf(result.observer_accuracy.get(o))}, "
              f"repeatability PF/3 {pf(result.repeatability.get(o))}")
    for n in result.notes:
        print(f"note: {n}")
    for p in plots:
        print(f"plot: {p}")
    return 0
