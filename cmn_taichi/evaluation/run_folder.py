"""An evaluation's output folder as a small database: its settings (``run.json``), its records
(``episodes.jsonl``, whole jobs only, each line checked when read back), the jobs' times, the
figures, and the rules by which a run resumes there, joins it, or is refused."""

from __future__ import annotations

import json
import math
import shutil
import sys
from pathlib import Path

from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import METHODS
from cmn_taichi.files import canonical, dumps, read_json, shape_error, write_atomically
from cmn_taichi.folders import append_text, check_output_folder, holds_files, refuse_links

RECORDS, RUN, RESULTS, TABLE, FIGURES, TIMES = (
    "episodes.jsonl",
    "run.json",
    "results.json",
    "table.md",
    "figures",
    "times.json",
)
RECORD_SHAPE: dict[str, type | tuple] = {"house": str, "mpp": str, "method": str, "episode": int}
OUTCOME_SHAPE: dict[str, type | tuple] = {"success": bool, "spl": float}
"""What every line of episodes.jsonl holds at least, with its type: the job and episode, and
its outcome where it ran (a dropped episode says why instead)."""


class RunFolder:
    """The output folder of a run: the records of an earlier run there with the same settings
    and inputs (to resume), or none.

    A folder holding a run with other settings or inputs is refused unless ``force``, and even
    then left as it is until the new run writes its first batch (:meth:`append`), so that a run
    that fails to start loses nothing; so is ``run.json``, so that a failed start leaves no run
    behind to refuse the corrected command. A method with parameters of its own (``methods``,
    kept under run.json's ``methods``) joins an earlier run; one that ran there with other
    parameters is refused, as other settings are.

    Attributes:
        resumed: records of an earlier run were found, and the run goes on from them.
    """

    def __init__(
        self, out: Path, settings: dict, force: bool, methods: dict, counts: dict[str, int]
    ):
        # in the form run.json gives back, so that a tuple compares equal to its list
        settings, methods = canonical(settings), canonical(methods)
        self.out, self.settings, self.started = out, settings, False
        self.methods = methods
        self.replace = False
        self.resumed = False
        self.records: list[dict] = []
        self.made_by: dict | None = None  # the version, commit and date of the run's start
        run_file = out / RUN
        check_output_folder(out)
        refuse_links(out, (RECORDS, RUN, RESULTS, TABLE, TIMES, FIGURES))
        if run_file.is_file():
            try:
                previous = read_json(run_file, "run settings")
            except CmnError:
                previous = None  # refused below as a run with other settings, or replaced
            earlier = previous.pop("methods", {}) if isinstance(previous, dict) else {}
            if isinstance(previous, dict):  # who made the run is kept, never compared
                self.made_by = previous.pop("made_by", None)
            if not isinstance(earlier, dict):
                previous, earlier = None, {}
            changed = [m for m, p in methods.items() if earlier.get(m, p) != p]
            same = _continues(previous, settings)
            if changed and same and not force:
                raise CmnError(
                    f"{out} holds {changed[0]} episodes run with other parameters; pass --force "
                    "to replace the run, or choose another --out"
                )
            if not same or changed:
                if not force:
                    what = what_differs(previous, settings)
                    raise CmnError(
                        f"{out} holds a run with other {what}; pass --force to replace it, or "
                        "choose another --out"
                    )
                self.replace = True
            else:
                self.started = True
                self.records = _read_records(out / RECORDS, counts)
                self.resumed = bool(self.records)
                self.methods = {**earlier, **methods}
                assert isinstance(previous, dict)  # _continues checked it
                inputs = {**previous["inputs"], **settings["inputs"]}
                self.settings = {**settings, "inputs": inputs}
                if self.methods != earlier or inputs != previous["inputs"]:
                    self._write_run()  # a method joins the run, maybe with an input of its own
        elif holds_files(out) and not force:
            raise CmnError(f"{out} is not empty and holds no evaluation; choose another --out")

    def append(self, batch: list[dict], figures: dict[str, bytes], seconds: float) -> None:
        """Add a finished job's records (and its figures: file name, PNG bytes) to the
        folder, starting the run's files on the first, and its time to times.json."""
        if not self.started:
            self.out.mkdir(parents=True, exist_ok=True)
            if self.replace:
                for name in (RECORDS, RESULTS, TABLE, TIMES):
                    (self.out / name).unlink(missing_ok=True)
                shutil.rmtree(self.out / FIGURES, ignore_errors=True)
            self._write_run()
            self.started = True
        append_text(self.out / RECORDS, "".join(dumps(r) + "\n" for r in batch))
        self.records += batch
        first = batch[0]
        times = read_times(self.out)
        times[f"{first['house']} {first['mpp']} {first['method']}"] = round(seconds, 3)
        write_atomically(self.out / TIMES, dumps(times, indent=2) + "\n")
        for name, data in figures.items():
            write_atomically(self.out / FIGURES / name, data)

    def finish(self, houses: list[str]) -> list[dict]:
        """Every record of the run, rewritten in one order (house as ``houses`` lists them,
        MPP, method as the method table lists them, episode), so that the folder holds the
        same bytes however its jobs were spread and in whatever order they finished."""
        records = sorted_records(self.records, houses)
        if records != self.records:
            write_atomically(self.out / RECORDS, "".join(dumps(r) + "\n" for r in records))
            self.records = records
        return records

    def _write_run(self) -> None:
        """run.json: the settings, the methods' parameters, and the version, commit and date
        of the run's first start (a method joining later keeps them)."""
        from cmn_taichi.provenance import made_by

        if self.made_by is None or self.replace:
            self.made_by = made_by()
        run = {**self.settings, "methods": self.methods} if self.methods else dict(self.settings)
        run["made_by"] = self.made_by
        write_atomically(self.out / RUN, dumps(run, indent=2) + "\n")


def sorted_records(records: list[dict], houses: list[str]) -> list[dict]:
    """``records`` in the one order a run folder keeps them: house as ``houses`` lists them,
    MPP, method as the method table lists them, episode."""
    mpps = sorted({r["mpp"] for r in records}, key=float)
    order = {
        "house": {h: i for i, h in enumerate(houses)},
        "mpp": {m: i for i, m in enumerate(mpps)},
        "method": {m: i for i, m in enumerate(METHODS)},
    }
    return sorted(
        records,
        key=lambda r: (
            order["house"].get(r["house"], len(houses)),
            r["house"],
            order["mpp"][r["mpp"]],
            order["method"].get(r["method"], len(METHODS)),
            r["method"],
            r["episode"],
        ),
    )


def read_times(out: Path) -> dict[str, float]:
    """Seconds each finished job of the run in ``out`` took ("house MPP method": seconds)."""
    try:
        times = read_json(out / TIMES, "job times") or {}
    except CmnError:
        return {}  # a cache of the jobs' times: rebuilt as jobs finish
    return {k: v for k, v in times.items() if isinstance(v, (int, float))}


def _continues(previous: dict | None, settings: dict) -> bool:
    """Whether a run of ``settings`` continues the run whose run.json (less its ``methods``)
    is ``previous``: the same settings, and the same digest of every input both name. A method
    may read an input the earlier run had no use for (rmn-step-model its 0.15 m model), and
    joins the run with it."""
    if not isinstance(previous, dict) or not isinstance(previous.get("inputs"), dict):
        return previous == settings
    before, now = previous["inputs"], settings["inputs"]
    return _others(previous) == _others(settings) and all(
        before[k] == now[k] for k in before.keys() & now.keys()
    )


def _others(run: dict) -> dict:
    return {k: v for k, v in run.items() if k != "inputs"}


def what_differs(previous: dict | None, settings: dict) -> str:
    """The settings (or inputs) of run.json ``previous`` that ``settings`` changes, each named
    with both values, for the message that refuses the folder."""
    if not isinstance(previous, dict):
        return "settings (its run.json is unreadable)"
    before, now = _others(previous), _others(settings)
    if before == now:
        inputs_before, inputs_now = previous.get("inputs"), settings.get("inputs", {})
        if not isinstance(inputs_before, dict):
            return "inputs (its run.json names none)"
        changed = sorted(k for k in inputs_before.keys() & inputs_now.keys()
                         if inputs_before[k] != inputs_now[k])  # fmt: skip
        what = ", ".join(changed) or "a mesh, map or the code's defaults"
        return f"inputs ({what} changed)"
    names = sorted(before.keys() | now.keys())
    differ = [
        f"{k}: {json.dumps(before.get(k))} there, {json.dumps(now.get(k))} now"
        for k in names
        if before.get(k) != now.get(k)
    ]
    return "settings (" + "; ".join(differ) + ")"


def is_record(value) -> bool:
    """Whether ``value`` is a whole episode record (a line of episodes.jsonl)."""
    if shape_error(value, RECORD_SHAPE) is not None:
        return False
    try:
        if not math.isfinite(float(value["mpp"])):
            return False
    except ValueError:
        return False
    outcome: dict[str, type | tuple] = {"dropped": str} if "dropped" in value else OUTCOME_SHAPE
    return shape_error(value, outcome) is None


def _read_records(path: Path, counts: dict[str, int]) -> list[dict]:
    """Records of whole batches only (``counts``: a batch's episodes, by house): a batch cut
    short by an interruption, or one with a damaged line (not a record of :func:`is_record`,
    or one episode twice), is run again, and the file rewritten without it; a warning counts
    the damaged lines."""
    if not path.is_file():
        return []
    data = path.read_bytes()
    records, damaged = _parse(data)
    interrupted = bool(data.split(b"\n")[-1].strip())  # a run cut short leaves it unended
    if damaged > interrupted:
        print(
            f"warning: {path}: {damaged} damaged lines; their (house, MPP, method) jobs run again",
            file=sys.stderr,
        )
    groups: dict = {}
    for r in records:
        groups.setdefault((r["method"], r["mpp"], r["house"]), []).append(r)
    whole = [
        r
        for key, g in groups.items()
        if len(g) == counts.get(key[2]) and len({r["episode"] for r in g}) == len(g)
        for r in g
    ]
    text = "".join(dumps(r) + "\n" for r in whole)
    if text.encode() != data:
        write_atomically(path, text)
    return whole


def read_records(folder: Path) -> list[dict]:
    """Every well-formed record of the run folder ``folder`` (a finished run's, in its order).

    Raises:
        CmnError: the folder holds no run.
    """
    path = Path(folder) / RECORDS
    if not (Path(folder) / RUN).is_file() or not path.is_file():
        raise CmnError(f"{folder} holds no evaluation (no {RUN} and {RECORDS})")
    return _parse(path.read_bytes())[0]


def _parse(data: bytes) -> tuple[list[dict], int]:
    """The records of an episodes.jsonl's bytes (lines of :func:`is_record`), and how many
    other lines hold something."""
    records, damaged = [], 0
    for line in data.split(b"\n"):
        try:
            record = json.loads(line)
        except (UnicodeDecodeError, json.JSONDecodeError):
            record = None
        if is_record(record):
            records.append(record)
        elif line.strip():
            damaged += 1
    return records, damaged
