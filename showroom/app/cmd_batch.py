"""``showroom batch CATALOGUE.toml -o OUTDIR``: every product × colourway × illuminant (× view)
of a catalogue, on a local process pool or Dask, cached by content and resumable."""

from __future__ import annotations

from ..errors import InputError
from .batch import run_batch
from .batch_catalogue import load_catalogue
from .batch_executors import open_executor
from .common import add_json_argument, print_json


DESCRIPTION = """
Render every product x colourway x illuminant (x view) of a catalogue file
(catalogues/README.md) into OUTDIR/renders: EXR (linear CIE XYZ), PNG (sRGB) and a sidecar JSON
with the job's content hash and the outputs' checksums. A rerun renders only what is missing,
corrupt or whose inputs changed; an interrupted run resumes. Writes OUTDIR/manifest.json,
manifest.csv and index.html (a contact sheet). Exit status 1 when some job failed (the manifest
says why), 2 for a bad catalogue.
"""


def add_arguments(p) -> None:
    p.add_argument("catalogue", metavar="CATALOGUE", help="a catalogue file (TOML)")
    p.add_argument("-o", "--output", metavar="OUTDIR", required=True,
                   help="output folder (created; an existing one must come from showroom batch)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="local process pool of N workers (default: one per CPU)")
    where.add_argument("--dask-local", type=int, metavar="N",
                       help="a Dask LocalCluster of N worker processes on loopback")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="an existing Dask cluster (workers must see the input files at the "
                       "same paths)")
    p.add_argument("--threads", type=int, default=1,
                   help="renderer threads per worker (default 1: bit-identical images on every "
                   "executor; more threads vary the last bits)")
    p.add_argument("--retries", type=int, default=2,
                   help="times a job is retried when its worker process dies (default 2)")
    p.add_argument("--dry-run", action="store_true",
                   help="list the jobs and which are cached; render nothing")
    add_json_argument(p, "print a JSON summary")


def run(args) -> int:

    for name in ("workers", "dask_local", "threads"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise InputError(f"--{name.replace('_', '-')} {v}: must be at least 1")
    if args.retries < 0:
        raise InputError(f"--retries {args.retries}: must not be negative")
    catalogue = load_catalogue(args.catalogue)
    executor = None
    if not args.dry_run:
        executor = open_executor(args.workers, scheduler=args.scheduler,
                                 dask_local=args.dask_local, threads=args.threads,
                                 retries=args.retries)
    try:
        summary = run_batch(catalogue, args.output, executor, retries=args.retries,
                            dry_run=args.dry_run, progress=None if not args.verbose else True)
    finally:
        if executor is not None:
            executor.close()
    if args.json:
        print_json({**summary.to_dict(), "manifest": summary.manifest,
                    "contact_sheet": summary.contact_sheet,
                    **({"jobs_list": summary.records} if args.dry_run else {})})
    elif args.dry_run:
        for r in summary.records:
            print(f"{r['status']:>9}  {r['id']}")
        todo = sum(r["status"] != "cached" for r in summary.records)
        print(f"{len(summary.records)} jobs, {todo} to render")
    else:
        redone = ", ".join(f"{v} {k}" for k, v in summary.redone.items())
        print(f"{summary.jobs} outputs: {summary.rendered} rendered"
              f"{f' ({redone})' if redone else ''}, {summary.cached} cached, "
              f"{summary.failed} failed in {summary.wall_s:.1f} s ({summary.executor})")
        print(f"manifest: {summary.manifest}; contact sheet: {summary.contact_sheet}")
    return 1 if summary.failed else 0
