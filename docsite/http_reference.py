"""The HTTP API reference page, written from the service's OpenAPI document."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

METHODS = ("get", "post", "put", "patch", "delete")


def openapi_document() -> dict[str, Any]:
    """The OpenAPI document ``GET /openapi.json`` serves (built on a throw-away database)."""
    from drivetune.service.api import create_app

    with tempfile.TemporaryDirectory() as directory:
        app = create_app(f"sqlite:///{Path(directory) / 'reference.sqlite'}")
        document: dict[str, Any] = app.openapi()
        return document


def _schema_name(content: dict[str, Any]) -> str:
    for media in content.values():
        schema = media.get("schema", {})
        ref = schema.get("$ref") or (schema.get("items") or {}).get("$ref")
        if ref:
            return f"`{ref.rsplit('/', 1)[-1]}`"
        return f"`{schema.get('type', 'object')}`"
    return ""


def _cell(text: object) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def http_reference_markdown(document: dict[str, Any]) -> str:
    """Markdown of every route: summary, description, parameters, body and responses."""
    info = document["info"]
    lines = [
        "# HTTP API reference",
        "",
        f"{info['description']} (version {info['version']}).",
        "",
        "Generated from the service's OpenAPI document when the site is built; a running "
        "service serves the same document at `/openapi.json` and an interactive page at "
        "`/docs`. The document itself: [openapi.json](openapi.json).",
        "",
    ]
    for path, operations in document["paths"].items():
        for method in METHODS:
            op = operations.get(method)
            if op is None:
                continue
            lines += [f"## `{method.upper()} {path}`", "", f"**{op.get('summary', '')}**", ""]
            if op.get("description"):
                lines += [op["description"].strip(), ""]
            params = op.get("parameters", [])
            if params:
                lines += ["| parameter | in | required | description |", "|---|---|---|---|"]
                for p in params:
                    lines.append(
                        f"| `{p['name']}` | {p['in']} | {'yes' if p.get('required') else 'no'} "
                        f"| {_cell(p.get('description', ''))} |"
                    )
                lines.append("")
            body = op.get("requestBody")
            if body:
                lines += [f"Request body: {_schema_name(body.get('content', {}))}", ""]
            lines += ["| status | meaning | body |", "|---|---|---|"]
            for status, response in op.get("responses", {}).items():
                lines.append(
                    f"| {status} | {_cell(response.get('description', ''))} "
                    f"| {_schema_name(response.get('content', {}))} |"
                )
            lines.append("")
    lines += ["## Schemas", ""]
    for name, schema in document.get("components", {}).get("schemas", {}).items():
        lines += [f"### `{name}`", ""]
        if schema.get("description"):
            lines += [_cell(schema["description"]), ""]
        properties = schema.get("properties", {})
        if properties:
            required = set(schema.get("required", []))
            lines += ["| field | type | required | description |", "|---|---|---|---|"]
            for field, spec in properties.items():
                kind = spec.get("type") or (spec.get("$ref") or "").rsplit("/", 1)[-1] or "any"
                lines.append(
                    f"| `{field}` | {_cell(kind)} | {'yes' if field in required else 'no'} "
                    f"| {_cell(spec.get('description', ''))} |"
                )
            lines.append("")
    return "\n".join(lines)


def openapi_json(document: dict[str, Any]) -> str:
    """The document as indented JSON (the site's ``reference/openapi.json``)."""
    return json.dumps(document, indent=2, ensure_ascii=False) + "\n"
