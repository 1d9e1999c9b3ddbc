"""Run a trial spec on a client: the main module drives one robot until its task is done or
time runs out.

Works against a lockstep server (each ``client.read()`` advances the world one period, so a
900 s trial takes as long as the CPU needs; by default the world is reset with the spec's
seed first, so the same seed gives the same trial) and against a real-time one (simulated or
hardware; no reset). ``run_embedded_trial`` runs the trial on a lockstep server of its own
(in this process by default, or an aisd child process).
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from typing import Any

import numpy as np

from ais.client.controller.main import MainModule
from ais.client.trial.bind import Bound, bind, pick_robot
from ais.client.trial.log import TrialLog
from ais.client.trial.spec import TrialResult, TrialSpec, load_genes

ProgressFn = Callable[[str], None]
StepFn = Callable[[float, Any, MainModule, Any], None]


def _status(t: float, main: MainModule, dist: float) -> str:
    sel = main.running
    beh = ""
    if sel is not None and main.antigen is not None:
        g = main.genes.sets[sel.chosen][sel.m]
        beh = f" set {sel.chosen + 1} type {g.T}"
    ant = main.antigen.name.lower() if main.antigen is not None else "-"
    return (
        f"t={t:7.1f} s  antigen {ant:<16}{beh:<14} selections {main.selections:5d}"
        f"  e={main.difference_rate:5.1%}  collisions {main.collisions:3d}  path {dist:6.2f} m"
    )


def _check_not_at_goal(info: Any, robot: str) -> None:
    """A task started over where the robot already stands in its goal would be done at once."""
    rinfo = pick_robot(info, robot)
    ts = info.tasks.get(rinfo.name)
    if ts is not None and ts.complete:
        raise ValueError(
            f"robot {rinfo.name} stands in the goal of world {info.world} already, so its task is done where it"
            " stands: rebuild the world first (aisc run --reset, or a spec with reset='world')"
        )


def _take_base(client: Any, robot: str) -> None:
    """Take control of the robot's base (its position2d) before the trial changes anything."""
    from ais.proto.common import Interface

    rinfo = pick_robot(client.world_info(), robot)
    base = next((d for d in rinfo.devices if d.interface is Interface.POSITION2D), None)
    if base is None:
        raise ValueError(f"robot {rinfo.name} has no position2d device to drive")
    client.take_control(base)


def run_trial(
    client: Any,
    spec: TrialSpec,
    *,
    progress: ProgressFn | None = None,
    main_factory: Callable[..., MainModule] | None = None,
    on_step: StepFn | None = None,
) -> TrialResult:
    """Run ``spec`` on a connected PlayerClient; stops the robot however the trial ends.

    ``progress`` gets a line at the start, every ``spec.progress_every_s`` and at the end.
    ``main_factory`` (MainModule's arguments) builds the main module instead, e.g. the GA's,
    which replaces poorly scoring behaviours during the run. ``on_step(t, perception, main,
    task_state)`` is called after every control step (logging, a live view).
    """
    seq = load_genes(spec.genes)
    reset = _start_over(client, spec)
    b = bind(client, spec)
    rng = np.random.default_rng(spec.seed)
    main = (main_factory or MainModule)(seq, b.profile, b.limits, kind=spec.controller, params=b.params, rng=rng)
    b.position.set_motor_enable(True)
    log = TrialLog()
    t_start = float(client.time_s)  # 0 after a reset or on a fresh server
    if progress:
        progress(_start_line(client, spec, b, seq.n, reset))
    try:
        t_rel, completed = _drive(client, spec, b, main, log, t_start, progress=progress, on_step=on_step)
    finally:
        try:
            b.io.stop()
        except Exception:
            pass  # the stop is best effort when the server is already gone
    result = _result(client, spec, b, main, log, t_rel, completed, reset)
    if progress:
        progress(_status(t_rel, main, result.trajectory_length_m))
    return result


def _start_over(client: Any, spec: TrialSpec) -> str:
    """Take the robot's base, then reset what the spec asks; returns what was reset
    ("world", "task" or "none")."""
    reset = spec.reset_kind(bool(client.lockstep))
    # Control first, then the reset: nobody else may step or reset the world in between
    # (ControlHeld names another controller before anything changes).
    _take_base(client, spec.robot)
    if reset == "world":
        client.reset(None if spec.world_seed == "keep" else spec.seed if spec.world_seed is None else spec.world_seed)
    elif reset == "task":
        if client.world_info().world is None:
            reset = "none"  # no world, no task to start over: the trial measures from its own start
        else:
            after = client.reset_task()
            _check_not_at_goal(after, spec.robot)
    return reset


def _start_line(client: Any, spec: TrialSpec, b: Bound, sets: int, reset: str) -> str:
    """The progress line a trial starts with: robot, world, profile, limit, seed, mode, reset."""
    where = f"world {b.info.world} (seed {b.info.seed})" if b.info.world is not None else "no world"
    started = {"world": "world reset", "task": "task reset (the world as it was)", "none": "nothing reset"}[reset]
    return (
        f"{spec.controller} controller on {b.robot.name} ({b.robot.platform}, {b.robot.driver}) in {where},"
        f" profile {b.profile.name}, {sets} sets, limit {b.time_limit_s:g} s, seed {spec.seed},"
        f" {'lockstep' if client.lockstep else 'real time'}, {started}"
    )


def _drive(
    client: Any,
    spec: TrialSpec,
    b: Bound,
    main: MainModule,
    log: TrialLog,
    t_start: float,
    *,
    progress: ProgressFn | None,
    on_step: StepFn | None,
) -> tuple[float, bool]:
    """Step the controller until the task is complete or the time limit; returns the trial's
    time [s] from ``t_start`` and whether the task was completed."""
    name, io, limit = b.robot.name, b.io, b.time_limit_s
    next_progress = spec.progress_every_s
    while True:
        client.read()
        now = client.time_s
        t_rel = now - t_start
        # The task's completion every step, its position when the trajectory takes a point:
        # neither makes a TaskState (one every step cost a batch step several per cent).
        done = client.task_done(name)
        if done is None:
            log.step(t_rel, b.position.x, b.position.y)
        elif log.due(t_rel):
            x, y = client.task_xy(name)  # type: ignore[misc]
            log.step(t_rel, x, y)
        else:
            log.tick(t_rel)
        perc = io.read(now)
        if done is not None and done[0]:
            if done[1] is not None:
                t_rel = min(t_rel, max(0.0, done[1] - t_start))
            main.finish(perc, goal=True)
            return t_rel, True
        if t_rel + 1e-9 >= limit:
            main.finish(perc, goal=False)
            return t_rel, False
        v, w = main.step(perc)
        io.set_speed(v, w)
        if on_step is not None:
            on_step(t_rel, perc, main, client.task_state(name))
        if progress and t_rel + 1e-9 >= next_progress:
            ts = client.task_state(name)
            progress(_status(t_rel, main, ts.distance_m if ts is not None else log.odometry_m))
            next_progress += spec.progress_every_s


def _result(client: Any, spec: TrialSpec, b: Bound, main: MainModule, log: TrialLog, t_rel: float,
            completed: bool, reset: str) -> TrialResult:
    """The trial's record, with the server's task state (contacts, path) where it has a world."""
    ts = client.task_state(b.robot.name)
    log.close(t_rel, (ts.pose.x, ts.pose.y) if ts is not None else None)
    return TrialResult(
        controller=spec.controller,
        robot=b.robot.name,
        platform=b.robot.platform,
        world=b.info.world,
        profile=b.profile.name,
        seed=int(spec.seed),
        completed=completed,
        time_s=float(t_rel),
        time_limit_s=b.time_limit_s,
        collisions=int(main.collisions),
        contacts=int(ts.contacts) if ts is not None else -1,
        idiotypic_difference_rate=float(main.difference_rate),
        selections=int(main.selections),
        trajectory_length_m=float(ts.distance_m) if ts is not None else float(log.odometry_m),
        stop_reason="completed" if completed else "time_limit",
        lockstep=bool(client.lockstep),
        steps=log.steps,
        antigen_periods=[int(x) for x in main.antigen_counts],
        collision_onsets=int(main.collision_onsets),
        trajectory=log.trajectory,
        world_seed=b.info.seed,
        reset=reset,
    )


def run_embedded_trial(
    world: str,
    platform: str,
    spec: TrialSpec,
    *,
    progress: ProgressFn | None = None,
    timeout_s: float = 30.0,
    cpu: int | None = None,
    attach: Callable[[Any], AbstractContextManager[Any]] | None = None,
    transport: str = "inproc",
) -> TrialResult:
    """Run ``spec`` on a lockstep server of its own for ``world`` with one ``platform`` robot.

    The server is built with the spec's seed, so the trial needs no reset. ``transport``:
    "inproc" (a server core in this process) or "zenoh" (an aisd child process, which a
    recorder or a live view can attach to); the result is the same. ``cpu`` (zenoh only): the
    server's engine thread runs alone on that CPU and this process's threads stay off it for
    the trial (Linux; see ``ais.proto.cpus``). ``attach(client)``: a context manager entered
    around the trial (a recorder, a state publisher) whose value is the trial's ``on_step``
    hook (or None).
    """
    from dataclasses import replace

    from ais.client.embedded import check_transport, open_embedded
    from ais.proto.cpus import available_cpus, check_cpu, keep_threads_off, restore_threads

    spec = replace(spec, genes=load_genes(spec.genes), reset=False)  # a bad gene file fails before a server
    check_transport(transport)
    cpus = available_cpus() if cpu is not None else set()  # all of them, before any pinning
    if cpu is not None:
        check_cpu(cpu)
    with open_embedded(world, [platform], seed=spec.seed, transport=transport, timeout_s=timeout_s, cpu=cpu) as emb:
        if cpu is not None:
            keep_threads_off(cpu, cpus)  # the session's threads are started: move them and this one off
        try:
            client = emb.client
            with (attach(client) if attach is not None else nullcontext()) as on_step:
                # The server has this one robot, named by its file's platform when ``platform`` is a file.
                spec = replace(spec, robot=client.world_info().robots[0].name)
                result = run_trial(client, spec, progress=progress, on_step=on_step)
                result.reset = "world"  # not reset, but built for this trial with its seed: the same
                return result
        finally:
            if cpu is not None:
                restore_threads(cpus)
