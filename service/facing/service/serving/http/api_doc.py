"""``python -m facing.service.serving.http.api_doc > docs/api.md``: the HTTP API's reference, made
from the app's own OpenAPI schema (what ``GET /openapi.json`` serves), so that it cannot drift
from the routes; ``tests/service/serving/http/test_api_doc.py`` checks the committed page is current.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from facing.service.config.settings import Settings
from facing.service.serving.http.app import create_app

HEADER = """# The HTTP API

Made by `python -m facing.service.serving.http.api_doc > docs/api.md` from the app's own OpenAPI
schema, which a running server serves at `GET /openapi.json` (and draws at `GET /docs`); a test
checks this page is current. Errors are `ErrorOut` bodies with the statuses
[serving](serving.md#errors) lists. The WebSocket stream, `WS /v1/stream`, is in
[the stream's protocol](stream-protocol.md).
"""


def cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def type_of(schema: Mapping[str, Any]) -> str:
    """A JSON Schema's type as a reader says it: ``number``, ``OrientationOut``, ``list of [number]``, ``string or null``."""
    if "$ref" in schema:
        name = str(schema["$ref"]).rsplit("/", 1)[-1]
        return f"[`{name}`](#{name.lower()})"
    for union in ("anyOf", "oneOf"):
        if union in schema:
            return " or ".join(dict.fromkeys(type_of(part) for part in schema[union]))
    kind = schema.get("type")
    if kind == "array":
        return f"list of {type_of(schema.get('items', {}))}"
    extra = schema.get("additionalProperties")
    if kind == "object" and isinstance(extra, Mapping):
        return f"object of {type_of(extra)}"
    if kind == "string" and schema.get("format") == "binary":
        return "file"
    if "enum" in schema:
        return " or ".join(f"`{value}`" for value in schema["enum"])
    if "const" in schema:
        return f"`{schema['const']}`"
    return str(kind or "any")


def bounds(schema: Mapping[str, Any]) -> str:
    """The limits a value must keep, where the schema gives any."""
    said = []
    for key, sign in (("minimum", "≥"), ("exclusiveMinimum", ">"), ("maximum", "≤"), ("exclusiveMaximum", "<")):
        if key in schema:
            said.append(f"{sign} {schema[key]:g}")
    for key, word in (("minItems", "at least"), ("maxItems", "at most")):
        if key in schema:
            said.append(f"{word} {schema[key]} items")
    for part in schema.get("anyOf", []):
        said += [b for b in [bounds(part)] if b]
    return ", ".join(said)


def operation(path: str, method: str, spec: Mapping[str, Any]) -> Iterator[str]:
    yield f"### `{method.upper()} {path}`"
    yield ""
    yield cell(spec.get("description") or spec.get("summary", "")).replace("``", "`")
    yield ""
    parameters = spec.get("parameters", [])
    if parameters:
        yield "| parameter | in | type | required | what |"
        yield "| --- | --- | --- | --- | --- |"
        for p in parameters:
            schema = p.get("schema", {})
            what = cell(p.get("description", ""))
            limits = bounds(schema)
            yield f"| `{p['name']}` | {p['in']} | {type_of(schema)} | {'yes' if p.get('required') else 'no'} | {what}{' (' + limits + ')' if limits else ''} |"
        yield ""
    body = spec.get("requestBody")
    if body:
        kinds = ", ".join(f"`{media}` ({type_of(content.get('schema', {}))})" for media, content in body.get("content", {}).items())
        yield f"Body: {kinds}."
        yield ""
    yield "| status | answer |"
    yield "| --- | --- |"
    for status, response in spec.get("responses", {}).items():
        content = response.get("content", {})
        answer = ", ".join(f"`{media}` {type_of(c.get('schema', {}))}" if c.get("schema") else f"`{media}`" for media, c in content.items())
        yield f"| {status} | {cell(response.get('description', ''))}{': ' + answer if answer else ''} |"
    yield ""


def schema_section(name: str, schema: Mapping[str, Any]) -> Iterator[str]:
    yield f"### {name}"
    yield ""
    if schema.get("description"):
        yield cell(schema["description"])
        yield ""
    properties = schema.get("properties", {})
    if not properties:
        return
    required = set(schema.get("required", []))
    yield "| field | type | required | what |"
    yield "| --- | --- | --- | --- |"
    for field, spec in properties.items():
        limits = bounds(spec)
        what = cell(spec.get("description", ""))
        yield f"| `{field}` | {type_of(spec)} | {'yes' if field in required else 'no'} | {what}{' (' + limits + ')' if limits else ''} |"
    yield ""


def markdown(openapi: Mapping[str, Any]) -> str:
    lines = [HEADER, "## Routes", ""]
    for path, methods in openapi["paths"].items():
        for method, spec in methods.items():
            lines += operation(path, method, spec)
    lines += ["## Schemas", ""]
    for name, schema in sorted(openapi.get("components", {}).get("schemas", {}).items()):
        lines += schema_section(name, schema)
    return "\n".join(lines).rstrip("\n") + "\n"


def api_markdown() -> str:
    """The reference of the app as the default settings build it (no model is loaded to make it)."""
    return markdown(create_app(Settings()).openapi())


if __name__ == "__main__":
    print(api_markdown(), end="")
