"""Reading the project's TOML files (robots, worlds, profiles) with errors that name the file.

Shared by the server, the drivers and the client so every config file fails the same way:
``<path>: no such <what> file``, ``<path>: not valid TOML: ...``, ``<path>: field 'a.b': ...``,
``<path>: unknown key 'a.b' (did you mean 'c'?)``. :func:`toml_value` writes one value, for
the files the client writes (params, profiles).
"""

from __future__ import annotations

import difflib
import json
import tomllib
from pathlib import Path
from typing import Any, TypeVar, get_args

from pydantic import BaseModel, ValidationError

M = TypeVar("M", bound=BaseModel)


def read_toml(path: str | Path, error: type[ValueError], what: str) -> dict[str, Any]:
    """The parsed TOML table of ``path``; raises ``error`` naming the file if it cannot be read."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise error(f"{p}: no such {what} file") from None
    except IsADirectoryError:
        raise error(f"{p}: is a directory, not a {what} file") from None
    except UnicodeDecodeError as exc:
        raise error(f"{p}: not a text file ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p}: not valid TOML: {exc}") from None


def model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The model class that the path ``loc`` (from a pydantic error) points into, or None."""

    def first_model(tp: Any) -> type[BaseModel] | None:
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            return tp
        for arg in get_args(tp):
            if (m := first_model(arg)) is not None:
                return m
        return None

    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None or (sub := first_model(field.annotation)) is None:
            return None
        model = sub
    return model


def first_error(exc: ValidationError, model: type[BaseModel] | None = None) -> str:
    """``field 'a.b': message`` for the first error pydantic found; a misspelt key (with the
    ``model`` that was validated) as ``unknown key 'a.b' (did you mean 'c'?)``."""
    errors = exc.errors()
    # A misspelt key also leaves its field missing: report the misspelling, it is the cause.
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0]) if model else errors[0]
    loc = tuple(err["loc"])
    dotted = ".".join(str(p) for p in loc)
    if err["type"] == "extra_forbidden" and model is not None:
        parent = model_at(model, loc[:-1])
        names = list(parent.model_fields) if parent else []
        close = difflib.get_close_matches(str(loc[-1]), names, n=1, cutoff=0.5)
        hint = f" (did you mean '{close[0]}'?)" if close else f" (known keys: {', '.join(names)})"
        return f"unknown key '{dotted}'{hint}"
    msg = err["msg"].removeprefix("Value error, ")
    return f"field '{dotted or '(top level)'}': {msg}"


def load_model(path: str | Path, model: type[M], error: type[ValueError], what: str) -> M:
    """Read ``path`` and validate it as ``model``; raises ``error`` naming the file and field."""
    data = read_toml(path, error, what)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise error(f"{Path(path)}: {first_error(exc, model)}") from None


def toml_value(v: Any) -> str:
    """A value as TOML: booleans, strings, floats (exactly, by repr), arrays, integers."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return str(v)
