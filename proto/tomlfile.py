"""Reading the project's TOML files (robots, worlds, profiles) with errors that name the file.

Shared by the server, the drivers and the client so every config file fails the same way:
``<path>: no such <what> file``, ``<path>: not valid TOML: ...``, ``<path>: field 'a.b': ...``.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, TypeVar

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


def first_error(exc: ValidationError) -> str:
    """``field 'a.b': message`` for the first error pydantic found."""
    first = exc.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "(top level)"
    return f"field '{where}': {first['msg']}"


def load_model(path: str | Path, model: type[M], error: type[ValueError], what: str) -> M:
    """Read ``path`` and validate it as ``model``; raises ``error`` naming the file and field."""
    data = read_toml(path, error, what)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise error(f"{Path(path)}: {first_error(exc)}") from None
