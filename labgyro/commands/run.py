"""``labgyro run PROTOCOL`` and ``labgyro protocols``: experiment protocols from the terminal.

``run`` builds the rig (``--rig CONFIG``, or the simulated rig with ``--sim`` or when no
configuration is given), dry-runs the protocol, runs it with a progress bar, prints the
result and writes the run file and its figures. ``--dry-run`` stops after the check and
prints the plan. On hardware, the steps done by hand are asked on the terminal.
Exit status: 0 complete, 2 refused input (nothing moved), 1 aborted or failed.

``--param drive_frequency=measured`` takes the newest natural frequency recorded in the
data directory's ``rig-state.json`` (by ``frequency-sweep``); the value and the run it
came from are printed on stderr, and a refusal (exit 2) says when there is none. What
a complete run measured is recorded there, and printed.

Pause and resume (POSIX): ``kill -USR1 PID`` pauses the run (acquisition goes on, the
interrupted step runs again from its start on resume), ``kill -USR2 PID`` resumes it.
"""

import argparse
import contextlib
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from labgyro.commands import add_parameter_option, add_rig_options, emit_json
from labgyro.commands.progress import ProgressBar
from labgyro.errors import InputError
from labgyro.operator import Prompt
from labgyro.rig import build_rig
from labgyro.rig_config import DEFAULT_RIG, load_rig_config
from labgyro.rig_state import RigState, state_path
from labgyro.storage.schema import RunStatus

EXIT_FAILED = 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` and ``protocols`` subcommands."""
    parser = subparsers.add_parser(
        "run",
        help="run an experiment protocol on the simulated rig or on hardware",
        description=(
            "Dry-run, then run PROTOCOL: every set point is checked against the rig's limits "
            "before anything moves, the rig is left safe however the run ends, and the run "
            "file (HDF5) and figures (PNG) are written. See `labgyro protocols`."
        ),
    )
    parser.add_argument("protocol", help="the protocol's name (see `labgyro protocols`)")
    add_rig_options(parser)
    add_parameter_option(
        parser, "set a parameter (units allowed, e.g. rates=0,180deg/s); repeatable"
    )
    parser.add_argument("--output", type=Path, help="folder of the run file (default: the rig's)")
    parser.add_argument("--notes", default="", help="operator notes stored in the run file")
    parser.add_argument(
        "--dry-run", action="store_true", help="check and print the plan; nothing moves"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.set_defaults(handler=run)

    listing = subparsers.add_parser(
        "protocols",
        help="list the experiment protocols and their parameters",
        description="Every protocol with its parameters: unit, default and range.",
    )
    listing.add_argument("--json", action="store_true", help="print one JSON document")
    listing.set_defaults(handler=list_protocols)


class TerminalOperator:
    """Asks the operator on the terminal: Enter when done, ``n`` to decline."""

    def ask(self, prompt: Prompt) -> bool:
        """Show the prompt on stderr and wait for the answer on stdin.

        Enter (or y, yes, done) confirms, n or no declines; anything else is asked again,
        so a typo never confirms a step. End of input declines.
        """
        print(f"\n== {prompt.title} ==", file=sys.stderr)
        if prompt.safety:
            print(f"!! {prompt.safety}", file=sys.stderr)
        print(prompt.instruction, file=sys.stderr)
        while True:
            print("Enter when done, n to stop: ", end="", file=sys.stderr)
            sys.stderr.flush()
            line = sys.stdin.readline()
            answer = line.strip().lower()
            if not line or answer in ("n", "no"):
                return False
            if answer in ("", "y", "yes", "done"):
                return True
            print(f"{line.strip()!r} is neither Enter nor n.", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run (or dry-run) the protocol and report."""
    from labgyro.gui.figures import save_figure
    from protocols.base import dry_run, run_protocol
    from protocols.parameters import measured_note, resolve_measured
    from protocols.registry import get_protocol
    from protocols.session import RunControl

    protocol = get_protocol(args.protocol)
    config = load_rig_config(args.rig if args.rig is not None else DEFAULT_RIG)
    given = dict(args.param)
    state = RigState(state_path(args.output if args.output is not None else config.data_directory))
    resolved, used = resolve_measured(protocol.parameters, given, state)
    for parameter in protocol.parameters:
        if parameter.name in used:
            print(f"labgyro run: {measured_note(parameter, used[parameter.name])}", file=sys.stderr)
    plan = dry_run(protocol, config, resolved, rehearse=args.dry_run)  # a run rehearses it
    if args.dry_run:
        _print_plan(plan, config, args.json)
        return 0
    bar = ProgressBar(protocol.name)
    control = RunControl(on_progress=lambda fraction, _: bar.update(fraction, 1.0))
    with (
        build_rig(config, operator=None if config.simulated else TerminalOperator()) as rig,
        _pause_signals(control),
    ):
        drivers = rig.drivers
        outcome = run_protocol(
            protocol,
            rig,
            given,
            directory=args.output,
            control=control,
            operator_notes=args.notes,
            save_figure=save_figure,
        )
    acquisition = outcome.acquisition.as_json() if outcome.acquisition is not None else None
    bar.update(1.0, 1.0)
    results = outcome.result.summary if outcome.result is not None else {}
    if args.json:
        emit_json(
            {
                "protocol": protocol.name,
                "status": outcome.status.value,
                "run_file": str(outcome.run_file),
                "results": results,
                "figures": [str(path) for path in outcome.figures],
                "reason": outcome.reason,
                "drivers": drivers,
                "acquisition": acquisition,
            }
        )
    else:
        print(f"{protocol.name}: {outcome.status.value}; run file {outcome.run_file}")
        for line in outcome.result.lines if outcome.result is not None else ():
            print(f"  {line}")
        for path in outcome.figures:
            print(f"  figure {path}")
        for line in _recorded(protocol, outcome, state):
            print(f"  {line}")
    if outcome.status is not RunStatus.COMPLETE or outcome.error is not None:
        print(f"labgyro run: {outcome.status.value}: {outcome.reason}", file=sys.stderr)
        return EXIT_FAILED
    if outcome.reason:
        print(f"labgyro run: WARNING: {outcome.reason}", file=sys.stderr)
    return 0


def _recorded(protocol: Any, outcome: Any, state: RigState) -> list[str]:
    """What the run recorded in the rig state, read back from it."""
    if outcome.result is None or outcome.run_file is None:
        return []
    try:
        entries = [state.latest(name) for name in protocol.measured(outcome.result)]
    except InputError:  # a corrupt record: the outcome's reason says so already
        return []
    return [
        f"recorded {entry.name} = {entry.value:.6g} {entry.unit} in {state.path}"
        for entry in entries
        if entry is not None and entry.run_file == str(outcome.run_file)
    ]


@contextlib.contextmanager
def _pause_signals(control: Any):
    """SIGUSR1 pauses and SIGUSR2 resumes the run while the block runs (POSIX only)."""
    if not hasattr(signal, "SIGUSR1") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def pause(*_: Any) -> None:
        control.pause()
        print("\nlabgyro run: paused (acquisition goes on); SIGUSR2 resumes", file=sys.stderr)

    def resume(*_: Any) -> None:
        control.resume()
        print("\nlabgyro run: resumed", file=sys.stderr)

    previous = signal.signal(signal.SIGUSR1, pause), signal.signal(signal.SIGUSR2, resume)
    try:
        yield
    finally:
        signal.signal(signal.SIGUSR1, previous[0])
        signal.signal(signal.SIGUSR2, previous[1])


def _print_plan(plan: Any, config: Any, as_json: bool) -> None:
    from protocols.rehearsal import bounds

    steps = [step.description for step in plan.steps]
    rehearsal = plan.rehearsal
    commanded = bounds(rehearsal, config.limits)
    if as_json:
        emit_json(
            {
                "protocol": plan.protocol.name,
                "status": "planned",
                "rig": config.name,
                "parameters": _shown_values(plan),
                "steps": steps,
                "duration_s": plan.duration_s,
                "rehearsal": {
                    "commands": len(rehearsal.commands),
                    "bounds": commanded,
                    "ended_early": rehearsal.ended_early,
                },
            }
        )
        return
    print(
        f"{plan.protocol.name} on {config.name}: {len(steps)} steps, about "
        f"{_duration(plan.duration_s)} of rig time; nothing moved"
    )
    for number, step in enumerate(steps, start=1):
        print(f"  {number:3d}. {step}")
    print(
        f"rehearsed on a recording rig (simulated, no byte to the rig): "
        f"{len(rehearsal.commands)} commands, each within the rig's limits"
    )
    for line in commanded:
        print(f"  {line}")
    if rehearsal.ended_early:
        print(f"  {rehearsal.ended_early}")


def _shown_values(plan: Any) -> dict[str, str]:
    return {p.name: p.format(plan.values[p.name]) for p in plan.protocol.parameters}


def _duration(seconds: float) -> str:
    if seconds < 120.0:
        return f"{seconds:.0f} s"
    return f"{seconds / 60.0:.1f} min" if seconds < 7200.0 else f"{seconds / 3600.0:.1f} h"


def list_protocols(args: argparse.Namespace) -> int:
    """List every protocol and its parameters; a plug-in that failed to load, on stderr."""
    from labgyro.instruments import plugin_errors
    from protocols.registry import PLUGIN_ERRORS, PROTOCOLS

    for problem in (*PLUGIN_ERRORS, *plugin_errors()):
        print(f"labgyro protocols: {problem}", file=sys.stderr)

    if args.json:
        emit_json(
            {
                name: {
                    "title": protocol.title,
                    "description": protocol.description,
                    "parameters": [p.describe() for p in protocol.parameters],
                }
                for name, protocol in PROTOCOLS.items()
            }
        )
        return 0
    for name, protocol in PROTOCOLS.items():
        print(f"{name}: {protocol.title}")
        for parameter in protocol.parameters:
            shown = parameter.describe()
            bounds = ""
            if shown["minimum"] is not None or shown["maximum"] is not None:
                bounds = f" [{shown['minimum'] or ''} .. {shown['maximum'] or ''}]"
            choices = f" one of {', '.join(shown['choices'])}" if shown["choices"] else ""
            print(
                f"    {parameter.name:<14} {shown['default']:<16} {parameter.description}"
                f"{bounds}{choices}"
            )
        print()
    print("Set a parameter with --param NAME=VALUE; a bare number is in the unit shown.")
    return 0
