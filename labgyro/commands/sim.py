"""``labgyro sim``: the simulated rig's true parameters, and the rig served to real drivers.

``labgyro sim info [--rate RATE] [--json]`` prints what the model knows (World.truth).
``labgyro sim serve [--rig FILE] [--pty | --tcp PORT] [--speed X]`` serves every serial
instrument the rig file configures (the simulated rig's rate table and DS345 by default;
a 33500 where the file names one) on pseudo-terminals or 127.0.0.1 TCP ports, the world
in real time times X, prints ``NAME ADDRESS`` per instrument and serves until interrupted.
``labgyro sim run [--rig FILE] -- COMMAND`` runs a program whose ``import nidaqmx`` reads the
simulated rig, the rig served alongside (:mod:`labgyro.commands.sim_run`).
``labgyro sim calibrate RUN.h5|VALUES.toml ... --out RIG.toml`` fits the simulated ring to
measured runs or printed values (:mod:`labgyro.calibration`) and writes a rig file.
"""

import argparse
import math
import os
import sys
import threading
from pathlib import Path
from typing import Any

from labgyro.calibration import (
    Calibration,
    ResponseModel,
    calibrate,
    observations_from_run,
    read_printed,
    rig_update,
    write_rig,
)
from labgyro.commands import emit_json, quantity, sim_run
from labgyro.errors import InputError
from labgyro.rig_config import DEFAULT_RIG, load_rig_config, parse_rig_config
from sim_backends.faults import apply_fault_command
from sim_backends.world import Truth, World


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sim`` subcommand with ``info``, ``serve``, ``run`` and ``calibrate``."""
    parser = subparsers.add_parser(
        "sim",
        help="the simulated rig: its true parameters, or serve it to the instrument drivers",
        description="The simulated rig (manuals/simulators.md).",
    )
    actions = parser.add_subparsers(title="actions", dest="action", required=True)
    info = actions.add_parser(
        "info",
        help="print the simulated rig's true parameters",
        description="The model's natural frequencies, drive resonance, mass anomaly and probes.",
    )
    info.add_argument(
        "--rate",
        type=quantity("angular_rate"),
        default=0.0,
        help="table rate for the frequencies (default 0 rad/s; units e.g. 360deg/s)",
    )
    info.add_argument("--json", action="store_true", help="print one JSON document")
    info.set_defaults(handler=run_info)
    serve = actions.add_parser(
        "serve",
        help="serve the rig file's simulated serial instruments until interrupted",
        description="Serve the byte simulator of every serial instrument the rig file "
        "configures (by default the simulated rig's 1291BR and DS345), to our drivers or "
        "anyone's; prints one 'NAME ADDRESS' line per instrument (with --tcp, the "
        "instruments the file names on PORT, PORT+1, ... in its order, then the others), "
        "then serves until Ctrl-C.",
    )
    serve.add_argument(
        "--rig",
        type=Path,
        default=None,
        help="the rig file whose instruments and [simulation] quirks to serve "
        "(default: the simulated rig)",
    )
    link = serve.add_mutually_exclusive_group()
    link.add_argument(
        "--pty",
        action="store_true",
        help="pseudo-terminals (POSIX; the default unless the rig file's [simulation] link is tcp)",
    )
    link.add_argument(
        "--tcp", type=int, metavar="PORT", help="TCP ports PORT, PORT+1, ... on 127.0.0.1"
    )
    serve.add_argument(
        "--speed",
        type=quantity("dimensionless"),
        default=1.0,
        help="world time per wall time, > 0 (default 1: real time)",
    )
    serve.add_argument(
        "--faults",
        action="store_true",
        help="read fault commands on standard input, e.g. 'rate_table drop', "
        "'generator delay 3', 'rate_table clear' (out of band, never on the wire)",
    )
    serve.set_defaults(handler=run_serve)
    sim_run.register(actions)
    fit = actions.add_parser(
        "calibrate",
        help="fit the simulated ring to measured runs or printed values; write a rig file",
        description="Fit the simulated ring's frequency, damping, mass-mismatch response (the "
        "axial modal-mass share) and probe gains to frequency-sweep, ring-down and "
        "mass-mismatch run files and TOML files of printed values; write a rig file whose "
        "[simulation] section reproduces them and print the residuals.",
    )
    fit.add_argument(
        "inputs", nargs="+", type=Path, help="run files (.h5) or printed values (.toml)"
    )
    fit.add_argument("--out", type=Path, required=True, help="the rig file to write")
    fit.add_argument(
        "--rig",
        type=Path,
        default=DEFAULT_RIG,
        help="the rig file to start from (default: simulated)",
    )
    fit.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="hold a parameter (ring_frequency, damping_ratio, mass_share, gain, node_gain)",
    )
    fit.add_argument("--json", action="store_true", help="print one JSON document")
    fit.set_defaults(handler=run_calibrate)


def run_info(args: argparse.Namespace) -> int:
    """Print the rig's truth at ``--rate``."""
    truth = World().truth(args.rate)
    if args.json:
        emit_json(truth_document(truth))
    else:
        print(truth_text(truth))
    return 0


def truth_document(truth: Truth) -> dict[str, Any]:
    """The JSON form of ``truth`` (SI units, named in the keys)."""
    return {
        "rate_rad_s": truth.rate,
        "natural_frequencies_hz": list(truth.natural_frequencies_hz),
        "drive_resonance_hz": truth.drive_resonance_hz,
        "calibration_hz": truth.calibration_hz,
        "damping_ratio": truth.damping_ratio,
        "mass_anomaly": {
            "fraction": truth.point_mass_fraction,
            "angle_rad": truth.point_mass_angle,
        },
        "probes": [
            {
                "name": probe.name,
                "angle_rad": probe.angle,
                "sensitivity_v_per_m": probe.sensitivity,
                "offset_v": probe.offset,
                "noise_v": probe.noise,
                "spot_half_angle_rad": probe.spot_half_angle,
            }
            for probe in truth.probes
        ],
    }


def truth_text(truth: Truth) -> str:
    """``truth`` for people: degrees where the lab thinks in degrees."""
    low, high = truth.natural_frequencies_hz
    lines = [
        f"table rate          {truth.rate:g} rad/s ({math.degrees(truth.rate):g} deg/s)",
        f"natural frequencies {low:.6g} Hz, {high:.6g} Hz",
        f"drive resonance     {truth.drive_resonance_hz:.6g} Hz",
        f"calibrated to       {truth.calibration_hz:g} Hz at rest",
        f"damping ratio       {truth.damping_ratio:g}",
        f"mass anomaly        {truth.point_mass_fraction:g} of the ring's mass at "
        f"{math.degrees(truth.point_mass_angle):g} deg",
    ]
    for probe in truth.probes:
        lines.append(
            f"probe {probe.name:<13} {math.degrees(probe.angle):g} deg, "
            f"{probe.sensitivity:g} V/m, offset {probe.offset:g} V, noise {probe.noise:g} V, "
            f"spot +-{math.degrees(probe.spot_half_angle):g} deg"
        )
    return "\n".join(lines)


def run_calibrate(args: argparse.Namespace) -> int:
    """Fit, write the rig file, print the parameters and residuals."""
    observations = []
    for path in args.inputs:
        if path.suffix.lower() == ".toml":
            observations += read_printed(path)
        else:
            observations += observations_from_run(path)
    fixed = {}
    for item in args.fix:
        name, _, value = item.partition("=")
        try:
            fixed[name.strip()] = float(value)
        except ValueError:
            raise InputError(f"--fix {item!r}: the value must be a number") from None
    base = load_rig_config(args.rig)
    result = calibrate(observations, response=response_model(base.amplifier_gain), fixed=fixed)
    update = rig_update(result, base.amplifier_gain, None)
    header = [
        f"Calibrated by `labgyro sim calibrate` from {', '.join(p.name for p in args.inputs)}",
        f"chi^2 = {result.chi2:.3g} for {result.dof} degrees of freedom",
        *(
            f"{name} = {e.value:.6g} +- {e.standard_error:.2g}"
            for name, e in result.parameters.items()
            if name in result.fitted
        ),
    ]
    text = write_rig(args.rig.read_text(encoding="utf-8"), update, header)
    parse_rig_config(text, source=str(args.out))  # it must load as a rig
    args.out.write_text(text, encoding="utf-8")
    if args.json:
        emit_json(calibration_document(result, args.out))
    else:
        print(calibration_text(result, args.out))
    return 0


def response_model(amplifier_gain: float) -> ResponseModel:
    """The default simulated rig's drive force per volt and probe shapes, at ``amplifier_gain``."""
    world = World()
    scale = amplifier_gain / world.settings.excitation.amplifier_gain
    shapes = {}
    for probe in world.settings.probes:
        spot = 2.0 * probe.spot_half_angle
        average = math.sin(spot) / spot if spot else 1.0
        shapes[probe.name] = (
            average * math.cos(2.0 * probe.angle),
            average * math.sin(2.0 * probe.angle),
        )
    force = world.excitation.modal_force_per_volt * scale
    return ResponseModel((float(force[0]), float(force[1])), shapes)


def calibration_document(result: Calibration, out: Path) -> dict[str, Any]:
    """The JSON form of a calibration."""
    return {
        "rig_file": str(out),
        "parameters": {
            name: {**e.document(), "fitted": name in result.fitted}
            for name, e in result.parameters.items()
        },
        "chi2": result.chi2,
        "dof": result.dof,
        "residuals": result.residuals(),
    }


def calibration_text(result: Calibration, out: Path) -> str:
    """The calibration for people: parameters with 95 % intervals, then the residuals."""
    lines = [f"wrote {out}"]
    for name, e in result.parameters.items():
        if name in result.fitted:
            low, high = e.interval()
            lines.append(
                f"{name:15s} {e.value:.6g} +- {e.standard_error:.2g} "
                f"(95 %: {low:.6g} to {high:.6g})"
            )
    lines.append(f"chi^2 {result.chi2:.3g} for {result.dof} degrees of freedom")
    lines.append(f"{'observation':58s} {'measured':>11s} {'model':>11s} {'resid/sigma':>11s}")
    for row in result.residuals():
        lines.append(
            f"{(row['kind'] + ': ' + row['source'])[:58]:58s} {row['measured']:11.6g} "
            f"{row['model']:11.6g} {row['normalised']:11.2f}"
        )
    return "\n".join(lines)


def run_serve(args: argparse.Namespace, stop: threading.Event | None = None) -> int:
    """Serve until Ctrl-C (or until ``stop`` is set); exit status 0."""
    if not (math.isfinite(args.speed) and args.speed > 0.0):
        raise InputError(f"--speed {args.speed!r} must be > 0")
    from labgyro.served_rig import serve_rig_file  # the rig's instruments, loaded when served

    config = load_rig_config(args.rig)
    tcp = args.tcp
    if tcp is None and not args.pty and config.simulation.link == "tcp":
        tcp = 0
    if tcp is None and not hasattr(os, "openpty"):
        raise InputError("pseudo-terminals need a POSIX system: use --tcp PORT")
    stop = stop or threading.Event()
    try:
        with serve_rig_file(config, tcp_port=tcp, speed=args.speed) as rig:
            for name, address in rig.addresses.items():
                print(f"{name} {address}", flush=True)
            if args.faults:
                _fault_console(rig, stop)
            while not stop.wait(0.2):
                pass
    except KeyboardInterrupt:
        print("labgyro sim serve: stopped", file=sys.stderr)
    return 0


def _fault_console(rig, stop: threading.Event) -> None:
    """Apply the fault commands typed on standard input until it closes (in a thread)."""

    def read() -> None:
        for line in sys.stdin:
            if not line.strip():
                continue
            try:
                print(apply_fault_command(line, rig.links), flush=True)
            except InputError as error:
                print(f"labgyro sim serve: error: {error}", file=sys.stderr, flush=True)

    threading.Thread(target=read, name="fault console", daemon=True).start()
