"""Write a documentation page of the paper's tables from a reproduction's run folders, so that
no results page is typed by hand.

    python scripts/results_page.py paper --out docs/paper-tables.md [--readme README.md] [--json]

It reads each table's folder (``table_II``, ``table_III``, ``table_IV``, those present) of the
folder that ``reproduce`` wrote, summarises its records as ``evaluate`` does (SR and SPL, their
95 % intervals, episodes and houses), and writes the tables beside the paper's. The page is
stamped with who made the run (``made_by`` of its run.json files: version, commit and date,
where the run recorded them) and who wrote the page (this package's version, commit and the
date now). ``--readme`` also rewrites the headline tables of a README, between its
``<!-- paper-tables -->`` and ``<!-- /paper-tables -->`` lines. ``--json`` prints ``tables``
(each table's rows), ``run_made_by``, ``made_by`` and ``out``.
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
    text = path.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{path} has no {BEGIN} ... {END} lines to write the tables between")
    before, rest = text.split(BEGIN, 1)
    after = rest.split(END, 1)[1]
    path.write_text(f"{before}{BEGIN}\n\n{headline(shown)}{END}{after}")


def _made(stamp: dict | None) -> str:
    if not stamp:
        return "made by a version that did not record itself (before 0.2)"
    commit = f", commit {stamp['commit']}" if stamp.get("commit") else ""
    return f"cmn_taichi {stamp['version']}{commit}, {stamp['date']}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="the folder that reproduce wrote")
    parser.add_argument("--out", type=Path, required=True, help="the page to write (.md)")
    parser.add_argument("--readme", type=Path, default=None, help="a README to update as well")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    text, shown = page(args.folder)
    args.out.write_text(text)
    if args.readme is not None:
        rewrite_readme(args.readme, shown)
    if args.json:
        print(json.dumps({**shown, "out": str(args.out)}, indent=2))
    else:
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
