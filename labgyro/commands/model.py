"""``labgyro model``: natural frequencies of a ring preset against table rate and mass mismatch.

Reproduces the layout of the thesis's Tables 4.2 and 4.3, and adds a point mass at
chosen angles on the ring (the experiments of Table 5.2).
"""

import argparse
import math
from typing import Any

import numpy as np

from labgyro.commands import emit_json, quantity, quantity_list
from labgyro.ring import (
    PRESETS,
    Kappa2Form,
    NaturalFrequencies,
    RingConstants,
    calibrate_radial_support,
    drive_resonance,
    mismatch_mass_matrix,
    modal_system,
    natural_frequencies,
    point_mass_matrix,
    preset,
    ring_constants,
)

DEFAULT_RATES = "0,2pi,10pi"
DEFAULT_ANGLES = "0deg,22.5deg,45deg"
DEFAULT_DAMPING_RATIO = 0.01


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``model`` subcommand."""
    parser = subparsers.add_parser(
        "model",
        help="natural frequencies of a ring against table rate and mass mismatch",
        description=(
            "Natural frequencies of the ring's flexural mode pair against table rate and mass "
            "mismatch dm (as thesis Tables 4.2 and 4.3), and with a point mass at chosen angles."
        ),
    )
    parser.add_argument("--preset", default="mems", choices=sorted(PRESETS), help="ring preset")
    parser.add_argument(
        "--rates",
        type=quantity_list("angular_rate"),
        default=DEFAULT_RATES,
        help=f"table rates, comma-separated (default {DEFAULT_RATES} rad/s; units e.g. 360deg/s)",
    )
    parser.add_argument(
        "--mismatches",
        type=quantity_list("dimensionless"),
        default="0",
        help="mass mismatch dm on the sensing coordinate, comma-separated, each > -1 (default 0)",
    )
    parser.add_argument(
        "--point-mass",
        type=quantity("dimensionless"),
        metavar="FRACTION",
        help="add rows for a point mass of this fraction of the ring's mass (0.025 or 2.5%%)",
    )
    parser.add_argument(
        "--angles",
        type=quantity_list("angle"),
        default=DEFAULT_ANGLES,
        help=f"angles of the point mass from the drive anti-node (default {DEFAULT_ANGLES})",
    )
    parser.add_argument(
        "--damping-ratio",
        type=float,
        default=DEFAULT_DAMPING_RATIO,
        help="damping ratio used for the drive resonance of point-mass rows (default %(default)s)",
    )
    parser.add_argument(
        "--kappa2-form",
        default=Kappa2Form.THESIS_CODE.value,
        choices=[form.value for form in Kappa2Form],
        help="expression for the centrifugal constant kappa2 (default %(default)s)",
    )
    parser.add_argument(
        "--calibrate-to",
        type=quantity("frequency"),
        metavar="FREQUENCY",
        help="add the radial support stiffness that sets the stationary frequency (e.g. 10.4Hz)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Compute the table and print it."""
    geometry = preset(args.preset)
    if args.calibrate_to is not None:
        geometry = calibrate_radial_support(geometry, args.calibrate_to)
    constants = ring_constants(geometry, args.kappa2_form)
    stationary = natural_frequencies(modal_system(constants))
    rows = [
        _row(constants, stationary, rate, mismatch_mass_matrix(dm), mismatch=dm)
        for dm in args.mismatches
        for rate in args.rates
    ]
    if args.point_mass is not None:
        rows += [
            _row(
                constants,
                stationary,
                rate,
                point_mass_matrix(args.point_mass, angle, mode=geometry.mode),
                point_mass=(args.point_mass, angle),
                damping_ratio=args.damping_ratio,
            )
            for angle in args.angles
            for rate in args.rates
        ]
    document = {
        "preset": geometry.name,
        "gamma": constants.gamma,
        "kappa1": constants.kappa1,
        "kappa2": constants.kappa2,
        "kappa2_form": constants.kappa2_form.value,
        "stationary_frequency_rad_s": constants.stationary_frequency,
        "radial_support_n_m2": geometry.supports.radial,
        "rows": rows,
    }
    if args.json:
        emit_json(document)
    else:
        print(_as_text(document))
    return 0


def _row(
    constants: RingConstants,
    stationary: NaturalFrequencies,
    rate: float,
    mass_matrix: np.ndarray,
    *,
    mismatch: float | None = None,
    point_mass: tuple[float, float] | None = None,
    damping_ratio: float = 0.0,
) -> dict[str, Any]:
    system = modal_system(
        constants, rate=rate, mass_matrix=mass_matrix, damping_ratio=damping_ratio
    )
    omega1, omega2 = natural_frequencies(system)
    row = {
        "rate_rad_s": rate,
        "mismatch": mismatch,
        "omega1_rad_s": omega1,
        "omega2_rad_s": omega2,
        "frequency1_hz": omega1 / (2.0 * math.pi),
        "frequency2_hz": omega2 / (2.0 * math.pi),
        "omega1_change_percent": 100.0 * (omega1 / stationary.omega1 - 1.0),
        "omega2_change_percent": 100.0 * (omega2 / stationary.omega2 - 1.0),
    }
    if point_mass is not None:
        row["point_mass_fraction"], row["point_mass_angle_rad"] = point_mass
        row["damping_ratio"] = damping_ratio
        row["drive_resonance_rad_s"] = drive_resonance(system)
    return row


def _as_text(document: dict[str, Any]) -> str:
    lines = [
        f"Ring {document['preset']!r}: gamma = {document['gamma']:.6f}, "
        f"kappa1 = {document['kappa1']:.6e} 1/s^2, "
        f"kappa2 = {document['kappa2']:.6f} ({document['kappa2_form']})",
        f"Stationary natural frequency sqrt(kappa1) = "
        f"{document['stationary_frequency_rad_s']:.6e} rad/s "
        f"({document['stationary_frequency_rad_s'] / (2 * math.pi):.6g} Hz)",
    ]
    if document["radial_support_n_m2"]:
        lines.append(f"Radial support stiffness k_r = {document['radial_support_n_m2']:.6g} N/m^2")
    header = (
        f"{'rate rad/s':>11} {'mass':>22} {'omega1 rad/s':>13} {'omega2 rad/s':>13} "
        f"{'f1 Hz':>11} {'f2 Hz':>11} {'d1 %':>8} {'d2 %':>8}"
    )
    lines += ["", header]
    has_point_mass = False
    for row in document["rows"]:
        if row["mismatch"] is not None:
            mass = f"dm = {row['mismatch']:g}"
        else:
            has_point_mass = True
            mass = (
                f"{100 * row['point_mass_fraction']:g}% at "
                f"{math.degrees(row['point_mass_angle_rad']):g} deg"
            )
        line = (
            f"{row['rate_rad_s']:>11.5g} {mass:>22} {row['omega1_rad_s']:>13.6e} "
            f"{row['omega2_rad_s']:>13.6e} {row['frequency1_hz']:>11.6g} "
            f"{row['frequency2_hz']:>11.6g} {row['omega1_change_percent']:>8.3f} "
            f"{row['omega2_change_percent']:>8.3f}"
        )
        if "drive_resonance_rad_s" in row:
            line += f"   drive peak {row['drive_resonance_rad_s'] / (2 * math.pi):.6g} Hz"
        lines.append(line)
    lines.append("")
    lines.append("d1, d2: change of omega1, omega2 relative to the stationary uniform ring.")
    if has_point_mass:
        lines.append(
            "drive peak: resonance of the drive coordinate's response to the drive "
            "(damping ratio as given), what a sweep at the anti-nodal probe finds."
        )
    return "\n".join(lines)
