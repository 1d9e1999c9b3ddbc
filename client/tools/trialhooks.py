"""What ``aisc run`` attaches to a trial: the controller's state publisher and a recorder."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

from ais.client.bus import Bus
from ais.client.controller.state import StatePublisher
from ais.client.trial import DEFAULT_TIME_LIMIT_S
from ais.client.trial.bind import pick_robot
from ais.client.tools.progress import Bar
from ais.client.tools.record import Recorder


@contextmanager
def trial_hooks(client: Any, robot: str, *, record: Path | None = None, bar: bool = False,
                limit_s: float | None = None) -> Iterator[Callable[..., None]]:
    """Publish the controller's state for ``robot`` and, with ``record``, record the trial;
    with ``bar``, show a progress bar of simulated time against ``limit_s`` (default the
    world's time limit) on a terminal's stderr.

    Yields run_trial's ``on_step`` hook. The recorder subscribes before the trial's first
    step and, once the trial is over, waits for the frame of its last step before it
    finishes the file.
    """
    info = client.world_info()
    name = pick_robot(info, robot).name
    if record is not None and client.in_process_server:
        raise ValueError(f"--record {record}: a recording attaches to a server over Zenoh, and this one runs in"
                         " process: use --transport zenoh")
    with ExitStack() as stack:
        recorder = None
        if record is not None:
            bus = stack.enter_context(Bus(client.endpoints, prefix=client.keys.prefix, timeout_s=client.timeout_s,
                                          config_file=client.config_file, use_env=False))  # as the client's
            recorder = Recorder(bus, record, source=", ".join(client.endpoints))
            stack.callback(recorder.stop)
            recorder.snapshot_done.wait(client.timeout_s)
        # In process nobody else could read the state: it is published only over Zenoh.
        publisher = None if client.in_process_server else StatePublisher(client, name)
        if publisher is not None:
            stack.callback(publisher.close)
        if not bar:
            yield publisher
        else:
            limit = limit_s or (info.task.time_limit_s if info.task is not None else DEFAULT_TIME_LIMIT_S)
            progress = stack.enter_context(Bar(f"{name} in {info.world}", limit))

            def on_step(t: float, perception: Any, main: Any, task: Any) -> None:
                if publisher is not None:
                    publisher(t, perception, main, task)
                progress.update(t, f"t={t:.0f} s")  # sets numbers; rich redraws on its own thread

            yield on_step
            progress.update(limit)
        if recorder is not None and client.seq is not None:
            if not recorder.wait_for_seq(client.seq, client.timeout_s):
                raise RuntimeError(
                    f"recording {record}: the frame of the trial's last step (seq {client.seq}) did not arrive"
                    f" within {client.timeout_s:g} s"
                )
