"""The benchmarks' one way from records to Markdown.

Each benchmark returns records: flat dicts, kept as they are in ``docs/benchmarks.json``. Every
table of every report is rendered from records here, and every sentence a report states about
its numbers is computed from the records of the same run; a route is a short id with its
description beside it, and code looks routes up by their ids.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any


def cell(value: Any) -> str:
    return "" if value is None else str(value).replace("|", "\\|").replace("\n", " ")


def table(records: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> str:
    """The records as one Markdown table: a column per key, in the order the keys first appear."""
    keys = list(columns) if columns is not None else list(dict.fromkeys(k for record in records for k in record))
    lines = ["| " + " | ".join(keys) + " |", "|" + " --- |" * len(keys)]
    lines += ["| " + " | ".join(cell(record.get(k)) for k in keys) + " |" for record in records]
    return "\n".join(lines)


def pairs(values: Mapping[str, Any], key: str, value: str) -> list[dict[str, Any]]:
    """A mapping as records of two columns, for a table of one measure per row."""
    return [{key: k, value: v} for k, v in values.items()]


def made_by(report: Mapping[str, Any], name: str, paragraph: bool = False) -> str:
    """'Made by `command` on date. ' for a table measured on its own (``--only name``), else nothing;
    as a paragraph of its own where a table follows."""
    command, date = report.get(f"{name}_command"), report.get(f"{name}_date")
    if not (command and date):
        return ""
    return f"Made by `{command}` on {date}." + ("\n\n" if paragraph else " ")


def and_list(items: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return " and ".join(item for item in (", ".join(items[:-1]), *items[-1:]) if item)
