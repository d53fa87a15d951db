"""Thesis Table 4.1 recomputed: Largest Lyapunov exponents by Milstein and Euler at its points.

For each (zeta, mu0) of the table, the thesis's set-up (MEMS ring, ramp to 2 pi rad/s
over 5 ms, 150000 steps of 6e-8 s, q1(0) = 1e-5 m) is integrated with Milstein and Euler
on one Brownian path, and the largest Lyapunov exponent of the sense coordinate q2 is
computed by Rosenstein's method in 1/s (the thesis's values carry an extra factor of the
number of samples, N = 150000, see manuals/theory.md). Next to it: the growth rate of
the same path in the energy norm, and the exact almost-sure rate of the SDE from the
exponential scheme.
"""

import math
from dataclasses import dataclass

from labgyro.analysis import largest_lyapunov_exponent
from labgyro.errors import InputError
from labgyro.ring import RingConstants
from labgyro.stochastic.model import RingSDE
from labgyro.stochastic.simulate import simulate
from labgyro.stochastic.stability import lyapunov_exponent
from labgyro.stochastic.thresholds import THESIS_DURATION, THESIS_STEPS

#: B.3.4 analyses the first 44000 samples of q2 and fits the divergence from step 10 to 50
#: before its end; the divergence is followed here for this many steps (five mean periods).
THESIS_LLE_SAMPLES, THESIS_LLE_STEPS = 44_000, 2_800

#: (zeta, mu0, Milstein LLE, Euler LLE) as printed in Table 4.1 (rows realigned for 0.13).
THESIS_TABLE_4_1 = (
    (0.03, 65.0, -1.31e8, -1.35e8),
    (0.03, 83.0, -1.72e7, -2.28e7),
    (0.03, 87.0, 2.33e7, 2.20e7),
    (0.08, 129.0, -2.57e8, -2.77e8),
    (0.08, 147.0, -1.22e7, -3.39e7),
    (0.08, 152.0, 6.36e7, 5.67e7),
    (0.13, 168.0, -4.05e8, -4.43e8),
    (0.13, 188.0, -5.93e7, -9.80e7),
    (0.13, 194.0, 3.73e7, 4.11e7),
)


@dataclass(frozen=True)
class Table41Row:
    """One point of Table 4.1 for one scheme, rates in 1/s.

    Attributes:
        zeta, mu0: the point. scheme: ``milstein`` or ``euler``.
        lle: Rosenstein's largest Lyapunov exponent of q2 (labgyro), 1/s.
        growth_rate: slope of the path's log energy norm after the ramp, 1/s.
        thesis_printed: the value printed in the thesis.
        thesis_per_second: the printed value divided by N = 150000, 1/s.
        exact_rate: the almost-sure exponent of the SDE (exponential scheme, 16 paths), 1/s.
        note: why ``lle`` is NaN, if it is (the series gave Rosenstein's method no answer).
    """

    zeta: float
    mu0: float
    scheme: str
    lle: float
    growth_rate: float
    thesis_printed: float
    thesis_per_second: float
    exact_rate: float
    note: str = ""


def table_4_1_point(cell: tuple[RingConstants, int, int]) -> list[Table41Row]:
    """The two rows (Milstein, Euler) of entry ``index`` of Table 4.1 with Brownian ``seed``."""
    constants, index, seed = cell
    zeta, mu0, printed_milstein, printed_euler = THESIS_TABLE_4_1[index]
    sde = RingSDE(constants, "ito", zeta, mu0)
    exact = lyapunov_exponent(
        sde, duration=THESIS_DURATION, steps=THESIS_STEPS // 10, paths=16, seed=seed
    ).mean[0]
    rows = []
    for scheme, printed in (("milstein", printed_milstein), ("euler", printed_euler)):
        path = simulate(
            sde,
            scheme=scheme,
            duration=THESIS_DURATION,
            steps=THESIS_STEPS,
            seed=seed,
            keep="all",
        )
        q2 = path.states[0, 0, :THESIS_LLE_SAMPLES, 2]
        try:
            estimate = largest_lyapunov_exponent(
                q2, 1.0 / path.dt, steps=THESIS_LLE_STEPS, fit_range=(10, THESIS_LLE_STEPS - 50)
            )
            lle, note = estimate.exponent, ""
        except InputError as error:
            lle, note = math.nan, str(error)
        rows.append(
            Table41Row(
                zeta=zeta,
                mu0=mu0,
                scheme=scheme,
                lle=lle,
                note=note,
                growth_rate=float(path.growth_rate()[0, 0]),
                thesis_printed=printed,
                thesis_per_second=printed / THESIS_STEPS,
                exact_rate=float(exact),
            )
        )
    return rows


def table_4_1(
    constants: RingConstants,
    *,
    seed: int = 0,
    executor: str = "local",
    scheduler: str | None = None,
    progress=None,
) -> list[Table41Row]:
    """Every point of Table 4.1, the points computed in parallel."""
    from labgyro.stochastic.executors import map_cells

    cells = [(constants, index, seed) for index in range(len(THESIS_TABLE_4_1))]
    points = map_cells(
        table_4_1_point, cells, executor=executor, scheduler=scheduler, progress=progress
    )
    return [row for rows in points for row in rows]


__all__ = ["THESIS_TABLE_4_1", "Table41Row", "table_4_1", "table_4_1_point"]
