"""The documentation: every Python example of the README and of docs/ runs as written, every
command line they show names real options (and parses, where it has no placeholder), and the
site builds in strict mode (a broken link, a missing reference or a page left out of the
navigation fails it) with every command and option in its command-line reference."""

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _python_blocks(path: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.S | re.M)


def _run(path: Path, blocks: list[str]) -> dict:
    namespace: dict = {}
    try:
        for block in blocks:
            exec(compile(block, str(path), "exec"), namespace)
    finally:
        from cmn_taichi.evaluation.methods import METHODS

        METHODS.pop("left", None)  # an example's own method, registered for it alone
    return namespace


def test_only_the_pages_whose_examples_are_checked_hold_python():
    """A page with Python examples gets a test below that runs them and checks what they
    print; a new one is caught here."""
    holding = {p.name for p in PAGES if _python_blocks(p)}
    assert holding == {"README.md", "python-api.md"}


@pytest.mark.slow  # 5 s: two small experiments
def test_the_readme_example_runs(taichi_cpu, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _run(ROOT / "README.md", _python_blocks(ROOT / "README.md"))
    printed = capsys.readouterr().out
    assert (tmp_path / "runs" / "readme" / "table.md").read_text() in printed
    assert re.search(r"^(True|False) \d+$", printed, re.M)


@pytest.mark.slow  # 10 s: the examples' episodes of CMN, and two small experiments
def test_python_api_examples_run(taichi_cpu, capsys, tmp_path, monkeypatch):
    page = ROOT / "docs" / "python-api.md"
    blocks = _python_blocks(page)
    assert len(blocks) == 6
    monkeypatch.chdir(tmp_path)  # the experiments write their run folders under runs/
    namespace = _run(page, blocks)
    assert namespace["env"].unwrapped.spec.id == "cmn_taichi/CoarseMapNav-v0"
    assert not namespace["running"].any()
    printed = capsys.readouterr().out
    sr = float(re.search(r"SR (\d\.\d+)", printed).group(1))
    assert sr >= 0.75  # CMN on the bundled test house (Task CG)
    # the run builder: the three methods on the same eight episodes
    reached = {m: int(n) for m, n in re.findall(r"^(cmn|rmn|rnd) (\d) of 8$", printed, re.M)}
    assert set(reached) == {"cmn", "rmn", "rnd"}
    assert reached["cmn"] >= 7 and reached["rnd"] <= 2
    # the experiments: the table written, and the method of one's own that never moves
    assert (tmp_path / "runs" / "sweep" / "table.md").read_text() in printed
    assert "left: SR 0.0" in printed
    assert float(re.search(r"CMN at MPP 0.5: SR ([\d.]+)", printed).group(1)) >= 0.5
    # a drawing read, and read again with the strokes' width given
    width = int(re.search(r"^strokes (\d+) px; grid \(34, \d+\) \[\]$", printed, re.M).group(1))
    assert int(re.search(r"^corrected strokes (\d+) px$", printed, re.M).group(1)) in (
        2 * width - 1,
        2 * width,
        2 * width + 1,
    )


@pytest.mark.slow  # 5-10 s: mkdocs with the API pages of mkdocstrings
def test_the_site_builds_strictly_with_every_option(tmp_path):
    site = tmp_path / "site"
    built = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert built.returncode == 0, built.stderr[-3000:]
    reference = (site / "cli-reference" / "index.html").read_text()
    from cmn_taichi.cli import build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, sub in commands.choices.items():
        assert f'id="{name}"' in reference, name
        for action in sub._actions:
            if action.help != argparse.SUPPRESS:
                for option in action.option_strings:
                    assert f"<code>{option}" in reference or f" {option}" in reference, option


def _command_lines(path: Path) -> list[str]:
    """The command lines of a page that begin with a subcommand (``python -m cmn_taichi`` or
    not): each line of its code blocks, and its inline code, split at ``&&``, ``;`` and ``|``."""
    text = path.read_text()
    fenced = re.findall(r"^```[a-z]*\n(.*?)^```", text, flags=re.S | re.M)
    prose = re.sub(r"^```[a-z]*\n.*?^```", "", text, flags=re.S | re.M)
    lines = [line for block in fenced for line in block.replace("\\\n", " ").splitlines()]
    spans = re.findall(r"`([^`]+)`", prose.replace("\\|", "|"))  # a table's escaped bars
    lines += [span.replace("\n", " ") for span in spans]
    found = []
    for line in lines:
        for part in re.split(r"\s*(?:&&|;|\|\|?)\s*", line.strip().removeprefix("$ ")):
            part = part.split(" #")[0].removeprefix("python -m cmn_taichi").strip()
            if part.split(" ")[0] in _SUBCOMMANDS and " " in part:
                found.append(part)
    return found


_SUBCOMMANDS = "navigate houses maps render dataset train predict evaluate reproduce models".split()


_LITERALS = {"CG", "CI", "HD", "II", "III", "IV"}  # capitals that are values, not placeholders


def _parser_of(parser: argparse.ArgumentParser, words: list[str]) -> argparse.ArgumentParser:
    """The (sub)parser that ``words`` name: ``maps import`` and ``houses show`` included."""
    for word in words:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or word not in subs[0].choices:
            break
        parser = subs[0].choices[word]
    return parser


def test_every_command_line_of_the_pages_names_real_options():
    """Every option a page shows after a subcommand is one of that subcommand's, and every
    command line without a placeholder (``M``, ``DIR``, ``[...]``, ``{a,b}``, ``...``) parses as
    written (a fragment may leave out required options or end on the option it names), so that a
    renamed option or a value the command refuses cannot stay in the documentation."""
    import contextlib
    import io
    import shlex

    from cmn_taichi.cli import build_parser
    from cmn_taichi.cli.common import join_negative_values
    from cmn_taichi.cli.maps_import import NAME

    parser = build_parser()
    checked = parsed = 0
    for page in PAGES:
        for line in _command_lines(page):
            words = shlex.split(line.replace("\\", "/"))
            if words[:2] == ["maps", "import"]:
                words = [NAME, *words[2:]]
            sub = _parser_of(parser, words)
            known = {o for a in sub._actions for o in a.option_strings}
            for word in words:
                option = word.split("=")[0]
                if re.fullmatch(r"\[?--[a-z][a-z0-9-]*", option):
                    assert option.lstrip("[") in known, f"{page.name}: {line}: {option}"
                    checked += 1
            placeholders = re.findall(r"(?:^|[\s=,])([A-Z][A-Z_]*)(?:\.\w+)?(?=$|[\s,])", line)
            if re.search(r"[\[{]|\.\.\.", line) or set(placeholders) - _LITERALS:
                continue  # a synopsis
            error = io.StringIO()
            try:
                with contextlib.redirect_stderr(error), contextlib.redirect_stdout(io.StringIO()):
                    parser.parse_args(join_negative_values(words))
            except SystemExit as stop:
                message = error.getvalue()
                mention = f"argument {words[-1]}: expected one argument" in message
                if stop.code and "required" not in message and not mention:
                    raise AssertionError(f"{page.name}: {line}: {message.strip()}") from None
            parsed += 1
    assert checked > 120 and parsed > 50, (checked, parsed)
