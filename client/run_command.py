"""``aisc run``'s body: one trial's options (:class:`RunOptions`), their checks, and :func:`run`.

:func:`run` runs the trial the options describe on an embedded lockstep server (started
here, stopped afterwards) or, with ``connect``, on that server as it is, and returns its
:class:`~ais.client.trial.TrialResult`; :func:`result_lines` are the lines the command ends
with. Bad options raise ValueError with the message the command prints (naming the option);
the command (``ais.client.cli``) only collects its options, handles signals and prints.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ais.client.trial import TrialResult

SayFn = Callable[[str], None]

# Options that have no effect in the other mode, with why: an error, not ignored.
EMBEDDED_ONLY = (("--world", "the server's world is the one it serves"), ("--cpu", "start aisd with --cpu"),
                 ("--transport", "--connect always reaches its server over Zenoh"))
CONNECT_ONLY = (("--reset", "the embedded server starts a fresh world with --seed"),
                ("--config", "the embedded server and aisc share a private loopback link"),
                ("--prefix", "the embedded server uses its own"))


def parse_color(text: str) -> int:
    """A colour option (``0x0000FF``, ``#0000ff`` or decimal) as 0xRRGGBB."""
    t = text.strip().lower()
    try:
        value = int(t[1:], 16) if t.startswith("#") else int(t, 0)
    except ValueError:
        raise ValueError(f"--target-color {text!r}: give 0xRRGGBB, e.g. 0x0000FF") from None
    if not 0 <= value <= 0xFFFFFF:
        raise ValueError(f"--target-color {text!r}: must be 0x000000..0xFFFFFF")
    return value


@dataclass(frozen=True)
class RunOptions:
    """The options of ``aisc run`` as given on the command line (None: not given).

    Grouped as the command reads them: which server (an embedded one: ``world``, ``cpu``,
    ``transport``; or ``connect`` with ``reset``, ``prefix``, ``config``), the trial, the
    output. The checks are methods, which :func:`run` calls in the command's order.
    """

    controller: str  # "idiotypic" or "rl"
    # which server
    connect: str | None = None
    reset: bool = False
    prefix: str | None = None
    config: Path | None = None
    timeout: float = 10.0
    world: str | None = None
    cpu: int | None = None
    transport: str | None = None
    # the trial
    robot: str | None = None
    genes: Path | None = None
    params: Path | None = None
    profile: str | None = None
    zeta: float | None = None
    max_time: float | None = None
    seed: int | None = None
    target_color: str | None = None
    # the output
    progress_every: float = 30.0
    as_json: bool = False
    record: Path | None = None

    def check_mode(self) -> None:
        """Refuse an option of the embedded server with --connect, or one of --connect without it."""
        given = {"--world": self.world is not None, "--cpu": self.cpu is not None, "--reset": self.reset,
                 "--config": self.config is not None, "--prefix": self.prefix is not None,
                 "--transport": self.transport is not None}
        if self.connect is not None:
            for opt, why in EMBEDDED_ONLY:
                if given[opt]:
                    raise ValueError(f"{opt} is for the embedded server, not with --connect: {why}")
        else:
            for opt, why in CONNECT_ONLY:
                if given[opt]:
                    raise ValueError(f"{opt} is for --connect: {why}")

    def check_limits(self) -> None:
        """Refuse a time limit that is not positive or a negative seed."""
        if self.max_time is not None and not self.max_time > 0:
            raise ValueError(f"--max-time {self.max_time}: must be > 0")
        if self.seed is not None and self.seed < 0:
            raise ValueError(f"--seed {self.seed}: must be >= 0")

    def target_rgb(self) -> int | None:
        """--target-color as 0xRRGGBB, None when not given (the world's task colour)."""
        return parse_color(self.target_color) if self.target_color is not None else None

    def embedded_transport(self) -> str:
        """The embedded server's transport: --transport, else zenoh for --record or --cpu, else inproc."""
        from ais.client.embedded import check_transport

        if self.transport is not None:
            return check_transport(self.transport)
        return "zenoh" if self.record is not None or self.cpu is not None else "inproc"


def run(options: RunOptions, say: SayFn) -> TrialResult:
    """Run the trial ``options`` describe and return its result; ``say`` gets the progress lines.

    The options are checked in the command's order (the mode, the colour, the gene, params
    and profile files, then the limits), so the first thing wrong is the one named.
    """
    from ais.client.controller.params import resolve_params
    from ais.client.controller.profile import resolve_profile
    from ais.client.trial import load_genes

    options.check_mode()
    target = options.target_rgb()
    seq = load_genes(options.genes)
    ctrl = resolve_params(options.params)
    prof = resolve_profile(options.profile) if options.profile else None
    options.check_limits()
    spec_args: dict[str, Any] = dict(
        controller=options.controller, genes=seq, params=ctrl, profile=prof,
        profile_overrides={"transfer.zeta": options.zeta} if options.zeta is not None else None,
        max_time_s=options.max_time, seed=options.seed or 0, progress_every_s=options.progress_every,
        target_color=target,
    )
    hooks = dict(record=options.record, bar=not options.as_json, limit_s=options.max_time)
    if options.connect is None:
        return _run_embedded(options, spec_args, hooks, say)
    return _run_connected(options, spec_args, hooks, say)


def _run_embedded(options: RunOptions, spec_args: dict[str, Any], hooks: dict[str, Any], say: SayFn) -> TrialResult:
    """On a lockstep server of ``--world`` built with ``--seed``, started for this trial."""
    from ais.client.tools.trialhooks import trial_hooks
    from ais.client.trial import TrialSpec, run_embedded_trial

    platform, wname = options.robot or "pioneer", options.world or "W2"
    how = options.embedded_transport()
    where = "in this process" if how == "inproc" else "as a child process (zenoh)"
    say(f"starting an embedded lockstep aisd {where}: world {wname}, robot {platform}, seed {options.seed or 0}")
    spec = TrialSpec(robot=platform, **spec_args)
    return run_embedded_trial(wname, platform, spec, progress=say, timeout_s=options.timeout, cpu=options.cpu,
                              attach=lambda c: trial_hooks(c, c.world_info().robots[0].name, **hooks),
                              transport=how)


def _run_connected(options: RunOptions, spec_args: dict[str, Any], hooks: dict[str, Any], say: SayFn) -> TrialResult:
    """On ``--connect``'s server as it is: the task starts over first, or with --reset the world."""
    from ais.client.player import PlayerClient
    from ais.client.tools.trialhooks import trial_hooks
    from ais.client.trial import TrialSpec, run_trial

    with PlayerClient(options.connect, prefix=options.prefix or "ais", timeout_s=options.timeout,
                      config_file=options.config) as client:
        name = options.robot
        if name is None:
            robots = client.world_info().robots
            if len(robots) != 1:
                raise ValueError(
                    f"--robot is needed: the server has robots {', '.join(r.name for r in robots) or 'none'}"
                )
            name = robots[0].name
        spec = TrialSpec(robot=name, reset="world" if options.reset else "task",
                         world_seed="keep" if options.seed is None else options.seed, **spec_args)
        with trial_hooks(client, name, **hooks) as on_step:
            return run_trial(client, spec, progress=say, on_step=on_step)


def result_line(result: TrialResult) -> str:
    """The one-line verdict ``aisc run`` ends with."""
    verdict = "completed" if result.completed else "FAILED (time limit)"
    return (
        f"{result.controller} on {result.robot} in {result.world or 'no world'}: {verdict} at t = {result.time_s:.1f} s,"
        f" {result.collisions} collisions (antigens 6-8),"
        f" {f'{result.contacts} contacts' if result.contacts >= 0 else 'contacts not counted (no world)'},"
        f" e = {result.idiotypic_difference_rate:.1%} over {result.selections} selections,"
        f" path {result.trajectory_length_m:.2f} m"
    )


def result_lines(result: TrialResult, as_json: bool) -> list[str]:
    """What ``aisc run`` prints after the trial: the verdict line, with ``as_json`` the summary as JSON."""
    lines = [result_line(result)]
    if as_json:
        lines.append(json.dumps(result.summary(), sort_keys=True))
    return lines
