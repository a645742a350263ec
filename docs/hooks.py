"""MkDocs hooks: the command-line reference written from the argparse parsers themselves, and
the figures of meshes/ served beside the pages, so that neither can drift from the code."""

from __future__ import annotations

import argparse
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
MARKER = "<!-- the command-line reference -->"


def on_files(files, config):
    """The README's figures (meshes/*.png) at meshes/ in the site, as the pages link them."""
    for png in sorted((ROOT / "meshes").glob("*.png")):
        files.append(
            File(
                f"meshes/{png.name}",
                str(ROOT),
                config["site_dir"],
                config["use_directory_urls"],
            )
        )
    return files


def on_page_markdown(markdown, page, config, files):
    if MARKER not in markdown:
        return markdown
    return markdown.replace(MARKER, cli_reference())


def cli_reference() -> str:
    """Each subcommand: its description, usage and every option with its help, as
    ``python -m cmn_taichi COMMAND --help`` gives them."""
    from cmn_taichi.cli import build_parser

    parser = build_parser()
    commands = next(
        a for a in parser._actions if isinstance(a, argparse._SubParsersAction)
    )  # argparse keeps its subparsers there and nowhere public
    out = []
    for name, sub in commands.choices.items():
        out += [f"## {name}", "", sub.description or "", "", "```text", sub.format_usage().strip()]
        out += ["```", ""]
        for group in sub._action_groups:
            actions = [a for a in group._group_actions if a.help != argparse.SUPPRESS]
            if not actions:
                continue
            out += [f"**{group.title}**", "", "| option | what it does |", "|---|---|"]
            for action in actions:
                names = ", ".join(action.option_strings) or action.metavar or action.dest
                text = (action.help or "") % {"default": action.default, "prog": sub.prog}
                text = text.replace("|", "\\|").replace("\n", " ")
                out.append(f"| `{names}` | {text} |")
            out.append("")
    return "\n".join(out)
