"""A params file written out: every key of :class:`~ais.client.controller.params.ControllerParams`
with its reason and the source of its value as a comment, in the sections a params file holds.

``client/data/params/paper.toml`` is the defaults written by :func:`params_text`;
``aisc calibrate`` writes its files with it too, naming what it calibrated as the source.
"""

from __future__ import annotations

import textwrap

from pydantic import BaseModel

from ais.client.controller.params import IMPL, SECTIONS, ControllerParams
from ais.proto.tomlfile import toml_value


def _section_lines(name: str, model: BaseModel, origins: dict[str, str]) -> list[str]:
    out = [f"[{name}]"]
    nested: list[tuple[str, BaseModel]] = []
    for field_name, info in type(model).model_fields.items():
        value = getattr(model, field_name)
        if isinstance(value, BaseModel):
            nested.append((f"{name}.{field_name}", value))
            continue
        key = f"{name}.{field_name}"
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        source = origins.get(key, str(extra.get("source", IMPL)))
        out.extend(textwrap.wrap(f"{info.description} [{source}]", width=96, initial_indent="# ",
                                 subsequent_indent="#   ", break_on_hyphens=False))
        out.append(f"{field_name} = {toml_value(value)}")
    for sub, model_ in nested:
        out.append("")
        out.extend(_section_lines(sub, model_, origins))
    return out


def params_text(params: ControllerParams, *, header: str = "", origins: dict[str, str] | None = None) -> str:
    """A params file for ``params``: every key, each with its reason and source as a comment.

    ``origins`` replaces the source of single dotted keys (e.g. ``{"network.b": "calibrated ..."}``).
    """
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    for name in SECTIONS:
        if lines:
            lines.append("")
        lines.extend(_section_lines(name, getattr(params, name), origins or {}))
    return "\n".join(lines) + "\n"
