"""The generated reference pages: docs/reference/case-file.md from tidem/case.py (each
section's dataclass: key, default, allowed range and the key's docstring) and
docs/reference/command-line.md from tidem's argument parser. ``python docs/make_reference.py``
rewrites them; ``--check`` only says which would change, and fails if any would
(tests/test_doc_reference.py runs it, so the pages never part from the code)."""
from __future__ import annotations

import argparse
import ast
import inspect
import sys
from dataclasses import fields
from pathlib import Path

from tidem import case as case_module
from tidem.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
PAGES = {"case-file.md": "case_file_page", "command-line.md": "command_line_page"}


def key_docs(cls) -> dict[str, str]:
    """The docstrings written under each field of a dataclass (the string right after it)."""
    body = ast.parse(inspect.getsource(cls)).body[0].body
    docs = {}
    for field_node, next_node in zip(body, body[1:]):
        if (isinstance(field_node, ast.AnnAssign) and isinstance(next_node, ast.Expr)
                and isinstance(next_node.value, ast.Constant) and isinstance(next_node.value.value, str)):
            docs[field_node.target.id] = " ".join(next_node.value.value.split())
    return docs


def _allowed(default, allowed) -> str:
    """What a key takes: true / false, a path, its choices or its numeric range."""
    if isinstance(default, bool):
        return "true / false"
    if allowed is None:
        return "a path"
    if isinstance(allowed[0], str):
        return " / ".join(f'"{a}"' for a in allowed)
    return f"{allowed[0]:g} to {allowed[1]:g}" + (" each" if isinstance(default, tuple) else "")


def _default(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    return f"{value:g}"


def case_file_page() -> str:
    lines = ["# The case file", "",
             "A case is a TOML file of sections; every key is optional and takes the default below. Keys carry",
             "their unit where a person types a non-SI one (`_kpa`, `_mpa`, `_gpa`, `_deg`); lengths are metres.",
             "Every key is checked against its range before any computation: an unknown key, a value of the wrong",
             "type or one out of range is an error naming the key and what is allowed. `name` (a string, default",
             "the file's name) names the run. The shipped cases are in `cases/`; the default of `tidem run` is",
             "`tidem/default_case.toml`.", "",
             "Rules across keys: `[soil] radius_max` >= `radius_min`; the box's smallest dimension (its half",
             "height included) at least 4 x `[soil] radius_max`; `[box] gap` below 2 x `[soil] radius_min`; with",
             "rock blocks, the smallest block at least 3 x `[rock] radius_min` and the largest at most half the",
             "smallest box dimension; a sieve curve's sizes increase and its passing percentages rise from 0 to 100.",
             "", "This page is generated from `tidem/case.py` by `python docs/make_reference.py`."]
    for section, cls in case_module.SECTIONS.items():
        docs = key_docs(cls)
        lines += ["", f"## [{section}]", "", " ".join((cls.__doc__ or "").split()), "",
                  "| key | default | allowed | meaning |", "|---|---|---|---|"]
        for f in fields(cls):
            shown = _allowed(f.default, case_module.RANGES[section][f.name])
            lines.append(f"| `{f.name}` | {_default(f.default)} | {shown} | {docs.get(f.name, '')} |")
    return "\n".join(lines) + "\n"


def _option(action) -> str:
    """An argument as typed: its flags, then its choices or its value's name."""
    flags = ", ".join(f"`{o}`" for o in action.option_strings) or f"`{action.dest}`"
    if action.nargs == 0:
        return flags
    value = "{" + ", ".join(str(c) for c in action.choices) + "}" if action.choices else (
        action.metavar or action.dest.upper())
    return flags + ("" if not action.option_strings and not action.choices else f" {value}") + (
        " ..." if action.nargs in ("+", "*") else "")


def _parser_lines(parser: argparse.ArgumentParser, name: str) -> list[str]:
    lines = ["", f"## `{name}`", "", f"```\n{parser.format_usage().strip()}\n```", ""]
    if parser.description:
        lines += [" ".join(parser.description.split()), ""]
    rows = [a for a in parser._actions if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))]
    if rows:
        lines += ["| argument | meaning |", "|---|---|"]
        for action in rows:
            meaning = (action.help or "").replace("%%", "%").replace("|", "\\|")
            lines.append(f"| {_option(action)} | {' '.join(meaning.split())} |")
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {choice.dest: choice.help for choice in action._choices_actions}
            for sub_name, sub in action.choices.items():
                sub.description = sub.description or helps.get(sub_name)
                lines += _parser_lines(sub, f"{name} {sub_name}")
    return lines


def command_line_page() -> str:
    parser = build_parser()
    parser.prog = "python -m tidem"
    lines = ["# The command line", "",
             "`python -m tidem SUBCOMMAND ...` (or `tidem SUBCOMMAND ...` once installed). Every command checks its",
             "case and arguments before any computation; exit 0: done, 2: bad input (the message names the field",
             "and its range), 3: a run failed or stopped (what finished is kept), 128 + N: stopped by signal N.",
             "", "This page is generated from tidem's argument parser by `python docs/make_reference.py`."]
    lines += _parser_lines(parser, "python -m tidem")[4:]
    return "\n".join(lines).replace("\n\n\n", "\n\n") + "\n"


def update(check: bool = False) -> list[str]:
    """Rewrite the pages (check: only compare); returns the pages that differ(ed)."""
    changed = []
    for page, maker in PAGES.items():
        path = ROOT / "docs" / "reference" / page
        text = globals()[maker]()
        if not path.exists() or path.read_text() != text:
            changed.append(str(path.relative_to(ROOT)))
            if not check:
                path.write_text(text)
    return changed


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--check", action="store_true", help="only say which pages would change; fail if any")
    args = parser.parse_args()
    changed = update(check=args.check)
    for page in changed:
        print(("out of date: " if args.check else "written: ") + page)
    sys.exit(1 if args.check and changed else 0)
