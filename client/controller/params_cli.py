"""Write the controller's default params as a params file: how ``paper.toml`` is made.

    python -m ais.client.controller.params client/data/params/paper.toml

(``ais.client.controller.params`` runs :func:`main` when run as a module; a test checks the
shipped file is exactly what this writes.)
"""

from __future__ import annotations

import sys
from pathlib import Path

from ais.client.controller.params import ControllerParams
from ais.client.controller.params_toml import params_text

PAPER_HEADER = (
    "The paper's parameters (Whitbrook, Aickelin and Garibaldi, sections 3.3 and 5.1) and this\n"
    "implementation's choices where the paper leaves them open. Each key: why, [where the value\n"
    "comes from]. Made by: python -m ais.client.controller.params client/data/params/paper.toml"
)


def main(argv: list[str] | None = None) -> int:
    """Write the defaults as a params file (how paper.toml is made)."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m ais.client.controller.params OUT.toml", file=sys.stderr)
        return 2
    Path(args[0]).write_text(params_text(ControllerParams(), header=PAPER_HEADER))
    return 0
