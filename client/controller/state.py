"""The controller's own state on the bus: what the immune network decided and why.

:class:`StatePublisher` is an ``on_step`` hook for ``run_trial``: after a control step it
publishes a ``ControllerState`` on ``<prefix>/<robot>/ais/state`` whenever the antigen or the
selection changed (a few times a second, not every step), through the library's raw bus on
the PlayerClient's own session, so each state reaches a recorder before the step it led to.
"""

from __future__ import annotations

from typing import Any

from ais.client.bus import Bus
from ais.client.controller.behaviours import BEHAVIOUR_NAMES
from ais.client.controller.main import MainModule
from ais.proto import encode
from ais.proto.controller import ControllerState


def controller_state(t: float, main: MainModule) -> ControllerState | None:
    """The main module's state after its last step (None before its first)."""
    antigen = main.antigen
    if antigen is None:
        return None
    sel = main.running
    btype = None
    if sel is not None:
        btype = int(main.genes.sets[sel.chosen][sel.m].T)
    def floats(a) -> list[float]:
        return [float(v) for v in a] if a is not None else []

    return ControllerState(
        time_s=max(0.0, float(t)),
        controller=main.kind,
        antigen=int(antigen),
        antigen_name=antigen.name.lower(),
        antigenic_set=sel.antigenic + 1 if sel is not None else None,
        chosen_set=sel.chosen + 1 if sel is not None else None,
        behaviour_type=btype,
        idiotypic_difference=bool(sel.idiotypic_difference) if sel is not None else False,
        difference_rate=float(main.difference_rate),
        selections=int(main.selections),
        collisions=int(main.collisions),
        behaviour_name=BEHAVIOUR_NAMES.get(btype, "") if btype is not None else "",
        concentrations=floats(sel.concentration if sel is not None else None),
        stimulation=floats(sel.stimulation if sel is not None else None),
        suppression=floats(sel.suppression if sel is not None else None),
    )


class StatePublisher:
    """Publishes a robot's controller state on change; call it as run_trial's ``on_step``."""

    def __init__(self, client: Any, robot: str) -> None:
        self._bus = Bus.attach(client)
        self.key = client.keys.controller_state(robot)
        self._pub = self._bus.publisher(self.key[len(client.keys.prefix) + 1:])
        self._last: tuple[Any, ...] | None = None
        self.published = 0

    def __call__(self, t: float, perception: Any, main: MainModule, task: Any) -> None:
        sel = main.running
        mark = (main.antigen, main.selections, sel.chosen if sel is not None else None)
        if mark == self._last:
            return
        state = controller_state(t, main)
        if state is None:
            return
        self._last = mark
        self._pub.put(encode(state))
        self.published += 1

    def close(self) -> None:
        """Undeclare the publisher (the session stays the client's)."""
        self._bus.close()
