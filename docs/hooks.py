"""MkDocs hooks: the command-line reference written from the argparse parsers themselves, the
configs' option fields from their declarations, and the figures of meshes/ served beside the
pages, so that none of them can drift from the code."""

from __future__ import annotations

import argparse
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
MARKER = "<!-- the command-line reference -->"
FIELDS_MARKER = "<!-- the config fields of {} -->"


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
    from cmn_taichi.config import AgentConfig, EnvConfig

    for kind in (EnvConfig, AgentConfig):
        marker = FIELDS_MARKER.format(kind.__name__)
        if marker in markdown:
            markdown = markdown.replace(marker, config_fields(kind))
    if MARKER not in markdown:
        return markdown
    return markdown.replace(MARKER, cli_reference())


def config_fields(kind) -> str:
    """A table of the fields of the config class ``kind`` that declare a command-line option:
    each field's default, option and meaning (:func:`cmn_taichi.config.option`)."""
    from dataclasses import fields

    out = ["| field | default | option | what it is |", "|---|---|---|---|"]
    for f in fields(kind):
        if "help" in f.metadata:
            flag = f.metadata.get("flag", "--" + f.name.replace("_", "-"))
            out.append(f"| `{f.name}` | `{f.default!r}` | `{flag}` | {f.metadata['help']} |")
    return "\n".join(out)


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
