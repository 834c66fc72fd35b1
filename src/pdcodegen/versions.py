"""Versions of the tools that shape generated output, recorded in every preamble and manifest."""

from __future__ import annotations

from importlib import metadata


def tool_versions() -> dict[str, str]:
    out = {}
    for dist in ("pdcodegen", "sympy", "casadi", "jinja2"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "unknown"
    return out
