"""Psychophysics kit, part two: the trial order and the observers' answers.

Every observer grades every pair of an experiment (:mod:`showroom.perception.experiment`)
``repeats`` times, once per sitting; within a sitting the order and the side the sample is shown
on are random, from a generator seeded by the design's seed and the observer's id
(:func:`trial_order`), so a session can be resumed and re-created.  Answers are checked field by
field (:func:`validate_submission`, :class:`SubmissionError` names the field) and kept one file
per observer in the experiment's ``answers/`` folder, written atomically (:func:`save_answers`).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, TypeGuard

import numpy as np

from ..errors import InputError
from ..io.jsonio import write_json

__all__ = [
    "ANSWERS_FORMAT",
    "trial_order",
    "SubmissionError",
    "validate_observer",
    "validate_submission",
    "read_answers",
    "save_answers",
    "load_all_answers",
]

ANSWERS_FORMAT = "showroom experiment answers"
_OBSERVER = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


def validate_observer(observer: object) -> str:
    """``observer`` as a valid observer id (1-64 letters, digits, ``_ - .``), else a
    :class:`SubmissionError` on the ``observer`` field."""
    if not isinstance(observer, str) or not _OBSERVER.fullmatch(observer):
        raise SubmissionError("observer", "an observer id is 1-64 letters, digits, '_', '-' or "
                              "'.', starting with a letter or digit")
    return observer


def trial_order(design: dict, observer: str) -> list[dict]:
    """The trials of ``observer``: sitting by sitting, each a seeded random order of the pairs."""
    validate_observer(observer)
    key = int.from_bytes(hashlib.sha256(observer.encode()).digest()[:8], "big")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(design["seed"]), key])))
    ids = [p["id"] for p in design["pairs"]]
    trials: list[dict[str, Any]] = []
    for repeat in range(1, int(design["repeats"]) + 1):
        order = rng.permutation(len(ids))
        sides = rng.integers(0, 2, len(ids))
        for i, side in zip(order, sides):
            trials.append({"trial": len(trials) + 1, "pair": ids[int(i)], "repeat": repeat,
                           "sample_side": "left" if side else "right"})
    return trials


class SubmissionError(InputError):
    """A bad answer submission; ``field`` names the offending field (``answers[2].grade``)."""
    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.reason = message


def validate_submission(design: dict, payload: object) -> tuple[str, list[dict]]:
    """Check a posted ``{"observer", "design_id", "answers": [...]}``; the observer and records.

    Every answer needs ``pair`` (an id of the design), ``repeat`` (1 … repeats) and ``grade`` (one
    of the design's grades); ``trial`` (a positive integer), ``sample_side`` (left/right) and
    ``response_ms`` (≥ 0) are optional.  Raises :class:`SubmissionError` naming the field.
    """
    if not isinstance(payload, dict):
        raise SubmissionError("body", "expected a JSON object")
    unknown = sorted(set(payload) - {"observer", "design_id", "answers"})
    if unknown:
        raise SubmissionError(unknown[0], "unknown field")
    observer = validate_observer(payload.get("observer"))
    if "design_id" in payload and payload["design_id"] != design["id"]:
        raise SubmissionError("design_id", f"these answers are for design "
                              f"{payload['design_id']!r}, not this experiment's {design['id']!r}")
    answers = payload.get("answers")
    if not isinstance(answers, list) or not answers:
        raise SubmissionError("answers", "expected a non-empty list")
    if len(answers) > 10 * len(design["pairs"]) * int(design["repeats"]):
        raise SubmissionError("answers", "too many answers")
    pair_ids = {p["id"] for p in design["pairs"]}
    grades = [float(g) for g in design["grades"]]
    records = []
    for k, a in enumerate(answers):
        where = f"answers[{k}]"
        if not isinstance(a, dict):
            raise SubmissionError(where, "expected an object")
        extra = sorted(set(a) - {"pair", "repeat", "grade", "trial", "sample_side",
                                 "response_ms"})
        if extra:
            raise SubmissionError(f"{where}.{extra[0]}", "unknown field")
        if a.get("pair") not in pair_ids:
            raise SubmissionError(f"{where}.pair", f"unknown pair id {a.get('pair')!r}")
        rep = a.get("repeat")
        if not _is_int(rep) or not 1 <= rep <= int(design["repeats"]):
            raise SubmissionError(f"{where}.repeat",
                                  f"expected a whole number 1-{design['repeats']}")
        g = a.get("grade")
        if isinstance(g, bool) or not isinstance(g, (int, float)) or \
                not any(abs(float(g) - x) < 1e-9 for x in grades):
            raise SubmissionError(f"{where}.grade", "expected one of "
                                  + ", ".join(f"{x:g}" for x in grades))
        rec = {"pair": a["pair"], "repeat": int(rep), "grade": float(g)}
        if "trial" in a:
            if not _is_int(a["trial"]) or a["trial"] < 1:
                raise SubmissionError(f"{where}.trial", "expected a positive whole number")
            rec["trial"] = int(a["trial"])
        if "sample_side" in a:
            if a["sample_side"] not in ("left", "right"):
                raise SubmissionError(f"{where}.sample_side", "expected 'left' or 'right'")
            rec["sample_side"] = a["sample_side"]
        if "response_ms" in a:
            v = a["response_ms"]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                    not (math.isfinite(v) and v >= 0):
                raise SubmissionError(f"{where}.response_ms", "expected a number ≥ 0")
            rec["response_ms"] = float(v)
        records.append(rec)
    return observer, records


def _is_int(v: object) -> TypeGuard[int]:
    return isinstance(v, int) and not isinstance(v, bool)


def _answers_path(folder, observer: str) -> Path:
    return Path(folder) / "answers" / f"{validate_observer(observer)}.json"


def read_answers(folder: str | Path, observer: str) -> list[dict]:
    """An observer's saved answers (empty when none)."""
    path = _answers_path(folder, observer)
    if not path.exists():
        return []
    return _read_answer_file(path)["answers"]


def _read_answer_file(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a readable answers file ({exc})", path) from None
    if not isinstance(data, dict) or data.get("format") != ANSWERS_FORMAT or \
            not isinstance(data.get("answers"), list):
        raise InputError(f"not a {ANSWERS_FORMAT!r} file", path)
    return data


def save_answers(folder: str | Path, design: dict, observer: str,
                 records: list[dict]) -> dict:
    """Merge ``records`` into the observer's file (a later answer to the same pair and repeat
    replaces the earlier one), written atomically.  Returns the file's content."""
    path = _answers_path(folder, observer)
    merged = {(a["pair"], a["repeat"]): a for a in (read_answers(folder, observer))}
    now = datetime.now(timezone.utc).isoformat(timespec="seconds")
    for r in records:
        merged[(r["pair"], r["repeat"])] = {**r, "saved": now}
    total = len(design["pairs"]) * int(design["repeats"])
    data = {
        "format": ANSWERS_FORMAT,
        "version": 1,
        "observer": observer,
        "design_id": design["id"],
        "updated": now,
        "complete": len(merged) == total,
        "answers": sorted(merged.values(), key=lambda a: (a["repeat"], a.get("trial", 0),
                                                           a["pair"])),
    }
    write_json(path, data)
    return data


def load_all_answers(folder: str | Path, design: dict) -> tuple[dict[str, list[dict]], list[str]]:
    """Every observer's answers in ``folder/answers`` (checked against the design) and notes."""
    notes = []
    out = {}
    for path in sorted((Path(folder) / "answers").glob("*.json")):
        data = _read_answer_file(path)
        if data.get("design_id") != design["id"]:
            raise InputError(f"answers for design {data.get('design_id')!r}, not this "
                             f"experiment's {design['id']!r}", path)
        try:
            observer, records = validate_submission(
                design, {"observer": data.get("observer"),
                         "answers": [{k: v for k, v in a.items() if k != "saved"}
                                     for a in data["answers"]]})
        except SubmissionError as exc:
            raise InputError(f"bad answer ({exc})", path) from None
        if not records:
            continue
        out[observer] = records
        total = len(design["pairs"]) * int(design["repeats"])
        if len(records) < total:
            notes.append(f"observer {observer}: {len(records)} of {total} gradings")
    return out, notes


