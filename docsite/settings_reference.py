"""The settings page: every ``DRIVETUNE_*`` variable of the settings classes, with its default
and the meaning its class's numpydoc ``Attributes`` section gives it."""

from __future__ import annotations

import inspect
import re
from typing import Any

from pydantic_settings import BaseSettings

from drivetune.jobs.settings import JobSettings
from drivetune.jobs.thread_settings import EngineThreadSettings
from drivetune.service.settings import ServiceSettings

#: The settings classes, in the order the page lists them, with a heading each.
SETTINGS: tuple[tuple[str, type[BaseSettings]], ...] = (
    ("Jobs: the database, leases and study limits", JobSettings),
    ("Service: the HTTP API", ServiceSettings),
    ("Engine threads", EngineThreadSettings),
)


def attribute_descriptions(cls: type) -> dict[str, str]:
    """Field name → description, from the class docstring's numpydoc ``Attributes`` section.

    A line ``a, b, c`` documents the three fields together.
    """
    doc = inspect.getdoc(cls) or ""
    match = re.search(r"^Attributes\n-+\n(.*?)(?:\n\S[^\n]*\n-+\n|\Z)", doc, re.S | re.M)
    if match is None:
        return {}
    found: dict[str, str] = {}
    names: list[str] = []
    for line in match.group(1).splitlines():
        if line and not line.startswith(" "):
            names = [n.strip() for n in line.split(":")[0].split(",")]
            for name in names:
                found[name] = ""
        elif line.strip():
            for name in names:
                found[name] = (found[name] + " " + line.strip()).strip()
    return found


def _default(value: Any) -> str:
    if value is None:
        return "unset"
    return f"`{value}`"


def settings_markdown() -> str:
    """Markdown tables of every setting: variable, default, meaning."""
    lines = [
        "# Settings",
        "",
        "Every setting is an environment variable, read when first needed (generated from the",
        "settings classes when the site is built). Bad values stop the process with one line",
        "naming the variable.",
        "",
    ]
    for title, cls in SETTINGS:
        prefix = str(cls.model_config.get("env_prefix", ""))
        descriptions = attribute_descriptions(cls)
        lines += [
            f"## {title}",
            "",
            f"`{cls.__module__}.{cls.__name__}`",
            "",
            "| variable | default | meaning |",
            "|---|---|---|",
        ]
        for name, field in cls.model_fields.items():
            meaning = " ".join(descriptions.get(name, field.description or "").split())
            variable = f"{prefix}{name}".upper()
            lines.append(
                f"| `{variable}` | {_default(field.get_default(call_default_factory=True))} | "
                f"{meaning.replace('|', chr(92) + '|')} |"
            )
        lines.append("")
    return "\n".join(lines)
