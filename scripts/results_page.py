"""Write a documentation page of the paper's tables from a reproduction's run folders, so that
no results page is typed by hand.

    python scripts/results_page.py paper --out docs/paper-tables.md [--readme README.md] [--json]

It reads each table's folder (``table_II``, ``table_III``, ``table_IV``, those present) of the
folder that ``reproduce`` wrote, summarises its records as ``evaluate`` does (SR and SPL, their
95 % intervals, episodes and houses), and writes the tables beside the paper's. The page is
stamped with who made the run (``made_by`` of its run.json files: version, commit and date,
where the run recorded them) and who wrote the page (this package's version, commit and the
date now). ``--readme`` also rewrites the headline tables of a README, between its
``<!-- paper-tables -->`` and ``<!-- /paper-tables -->`` lines; ``--cg-variants POINT AREA
PAGE`` the Task CG tables of a results page, between its ``<!-- cg-variants -->`` lines, from
two evaluate folders (point and area maps); ``--hd-variants EVERY STYLE=FOLDER ... PAGE`` the
Task HD table of a results page, between its ``<!-- hd-variants -->`` lines, from the evaluate
folder of every method on the thin style's drawings and CMN's folder of each other style;
``--buildings FOLDER PAGE`` the office tables of a results page, between its
``<!-- buildings -->`` lines, from what ``reproduce --tables buildings`` wrote;
``--sensitivity FILE PAGE`` its table of what drives the numbers, between its
``<!-- sensitivity -->`` lines, from what ``scripts/sensitivity.py --json`` printed into FILE
(with any of these, the reproduction's folder may be left out). ``--json`` prints ``tables``
(each table's rows), ``run_made_by``, ``made_by``, ``out`` and ``rewritten`` (the pages whose
sections were written).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cmn_taichi.evaluation.paper import PAPER_TABLES
from cmn_taichi.evaluation.report import summarise
from cmn_taichi.evaluation.reproduction import RUN, table_rows, tables_markdown
from cmn_taichi.provenance import made_by


def page(folder: Path) -> tuple[str, dict]:
    """The page's Markdown and what it shows."""
    parts, stamps = [], {}
    for name, table in PAPER_TABLES.items():
        run = folder / f"table_{name}"
        if not (run / "episodes.jsonl").is_file():
            continue
        records = [json.loads(line) for line in (run / "episodes.jsonl").open()]
        parts.append(table_rows(table, {"results": summarise(records)}, run))
        settings = json.loads((run / "run.json").read_text())
        stamps[name] = settings.get("made_by")
    if not parts:
        raise SystemExit(f"{folder} holds no table folder of a reproduction (table_II ...)")
    record = json.loads((folder / RUN).read_text()) if (folder / RUN).is_file() else {}
    quick = bool(record.get("settings", {}).get("quick"))
    text = tables_markdown(parts, float(record.get("seconds", 0.0)), quick)
    text = text.replace("# The paper's tables, reproduced", "# The paper's tables", 1)
    text = text.replace(f"({folder}/", "(")
    lines = [text.rstrip(), "", "## Where these numbers come from", ""]
    for name, stamp in stamps.items():
        lines.append(f"- Table {name}: {_made(stamp)}.")
    now = made_by()
    lines += [
        "",
        f"This page was written from the run's folders by `scripts/results_page.py` with "
        f"{_made(now)}.",
        "",
    ]
    shown = {"tables": {p["table"]: p["rows"] for p in parts}, "run_made_by": stamps}
    return "\n".join(lines), {**shown, "made_by": now}


BEGIN, END = "<!-- paper-tables -->", "<!-- /paper-tables -->"


def headline(shown: dict) -> str:
    """The README's compact form of the tables: SR and SPL with their intervals in brackets,
    beside the paper's."""
    from cmn_taichi.evaluation.methods import METHODS

    lines = []
    for name, table in PAPER_TABLES.items():
        if name not in shown["tables"]:
            continue
        lines += [f"**Table {name}, {table.title}**", ""]
        lines += ["| Method | MPP | SR [95 %] | paper | SPL [95 %] | paper | episodes (houses) |"]
        lines += ["|---|---:|---:|---:|---:|---:|---:|"]
        for row in shown["tables"][name]:
            mpp = "drawn" if table.task == "HD" else row["mpp"]
            label = METHODS[row["method"]].label
            if "sr" not in row:
                lines.append(f"| {label} | {mpp} | - | {row['paper_sr']:.1f} | - | "
                             f"{row['paper_spl']:.1f} | 0 |")  # fmt: skip
                continue
            sr, spl = (
                f"{row[k]:.1f} [{row[k + '_interval'][0]:.1f}-{row[k + '_interval'][1]:.1f}]"
                for k in ("sr", "spl")
            )
            lines.append(
                f"| {label} | {mpp} | {sr} | {row['paper_sr']:.1f} | {spl} | "
                f"{row['paper_spl']:.1f} | {row['episodes']} ({row['houses']}) |"
            )
        lines.append("")
    return "\n".join(lines)


def rewrite_readme(path: Path, shown: dict) -> None:
    """Replace the lines between BEGIN and END of ``path`` with :func:`headline`."""
    rewrite_between(path, BEGIN, END, headline(shown))


def rewrite_between(path: Path, begin: str, end: str, text: str) -> None:
    """Replace the lines between ``begin`` and ``end`` of ``path`` with ``text``."""
    page_text = path.read_text()
    if begin not in page_text or end not in page_text:
        raise SystemExit(f"{path} has no {begin} ... {end} lines to write the tables between")
    before, rest = page_text.split(begin, 1)
    after = rest.split(end, 1)[1]
    path.write_text(f"{before}{begin}\n\n{text}{end}{after}")


CG_BEGIN, CG_END = "<!-- cg-variants -->", "<!-- /cg-variants -->"
CG_PROTOCOL = ("rnd", "rmn", "cmn")  # the authors' protocol table: ours, then the paper's rows
CG_VARIANTS = (  # (label, run, method, which SPL)
    ("RMN, matched (ours), point maps", "point", "rmn-matched", "spl"),
    ("CMN, point maps, geodesic SPL", "point", "cmn", "spl_geodesic"),
    ("RMN, point maps, geodesic SPL", "point", "rmn", "spl_geodesic"),
    ("CMN, area maps", "area", "cmn", "spl"),
    ("RMN, area maps", "area", "rmn", "spl"),
    ("RMN, matched (ours), area maps", "area", "rmn-matched", "spl"),
)


def cg_variants(point: Path, area: Path) -> str:
    """The results page's Task CG tables from two evaluate run folders: the authors' protocol
    (``evaluate --task CG --split test --episodes 50 --seed 0 --method cmn,rmn,rmn-matched,rnd``)
    and the same with ``--coarse-method area`` (cmn, rmn, rmn-matched): ours beside the paper's
    Table III, then our variants, every cell with its 95 % interval where there is one, and who
    made each run."""
    from cmn_taichi.evaluation.methods import METHODS
    from cmn_taichi.evaluation.report import with_interval

    results, stamps = {}, {}
    for name, folder in (("point", point), ("area", area)):
        records = [json.loads(line) for line in (folder / "episodes.jsonl").open()]
        results[name] = summarise(records).get("CG", {})
        stamps[name] = json.loads((folder / "run.json").read_text()).get("made_by")
    mpps = ("0.3", "0.4", "0.5")
    header = "| {} | " + " | ".join(f"MPP = {m} SR | SPL" for m in mpps) + " |"
    rule = "|---|" + "---:|" * (2 * len(mpps))

    def cells(entry: dict | None, spl: str = "spl") -> list[str]:
        if entry is None:
            return ["-", "-"]
        return [
            with_interval(entry["sr"], entry.get("sr_interval"), "%"),
            with_interval(entry[spl], entry.get(f"{spl}_interval"), "%"),
        ]

    lines = [header.format("Method"), rule]
    for method in CG_PROTOCOL:
        row = [c for m in mpps for c in cells(results["point"].get(method, {}).get(m))]
        lines.append(f"| {METHODS[method].label} | " + " | ".join(row) + " |")
    table = PAPER_TABLES["III"]
    for method in ("cmn", "rmn"):
        row = [f"{v:.1f}%" for m in mpps for v in table.numbers[method][m]]
        lines.append(f"| {METHODS[method].label}, paper (Gibson) | " + " | ".join(row) + " |")
    lines += [
        "",
        "**Our variants** (`rmn-matched` and geodesic SPL from the run above, on its episodes, "
        "with SPL taken against the geodesic distance that every record keeps; area maps from "
        "the same command with `--coarse-method area`, whose episodes are drawn on those maps):",
        "",
        header.format("Variant"),
        rule,
    ]
    for label, run, method, spl in CG_VARIANTS:
        row = [c for m in mpps for c in cells(results[run].get(method, {}).get(m), spl)]
        lines.append(f"| {label} | " + " | ".join(row) + " |")
    lines += [
        "",
        f"Written by `scripts/results_page.py --cg-variants` from the runs (point maps: "
        f"{_made(stamps['point'])}; area maps: {_made(stamps['area'])}), with {_made(made_by())}.",
        "",
    ]
    return "\n".join(lines)


HD_BEGIN, HD_END = "<!-- hd-variants -->", "<!-- /hd-variants -->"
HD_METHODS = ("rnd", "rmn", "rmn-step-model", "mcse", "cmn")  # the run of every method


def hd_variants(every: Path, styles: dict[str, Path]) -> str:
    """The results page's Task HD table from evaluate run folders: ``every`` the run of
    :data:`HD_METHODS` on the thin style's drawings (``evaluate --task HD --split test --episodes
    50 --seed 0 --method rnd,rmn,rmn-step-model,mcse,cmn``), ``styles`` CMN's runs on the other
    styles' drawings (``--sketch-style STYLE``; any of the methods): SR and SPL with their 95 %
    intervals beside the paper's Table IV, each row's SR per house, and who made each run."""
    import numpy as np

    from cmn_taichi.config import HD_MPP
    from cmn_taichi.evaluation.methods import METHODS
    from cmn_taichi.evaluation.report import with_interval

    runs = {"thin": every, **styles}
    records, stamps = {}, {}
    for style, folder in runs.items():
        records[style] = [json.loads(line) for line in (folder / "episodes.jsonl").open()]
        settings = json.loads((folder / "run.json").read_text())
        if settings.get("sketch_style", "thin") != style:
            raise SystemExit(f"{folder} holds drawings of another style than {style}")
        stamps[style] = settings.get("made_by")
    results = {style: summarise(rows).get("HD", {}) for style, rows in records.items()}
    rows = [("thin", m) for m in HD_METHODS if m in results["thin"]]
    rows += [(style, m) for style in styles for m in HD_METHODS if m in results[style]]
    lines = ["| Method | SR [95 %] | SPL [95 %] | episodes (houses) |", "|---|---:|---:|---:|"]
    per_house, houses = [], sorted({r["house"] for r in records["thin"]})
    for style, method in rows:
        entry = results[style][method][f"{HD_MPP:g}"]
        label = METHODS[method].label + ("" if style == "thin" else f", the {style} style (ours)")
        sr = with_interval(entry["sr"], entry["sr_interval"], "%")
        spl = with_interval(entry["spl"], entry["spl_interval"], "%")
        lines.append(f"| {label} | {sr} | {spl} | {entry['episodes']} ({entry['houses']}) |")
        mine = [r for r in records[style] if r["method"] == method]
        rates = [np.mean([r["success"] for r in mine if r["house"] == h]) for h in houses]
        per_house.append(f"{label} " + " / ".join(f"{100 * v:.0f}" for v in rates))
    table = PAPER_TABLES["IV"]
    for method in table.methods:
        sr, spl = table.numbers[method][f"{HD_MPP:g}"]
        lines.append(f"| {METHODS[method].label}, paper (Gibson) | {sr:.1f}% | {spl:.1f}% | - |")
    made = "; ".join(f"{style}: {_made(stamp)}" for style, stamp in stamps.items())
    return "\n".join(
        [
            *lines,
            "",
            f"SR per house ({' / '.join(houses)}), in percent: " + "; ".join(per_house) + ".",
            "",
            f"Written by `scripts/results_page.py --hd-variants` from the runs ({made}), with "
            f"{_made(made_by())}.",
            "",
        ]
    )


BUILDINGS_BEGIN, BUILDINGS_END = "<!-- buildings -->", "<!-- /buildings -->"
SENSITIVITY_BEGIN, SENSITIVITY_END = "<!-- sensitivity -->", "<!-- /sensitivity -->"


def sensitivity(report_file: Path) -> str:
    """The results page's sensitivity table from what ``scripts/sensitivity.py --json`` printed
    (kept in ``report_file``), with the correlations with house area and who made the run."""
    import importlib.util

    # the sibling script, by its path: scripts/ is no package, nor on sys.path under CI's
    # PYTHONSAFEPATH
    spec = importlib.util.spec_from_file_location(
        "sensitivity", Path(__file__).with_name("sensitivity.py")
    )
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    shown = json.loads(report_file.read_text())
    report = shown["variants"]
    houses = len(next(iter(report.values())))
    return (
        f"{script.variant_table(report)}\n\n{script.area_correlations(report)} (by house, "
        f"the fixed set).\n\nWritten by `scripts/results_page.py --sensitivity` from "
        f"`scripts/sensitivity.py --episodes {shown['episodes']} --seed {shown['seed']} --json` "
        f"({houses} house{'s' if houses != 1 else ''}, {shown['seconds'] / 60:.0f} min; "
        f"{_made(shown.get('made_by'))}), with {_made(made_by())}.\n\n"
    )


def buildings(folder: Path) -> str:
    """The office tables of ``reproduce --tables buildings`` (its ``buildings.md``, whose
    headings become the page's sub-headings), with who made the run and who wrote the page."""
    from cmn_taichi.evaluation.buildings import RUN as BUILDINGS_RUN
    from cmn_taichi.evaluation.buildings import TABLE as BUILDINGS_TABLE

    text = (folder / BUILDINGS_TABLE).read_text()
    body = text.split("\n", 1)[1].strip().replace("\n## ", "\n### ")  # below "# CMN in ..."
    stamp = json.loads((folder / BUILDINGS_RUN).read_text()).get("made_by")
    return (
        f"{body}\n\nWritten by `scripts/results_page.py --buildings` from the run "
        f"({_made(stamp)}), with {_made(made_by())}.\n\n"
    )


def _made(stamp: dict | None) -> str:
    if not stamp:
        return "made by a version that did not record itself (before 0.2)"
    commit = f", commit {stamp['commit']}" if stamp.get("commit") else ""
    return f"cmn_taichi {stamp['version']}{commit}, {stamp['date']}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "folder", type=Path, nargs="?", default=None, help="the folder that reproduce wrote"
    )
    parser.add_argument("--out", type=Path, default=None, help="the page to write (.md)")
    parser.add_argument("--readme", type=Path, default=None, help="a README to update as well")
    parser.add_argument(
        "--cg-variants",
        nargs=3,
        type=Path,
        metavar=("POINT", "AREA", "PAGE"),
        default=None,
        help="also write the Task CG tables of PAGE (between its cg-variants lines) from the "
        "evaluate folders of point and area maps",
    )
    parser.add_argument(
        "--hd-variants",
        nargs="+",
        metavar="FOLDER",
        default=None,
        help="also write the Task HD table of PAGE (between its hd-variants lines): EVERY "
        "STYLE=FOLDER ... PAGE, EVERY the evaluate folder of every method on the thin style's "
        "drawings, then CMN's folder of each other style (e.g. filled=runs/hd_filled)",
    )
    parser.add_argument(
        "--buildings",
        nargs=2,
        type=Path,
        metavar=("FOLDER", "PAGE"),
        default=None,
        help="also write the office tables of PAGE (between its buildings lines) from the "
        "folder of reproduce --tables buildings",
    )
    parser.add_argument(
        "--sensitivity",
        nargs=2,
        type=Path,
        metavar=("FILE", "PAGE"),
        default=None,
        help="also write the sensitivity table of PAGE (between its sensitivity lines) from "
        "the JSON that scripts/sensitivity.py --json printed into FILE",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    if (args.folder is None) != (args.out is None):
        parser.error("give the reproduction's folder and --out together")
    others = (args.cg_variants, args.hd_variants, args.buildings, args.sensitivity)
    if args.folder is None and not any(others):
        parser.error(
            "nothing to write: give a reproduction's folder, --cg-variants, --hd-variants, "
            "--buildings or --sensitivity"
        )
    rewritten = []
    if args.cg_variants is not None:
        point, area, target = args.cg_variants
        rewrite_between(target, CG_BEGIN, CG_END, cg_variants(point, area))
        rewritten.append(str(target))
    if args.hd_variants is not None:
        if len(args.hd_variants) < 2:
            parser.error("--hd-variants takes EVERY [STYLE=FOLDER ...] PAGE")
        every, *named, target = args.hd_variants
        if not all("=" in n for n in named):
            parser.error("--hd-variants: each other style's folder is STYLE=FOLDER")
        styles = {n.split("=", 1)[0]: Path(n.split("=", 1)[1]) for n in named}
        rewrite_between(Path(target), HD_BEGIN, HD_END, hd_variants(Path(every), styles))
        rewritten.append(target)
    if args.buildings is not None:
        folder, target = args.buildings
        rewrite_between(target, BUILDINGS_BEGIN, BUILDINGS_END, buildings(folder))
        rewritten.append(str(target))
    if args.sensitivity is not None:
        report_file, target = args.sensitivity
        rewrite_between(target, SENSITIVITY_BEGIN, SENSITIVITY_END, sensitivity(report_file))
        rewritten.append(str(target))
    shown: dict = {"rewritten": rewritten}
    if args.folder is not None:
        text, tables = page(args.folder)
        args.out.write_text(text)
        if args.readme is not None:
            rewrite_readme(args.readme, tables)
        shown.update(tables, out=str(args.out))
    if args.json:
        print(json.dumps(shown, indent=2))
    else:
        print(f"wrote {', '.join(filter(None, [shown.get('out'), *rewritten]))}")


if __name__ == "__main__":
    main()
