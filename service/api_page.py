"""``/docs``: the API reference as one self-contained HTML page, generated from the app's
own OpenAPI schema on the server — no script, nothing from a CDN (FastAPI's Swagger UI
loads its assets from one, so an offline farm saw a blank page). Every path and method,
its parameters, request body fields and responses; ``/openapi.json`` has the rest.

Who calls it: ``api.create_app`` serves it (its style sheet is ``monitor/api.css``, under
the monitor's Content-Security-Policy).
"""

from __future__ import annotations

from html import escape

METHODS = ("get", "post", "put", "patch", "delete")


def api_page(schema: dict) -> str:
    info = schema.get("info", {})
    parts = [(f"<h1>{escape(info.get('title', 'API'))} "
              f"<small>v{escape(str(info.get('version', '')))}</small></h1>"),
             f"<p>{escape(info.get('description', ''))}</p>",
             ('<p>Machine-readable: <a href="/openapi.json">/openapi.json</a>. Send the token '
              "as <code>Authorization: Bearer &lt;token&gt;</code>.</p>")]
    for path, item in schema.get("paths", {}).items():
        for method in (m for m in METHODS if m in item):
            parts.append(_operation(schema, method, path, item[method]))
    body = "\n".join(parts)
    return ("<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(info.get('title', 'API'))}</title>"
            '<link rel="stylesheet" href="/monitor/api.css"></head>\n'
            f"<body>\n{body}\n</body></html>\n")


def _operation(schema: dict, method: str, path: str, op: dict) -> str:
    anchor = f"{method}-{path}".replace("/", "-").replace("{", "").replace("}", "")
    out = [(f'<section class="op" id="{escape(anchor)}"><h2><span class="method">'
            f"{method.upper()}</span> <code>{escape(path)}</code></h2>")]
    text = op.get("description") or op.get("summary") or ""
    if text:
        out.append(f"<p>{escape(text)}</p>")
    params = op.get("parameters", [])
    if params:
        out.append(_table(("parameter", "in", "type", "description"), [
            (p["name"] + ("" if not p.get("required") else " *"), p.get("in", ""),
             _type(schema, p.get("schema", {})), p.get("description", "")) for p in params]))
    content = op.get("requestBody", {}).get("content", {}).get("application/json")
    if content:
        out.append("<h3>body</h3>" + _fields(schema, content.get("schema", {})))
    responses = op.get("responses", {})
    out.append(_table(("status", "meaning"), [(code, r.get("description", ""))
                                             for code, r in responses.items()]))
    out.append("</section>")
    return "\n".join(out)


def _fields(schema: dict, ref: dict) -> str:
    model = _resolve(schema, ref)
    props = model.get("properties", {})
    required = set(model.get("required", []))
    return _table(("field", "type", "description"), [
        (name + (" *" if name in required else ""), _type(schema, p), p.get("description", ""))
        for name, p in props.items()])


def _type(schema: dict, s: dict) -> str:
    if "$ref" in s:
        return s["$ref"].rsplit("/", 1)[-1]
    if "anyOf" in s:
        return " | ".join(_type(schema, x) for x in s["anyOf"])
    kind = s.get("type", "any")
    if kind == "array":
        kind = f"array of {_type(schema, s.get('items', {}))}"
    bounds = [f"{k} {s[k]}" for k in ("minimum", "maximum", "exclusiveMaximum", "maxLength")
              if k in s]
    return kind + (f" ({', '.join(bounds)})" if bounds else "")


def _resolve(schema: dict, ref: dict) -> dict:
    if "$ref" not in ref:
        return ref
    node = schema
    for part in ref["$ref"].lstrip("#/").split("/"):
        node = node.get(part, {})
    return node


def _table(head, rows) -> str:
    cells = "".join(f"<th>{escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{escape(str(c))}</td>" for c in row) + "</tr>"
                   for row in rows)
    return f"<table><thead><tr>{cells}</tr></thead><tbody>{body}</tbody></table>"
