"""The in-process transport against the Zenoh one: the same trials, the same errors, and a
driver fault that ends one trial, not the sweep."""

from __future__ import annotations

import dataclasses
import time

import pytest

from ais.client import PlayerClient, Position2dProxy
from ais.client.embedded import Embedded, open_embedded
from ais.client.errors import RequestFailed, ServerLost
from ais.client.experiment.runner import TrialTask, TrialWorker
from ais.client.inproc import InProcessFault, client_on
from ais.client.trial import TrialSpec, load_genes, run_embedded_trial, run_trial
from ais.proto.control import ControlReq
from ais.proto.sim import WorldInfo
from ais.server.core import DeviceServer
from ais.server.hosting import open_host


# the last one reaches its goal at 113.9 s: the end of a completed trial is compared too
@pytest.mark.parametrize("world,controller,seed,limit_s", [("W3", "idiotypic", 4, 90.0), ("W2", "rl", 1, 90.0),
                                                           ("W1", "idiotypic", 0, 150.0)])
def test_a_trial_is_the_same_in_process_and_over_zenoh(world: str, controller: str, seed: int,
                                                       limit_s: float) -> None:
    spec = TrialSpec(robot="pioneer", controller=controller, seed=seed, max_time_s=limit_s)
    inproc = run_embedded_trial(world, "pioneer", spec, transport="inproc")
    zenoh = run_embedded_trial(world, "pioneer", spec, transport="zenoh")
    a, b = dataclasses.asdict(inproc), dataclasses.asdict(zenoh)
    assert a == b, {k: (a[k], b[k]) for k in a if a[k] != b[k]}
    assert inproc.selections > 0 and len(inproc.trajectory) > 100
    assert (inproc.completed, inproc.steps) == ((True, 1139) if world == "W1" else (False, 900))


def test_a_reused_server_reset_runs_the_trial_a_fresh_one_runs() -> None:
    spec = TrialSpec(robot="pioneer", controller="idiotypic", seed=7, max_time_s=30.0)
    fresh = run_embedded_trial("W4", "pioneer", spec)
    with open_embedded("W4", ["pioneer"], seed=0) as emb:
        run_trial(emb.client, dataclasses.replace(spec, seed=3))  # something else first
        again = run_trial(emb.client, spec)  # reset with the spec's seed
    assert dataclasses.asdict(again) == dataclasses.asdict(fresh)


def test_an_in_process_holder_keeps_control_however_long_a_reset_takes(caplog: pytest.LogCaptureFixture) -> None:
    # A pool worker's reset builds a cluttered layout, which took over 30 s on a loaded machine;
    # the trial's take of control came next. In process no stranger can keep a departed
    # client's token alive, so there is no hold timeout to end the worker's control meanwhile.
    spec = TrialSpec(robot="pioneer", controller="idiotypic", seed=7, max_time_s=30.0)
    with open_embedded("W4", ["pioneer"], seed=0) as emb:
        run_trial(emb.client, dataclasses.replace(spec, seed=3))
        core = emb.client._transport.core  # type: ignore[attr-defined]
        held = dict(core.control.holders)
        assert held  # the worker still holds the base
        emb.client.reset(7)
        later = time.monotonic() + 3600.0
        core.control.clock = lambda: later  # as if the reset had taken an hour
        caplog.clear()
        again = run_trial(emb.client, dataclasses.replace(spec, reset=False))
        assert core.control.holders == held
    assert "sent nothing with its grant" not in caplog.text
    assert again.stop_reason == "time_limit" and again.steps == 300


@pytest.mark.parametrize("transport", ["inproc", "zenoh"])
def test_bad_input_gets_the_same_errors_on_both_paths(transport: str) -> None:
    with open_embedded("B1", ["pioneer"], seed=0, transport=transport) as emb:
        client = emb.client
        with pytest.raises(RequestFailed) as info:
            client.request(client.keys.sim_req("info"), ControlReq(client="x", take=True), WorldInfo)
        assert str(info.value) == (f"{client.keys.sim_req('info')}: bad message on '{client.keys.sim_req('info')}':"
                                   " expected message type 'sim.info_req', got 'control.req'")
        pos = Position2dProxy(client, robot="pioneer")
        client.send_command(client.keys.cmd(pos.addr), b"\x00not msgpack")
        client.read()
        stats = client.server_stats()
        assert stats.decode_errors == 2 and stats.commands == 0  # the request and the command


class _FailingAt:
    """Wraps a sim driver's step so that its ``n``-th call raises, as a driver bug would."""

    def __init__(self, step, n: int) -> None:
        self._step, self._n, self.calls = step, n, 0

    def __call__(self) -> None:
        self.calls += 1
        if self.calls == self._n:
            raise RuntimeError("wheel encoder exploded")
        self._step()


def _failing_client(world: str, n: int) -> PlayerClient:
    host = open_host(["pioneer"], world=world, seed=1)
    host.world.step = _FailingAt(host.world.step, n)  # type: ignore[union-attr, method-assign]
    return client_on(DeviceServer(host, lockstep=True))


def test_a_driver_fault_ends_the_trial_with_its_error_and_the_client_knows_the_server_is_gone() -> None:
    client = _failing_client("W1", 25)
    try:
        with pytest.raises(InProcessFault, match="wheel encoder exploded"):
            run_trial(client, TrialSpec(robot="pioneer", seed=1, max_time_s=10.0))
        with pytest.raises(ServerLost, match="failed earlier"):
            client.read()
    finally:
        client.close()


def test_a_driver_fault_is_one_error_record_and_the_sweep_goes_on() -> None:
    genes = load_genes(None)
    tasks = [TrialTask(experiment="x", world="W1", pair=k, world_seed=1,
                       spec=TrialSpec(robot="pioneer", controller="rl", genes=genes, seed=k, max_time_s=5.0,
                                      reset=False), genes_digest="g") for k in range(2)]
    worker = TrialWorker("inproc")
    try:
        worker._embedded, worker._world = Embedded(_failing_client("W1", 12), None), ("W1", "pioneer")
        first, second = worker.run(tasks[0])[0], worker.run(tasks[1])[0]
    finally:
        worker.close()
    assert first.status == "error" and "wheel encoder exploded" in first.error
    assert second.status == "ok" and second.steps == 50  # a fresh server for the next trial
