"""``labgyro sim run [--rig FILE] [--pty | --tcp PORT] -- COMMAND ...``: a program on the rig.

The simulated rig of the rig file is served in real time: its rate table and generator
simulators on pseudo-terminals (or 127.0.0.1 TCP ports), its NI card behind the
simulated NI-DAQmx driver. ``COMMAND`` runs as a child whose ``import nidaqmx`` is the
real nidaqmx-python talking to that driver (the start-up hook in
``sim_backends/daqmx/dropin``), so an unchanged acquisition script reads the ring's
probes, and the table and generator it or any other program drives over their links are
the same world's. The links' addresses are printed on stderr, ``NAME ADDRESS``, and given
to the child as ``LABGYRO_SIM_RATE_TABLE`` and ``LABGYRO_SIM_GENERATOR``. The exit
status is the child's (128 + N when a signal N ended it).
"""

import argparse
import contextlib
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import sim_backends.daqmx
from labgyro.errors import InputError
from labgyro.instruments.ni_daq import physical_channels
from labgyro.rig_config import DEFAULT_RIG, RigConfig, load_rig_config
from labgyro.served_rig import serve_rig_file
from sim_backends.daqmx.server import DriverServer
from sim_backends.nidaqmx_sim import SimulatedNidaqmx
from sim_backends.serve import WorldRunner

#: The folder whose ``sitecustomize`` points the child's nidaqmx at the served driver.
DROP_IN = Path(sim_backends.daqmx.__file__).parent / "dropin"


def register(actions: argparse._SubParsersAction) -> None:
    """Add ``sim run`` to the ``sim`` actions."""
    run = actions.add_parser(
        "run",
        help="run a program whose `import nidaqmx` reads the simulated rig, the rig served",
        description="Serve the simulated rig in real time (rate table and generator on "
        "pseudo-terminals or TCP, printed on stderr as 'NAME ADDRESS') and run COMMAND with "
        "its nidaqmx on the simulated NI card; the exit status is COMMAND's. 'python' in "
        "COMMAND is the Python labgyro runs on (its folder comes first on PATH).",
    )
    run.add_argument(
        "--rig",
        type=Path,
        default=DEFAULT_RIG,
        help="the rig file (default: the simulated rig, protocols/rigs/simulated.toml)",
    )
    link = run.add_mutually_exclusive_group()
    link.add_argument("--pty", action="store_true", help="pseudo-terminals (POSIX; the default)")
    link.add_argument(
        "--tcp", type=int, metavar="PORT", help="TCP ports PORT, PORT+1, ... on 127.0.0.1 (0: free)"
    )
    run.add_argument("program", nargs=argparse.REMAINDER, help="-- COMMAND [ARGUMENT ...]")
    run.set_defaults(handler=run_program)


def run_program(args: argparse.Namespace) -> int:
    """Serve the rig, run the program, return its exit status."""
    program = list(args.program)
    if program[:1] == ["--"]:
        program = program[1:]
    if not program:
        raise InputError("give the program to run after --, e.g. -- python my_daq.py")
    if args.tcp is not None and not 0 <= args.tcp <= 65535:
        raise InputError(f"--tcp {args.tcp}: the port must be in 0-65535")
    if args.tcp is None and not hasattr(os, "openpty"):
        raise InputError("pseudo-terminals need a POSIX system: use --tcp PORT")
    config = load_rig_config(args.rig)
    with served_rig(config, tcp_port=args.tcp) as environment:
        return _exit_status(_run_child(program, environment))


@contextlib.contextmanager
def served_rig(config: RigConfig, *, tcp_port: int | None = None) -> Iterator[dict[str, str]]:
    """The simulated rig of ``config`` served in real time; yields the child's environment.

    Its serial instruments on pseudo-terminals (``tcp_port`` None) or TCP, its NI card
    behind the simulated driver; prints each link as ``NAME ADDRESS`` on stderr. On
    leaving, the child's tasks are cleared and the world is put in its safe state.
    """
    for section, instrument in config.instruments.items():
        if getattr(instrument, "backend", "simulated") == "hardware":
            raise InputError(
                f"rig configuration {config.source}: {section}.backend is 'hardware'; "
                "`sim run` serves a simulated rig only"
            )
    with serve_rig_file(config, tcp_port=tcp_port, speed=None) as served:
        world = served.world
        wiring = {physical: channel.name for physical, channel in physical_channels(config)}
        card = SimulatedNidaqmx(
            world,
            wiring,
            ao_channel=config.shaker.output_channel,
            lock=served.lock,
            terminal_configurations=config.simulation.daq.terminal_configurations,
            max_input_range=config.simulation.daq.max_input_range,
            runner_fed=True,
        )
        server = DriverServer(card.interpreter).start()
        runner = WorldRunner(world, served.lock, 1.0, on_samples=card.device.record)
        runner.start()
        try:
            for name, address in served.addresses.items():
                print(f"{name} {address}", file=sys.stderr, flush=True)
            channels = " ".join(f"{p}={name}" for p, name in wiring.items())
            print(f"daq {channels} {config.shaker.output_channel}=shaker", file=sys.stderr)
            yield _environment(served.addresses, server)
        finally:
            runner.stop()
            server.stop()
            with served.lock:
                world.safe_state()


def _environment(addresses: dict[str, str], server: DriverServer) -> dict[str, str]:
    environment = dict(os.environ)
    environment.update(server.environment())
    for name, address in addresses.items():
        environment[f"LABGYRO_SIM_{name.upper()}"] = address
    paths = [str(DROP_IN), environment.get("PYTHONPATH", "")]
    environment["PYTHONPATH"] = os.pathsep.join(p for p in paths if p)
    folders = [str(Path(sys.executable).parent), environment.get("PATH", "")]
    environment["PATH"] = os.pathsep.join(p for p in folders if p)
    return environment


def _run_child(program: list[str], environment: dict[str, str]) -> int:
    """The program's return code; Ctrl-C reaches it (same process group) and we wait."""
    try:
        child = subprocess.Popen([*program], env=environment)  # an argument list, no shell
    except OSError as error:
        raise InputError(f"cannot run {program[0]!r}: {error.strerror or error}") from None
    while True:
        try:
            return child.wait()
        except KeyboardInterrupt:
            continue


def _exit_status(returncode: int) -> int:
    """A shell's exit status of a return code (a signal N is 128 + N)."""
    if returncode < 0 and -returncode in {s.value for s in signal.Signals}:
        return 128 - returncode
    return returncode
