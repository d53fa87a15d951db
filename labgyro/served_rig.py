"""A rig file's serial instruments, simulated on one world and served to any client.

What ``labgyro sim serve --rig FILE`` runs, and what tests run in-process:
:func:`serve_rig_file` builds the world of the rig file's ``[simulation]`` and the byte
simulator each serial instrument's kind names (the 1291BR's, the DS345's, the 33500's,
with the rig file's ``[simulation.*]`` quirks), and serves them on pseudo-terminals or
127.0.0.1 TCP ports, named by their roles (``rate_table``, ``generator``).
"""

import contextlib
from collections.abc import Iterator
from pathlib import Path

from labgyro.errors import InputError
from labgyro.instruments import roles
from labgyro.rig import world_settings
from labgyro.rig_config import RigConfig
from sim_backends.serve import ServedRig, serve_rig
from sim_backends.world import World


def served_sections(config: RigConfig) -> list[str]:
    """The sections of ``config``'s serial instruments: those the file names, in its order,
    then those it leaves to the defaults (so ``--tcp PORT`` gives PORT to the first named)."""
    serial = [
        section
        for section in config.instruments
        if config.kind(section).serial and config.kind(section).simulator is not None
    ]
    named = [section for section in config.document if section in serial]
    return named + [section for section in serial if section not in named]


@contextlib.contextmanager
def serve_rig_file(
    config: RigConfig,
    *,
    tcp_port: int | None = None,
    speed: float | None = 1.0,
    link_folder: Path | None = None,
) -> Iterator[ServedRig]:
    """Serve ``config``'s serial instruments until the block ends (see :func:`serve_rig`).

    ``tcp_port`` None: pseudo-terminals; else the instruments on ``tcp_port``,
    ``tcp_port + 1``, ... in :func:`served_sections`' order (0: free ports). ``speed``:
    world time per wall time, or None for a world the caller advances.
    """
    sections = served_sections(config)
    if not sections:
        raise InputError(f"rig configuration {config.source} has no serial instrument to serve")
    if tcp_port is not None and not 0 <= tcp_port <= 65536 - len(sections):
        raise InputError(
            f"--tcp {tcp_port}: the {len(sections)} ports from it must be in 0-65535 "
            "(0: free ports)"
        )
    world = World(world_settings(config))
    simulators = {
        roles()[section].name: config.kind(section).simulator(world, config) for section in sections
    }
    with serve_rig(
        world, simulators, tcp_port=tcp_port, speed=speed, link_folder=link_folder
    ) as rig:
        yield rig
