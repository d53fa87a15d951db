"""``labgyro simulate``: a time response of the ring SDE, as the thesis's Figures 4.1-4.5.

Each scheme integrates the same Brownian path (same seed); the sense coordinate q2 is
plotted against time, with the energy-norm envelope on a log scale below, and
everything is written to an HDF5 file.
"""

import argparse
import math
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from labgyro.commands import emit_json, quantity
from labgyro.commands.progress import ProgressBar
from labgyro.ring import PRESETS, mismatch_mass_matrix, preset, ring_constants
from labgyro.stochastic import Interpretation, RingSDE, Scheme, SimulationResult, ThesisRamp
from labgyro.stochastic import simulate as integrate
from labgyro.storage.naming import new_file
from labgyro.storage.simulations import write_simulation

SCHEMES = [scheme.value for scheme in Scheme]
EXIT_INTERRUPTED = 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    parser = subparsers.add_parser(
        "simulate",
        help="time response of the ring SDE with the thesis's schemes and an accurate one",
        description=(
            "Integrate the ring SDE (thesis eq. 3.13) from q1 = 1e-5 m with each scheme on the "
            "same Brownian path; write an HDF5 file and a PNG of q2 against time. Defaults "
            "are those of Appendix B.2."
        ),
    )
    parser.add_argument("--preset", default="mems", choices=sorted(PRESETS), help="ring preset")
    parser.add_argument("--zeta", type=float, default=0.14, help="damping ratio (default 0.14)")
    parser.add_argument(
        "--mu0", type=float, default=199.0, help="raw noise intensity mu0 (default 199)"
    )
    parser.add_argument(
        "--scheme", default="all", choices=[*SCHEMES, "all"], help="integrator (default all)"
    )
    parser.add_argument(
        "--interpretation",
        default=Interpretation.ITO.value,
        choices=[item.value for item in Interpretation],
        help="noise interpretation (default ito, as the thesis)",
    )
    parser.add_argument(
        "--rate",
        type=quantity("angular_rate"),
        default=2 * math.pi,
        help="final table rate of the 5 ms ramp (default 2pi rad/s)",
    )
    parser.add_argument(
        "--mismatch",
        type=quantity("dimensionless"),
        default=0.0,
        help="mass mismatch dm on the sensing coordinate (default 0, as B.2)",
    )
    parser.add_argument(
        "--duration", type=quantity("time"), default=0.009, help="simulated time (default 9ms)"
    )
    parser.add_argument("--steps", type=int, default=150_000, help="time steps (default 150000)")
    parser.add_argument("--paths", type=int, default=1, help="sample paths (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Brownian path")
    parser.add_argument(
        "--out", type=Path, default=Path("simulations"), help="folder for the HDF5 and PNG files"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Simulate, save, plot and report."""
    constants = ring_constants(preset(args.preset))
    sde = RingSDE(
        constants,
        args.interpretation,
        args.zeta,
        args.mu0,
        profile=ThesisRamp(args.rate),
        mass_matrix=mismatch_mass_matrix(args.mismatch),
    )
    schemes = SCHEMES if args.scheme == "all" else [args.scheme]
    results: list[SimulationResult] = []
    with _interruptible() as interrupted:
        for scheme in schemes:
            bar = ProgressBar(f"{scheme:>11}")
            results.append(
                integrate(
                    sde,
                    scheme=scheme,
                    duration=args.duration,
                    steps=args.steps,
                    paths=args.paths,
                    seed=args.seed,
                    records=4000,
                    progress=bar.update,
                    abort=lambda: interrupted[0],
                )
            )
            if interrupted[0]:
                break
    parameters = {
        "preset": args.preset,
        "zeta": args.zeta,
        "mu0": args.mu0,
        "rate_rad_s": args.rate,
        "mismatch": args.mismatch,
        "duration_s": args.duration,
        "steps": args.steps,
        "paths": args.paths,
        "seed": args.seed,
        "interpretation": args.interpretation,
        "schemes": schemes,
    }
    data_file = write_simulation(new_file(args.out, "simulate"), results, parameters)
    plot_file = _plot(data_file.with_suffix(".png"), results, args)
    document = _document(results, constants.stationary_frequency, args.zeta, data_file, plot_file)
    if args.json:
        emit_json(document)
    else:
        print(_as_text(document))
    if interrupted[0]:
        done = results[-1].completed_steps
        raise KeyboardInterrupt(f"after {done} of {args.steps} steps; kept in {data_file}")
    return 0


def _document(results, w0, zeta, data_file, plot_file) -> dict[str, Any]:
    rows = []
    for result in results:
        diverged = result.diverged_at[0]
        rows.append(
            {
                "scheme": result.scheme.value,
                "interpretation": result.interpretation.value,
                "dt_s": result.dt,
                "growth_rate_1_s": float(np.nanmean(result.growth_rate()[0])),
                "final_amplitude_m": float(np.nanmean(result.final_amplitude()[0])),
                "diverged_at_s": float(np.nanmin(diverged))
                if np.any(np.isfinite(diverged))
                else None,
                "completed_steps": result.completed_steps,
            }
        )
    return {
        "results": rows,
        "noiseless_exact_growth_rate_1_s": -zeta * w0,
        "file": str(data_file),
        "plot": str(plot_file),
    }


def _as_text(document: dict[str, Any]) -> str:
    lines = [f"{'scheme':>12} {'dt s':>10} {'growth 1/s':>12} {'final amplitude m':>18}  diverged"]
    for row in document["results"]:
        diverged = "-" if row["diverged_at_s"] is None else f"at {row['diverged_at_s']:.4g} s"
        lines.append(
            f"{row['scheme']:>12} {row['dt_s']:>10.3g} {row['growth_rate_1_s']:>12.6g} "
            f"{row['final_amplitude_m']:>18.6g}  {diverged}"
        )
    lines += [
        "",
        f"interpretation: {document['results'][0]['interpretation']}; growth rate: slope of the "
        "log energy norm after the ramp",
        f"without noise the exact decay is {document['noiseless_exact_growth_rate_1_s']:.6g} 1/s",
        f"data: {document['file']}",
        f"plot: {document['plot']}",
    ]
    return "\n".join(lines)


def _plot(path: Path, results: list[SimulationResult], args: argparse.Namespace) -> Path:
    from labgyro.gui.figures import SCHEME_COLOURS, Curve, Panel, save_figure

    title = (
        f"zeta = {args.zeta:g}, mu0 = {args.mu0:g}, {args.interpretation}, "
        f"dt = {results[0].dt:.3g} s, seed {args.seed}"
    )
    response = [
        Curve(r.times, r.states[0, 0, :, 2], r.scheme.value, SCHEME_COLOURS[r.scheme.value])
        for r in results
    ]
    envelope = [
        Curve(
            r.times,
            r.energy_norm[0, 0] / r.stationary_frequency,
            r.scheme.value,
            SCHEME_COLOURS[r.scheme.value],
        )
        for r in results
    ]
    return save_figure(
        path,
        [
            Panel(response, f"Sense coordinate q2 ({title})", "time", "s", "q2", "m"),
            Panel(
                envelope,
                "Amplitude in the energy norm, sqrt(|q|^2 + |q'|^2 / w0^2)",
                "time",
                "s",
                "amplitude",
                "m",
                log_y=True,
            ),
        ],
    )


@contextmanager
def _interruptible() -> Iterator[list[bool]]:
    """Turn Ctrl-C into a flag the integrator polls, so the data so far is saved."""
    flag = [False]

    def handler(signum, frame) -> None:
        flag[0] = True

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main thread: no signal handling
        yield flag
        return
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)
