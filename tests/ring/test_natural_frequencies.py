"""Natural frequencies against exact solutions, the thesis's polynomial and its Tables 4.2-4.3."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from labgyro.ring import (
    mismatch_mass_matrix,
    modal_system,
    natural_frequencies,
    preset,
    ring_constants,
)

MEMS = ring_constants(preset("mems"))
MACRO = ring_constants(preset("macro"))


def frequencies(constants, rate=0.0, mismatch=0.0, **options):
    system = modal_system(
        constants, rate=rate, mass_matrix=mismatch_mass_matrix(mismatch), **options
    )
    return np.array(natural_frequencies(system))


def test_uniform_stationary_ring_has_one_double_frequency_sqrt_kappa1():
    omega1, omega2 = frequencies(MEMS)
    assert omega1 == omega2 == pytest.approx(math.sqrt(MEMS.kappa1), rel=1e-15)


@pytest.mark.parametrize("mismatch", [1e-4, 1e-2, 0.1, -0.5])
def test_stationary_mismatch_lowers_one_frequency_by_sqrt_one_plus_dm(mismatch):
    omega = frequencies(MEMS, mismatch=mismatch)
    expected = sorted([math.sqrt(MEMS.kappa1 / (1 + mismatch)), math.sqrt(MEMS.kappa1)])
    np.testing.assert_allclose(omega, expected, rtol=1e-14)


@pytest.mark.parametrize("constants", [MEMS, MACRO], ids=["mems", "macro"])
@pytest.mark.parametrize("rate", [1e-3, 0.1, 2 * math.pi])
def test_split_at_small_rate_is_two_gamma_omega(constants, rate):
    omega1, omega2 = frequencies(constants, rate=rate)
    small = rate / constants.stationary_frequency  # the split's relative correction is O(small^2)
    rounding = 8 * np.finfo(float).eps * omega2  # the split is a difference of two large numbers
    expected = 2 * constants.gamma * rate
    assert omega2 - omega1 == pytest.approx(expected, rel=10 * small**2, abs=rounding)
    assert constants.gamma == pytest.approx(2 * 2 / (2**2 + 1), abs=1e-4)  # Bryan's factor


def test_exact_gyroscopic_frequencies_of_the_uniform_ring():
    """M = I: w = sqrt(s + (gamma Omega)^2) -+ gamma Omega exactly."""
    for rate in [0.5, 5.0, 30.0]:
        s, g = MACRO.stiffness(rate), MACRO.gamma * rate
        expected = [math.sqrt(s + g * g) - g, math.sqrt(s + g * g) + g]
        np.testing.assert_allclose(frequencies(MACRO, rate=rate), expected, rtol=1e-13)


def test_polynomial_with_sense_mismatch_is_the_thesis_polynomial():
    """(1 + dm) L^4 + (p + (2 + dm) s) L^2 + s^2 with p = 4 Omega^2 gamma^2 (Section 2.4, B.2)."""
    for rate in [0.0, 2 * math.pi, 10 * math.pi]:
        for mismatch in [0.0, 1e-3, 0.1]:
            system = modal_system(MEMS, rate=rate, mass_matrix=mismatch_mass_matrix(mismatch))
            s, p = MEMS.stiffness(rate), 4 * rate**2 * MEMS.gamma**2
            thesis = [1 + mismatch, 0.0, p + (2 + mismatch) * s, 0.0, s**2]
            np.testing.assert_allclose(system.characteristic_polynomial(), thesis, rtol=1e-15)


def test_first_order_matrix_is_the_drift_matrix_of_eq_3_13_as_coded_in_b2():
    rate, zeta = 2 * math.pi, 0.05
    system = modal_system(MEMS, rate=rate, damping_ratio=zeta)
    w01, w02 = natural_frequencies(system)
    k1, k2, gamma = MEMS.kappa1, MEMS.kappa2, MEMS.gamma
    b2_code = [
        [0, 1, 0, 0],
        [-k1 - k2 * rate**2, -2 * zeta * w01, 0, 2 * gamma * rate],
        [0, 0, 0, 1],
        [0, -2 * gamma * rate, -k1 - k2 * rate**2, -2 * zeta * w02],
    ]
    np.testing.assert_allclose(system.first_order_matrix(), b2_code, rtol=1e-15)


@st.composite
def systems(draw):
    m11 = draw(st.floats(0.5, 2.0))
    m22 = draw(st.floats(0.5, 2.0))
    m12 = draw(st.floats(-0.4, 0.4))
    constants = draw(st.sampled_from([MEMS, MACRO]))
    scale = constants.stationary_frequency
    return modal_system(
        constants,
        rate=draw(st.floats(-0.2, 0.2)) * scale,
        rate_derivative=draw(st.floats(-0.05, 0.05)) * scale**2,
        damping_ratio=draw(st.floats(0.0, 0.2)),
        mass_matrix=np.array([[m11, m12], [m12, m22]]),
    )


@settings(max_examples=200, deadline=None)
@given(systems())
def test_eigenvalues_of_the_first_order_system_are_roots_of_the_polynomial(system):
    coefficients = system.characteristic_polynomial()
    for value in system.eigenvalues():
        terms = np.abs(coefficients * value ** np.arange(4, -1, -1))
        assert abs(np.polyval(coefficients, value)) <= 1e-9 * terms.sum()


@settings(max_examples=200, deadline=None)
@given(systems())
def test_natural_frequencies_pass_their_cross_check_on_any_system(system):
    omega1, omega2 = natural_frequencies(system)  # raises NumericalError on disagreement
    assert 0.0 <= omega1 <= omega2


# Thesis Table 4.2 (rate, rad/s) and Table 4.3 (dm, at 2 pi rad/s): printed omega01, omega02.
TABLE_4_2 = {
    0.0: (1.9864e5, 1.9865e5),
    2 * math.pi: (1.9864e5, 1.9865e5),
    10 * math.pi: (1.9862e5, 1.9867e5),
}
TABLE_4_3 = {
    0.0: (1.9864e5, 1.9865e5),
    1e-4: (1.9864e5, 1.9865e5),
    1e-3: (1.9855e5, 1.9865e5),
    1e-2: (1.9766e5, 1.9865e5),
    1e-1: (1.8940e5, 1.9865e5),
}
#: The thesis's "stationary ring" carries the 0.01 % mismatch of its Figure 2.3: Table 4.2's
#: stationary row prints two different frequencies, which dm = 0 cannot give.
BASELINE_MISMATCH = 1e-4


def test_every_entry_of_tables_4_2_and_4_3_with_one_scale_factor():
    """Only the absolute scale differs: with sqrt(kappa1) scaled to 198648.4 rad/s (any value in
    about [198647.3, 198649.5] works), all 16 printed 5-digit entries are reproduced."""
    scale = 198648.4 / MEMS.stationary_frequency
    for rate, printed in TABLE_4_2.items():
        computed = frequencies(MEMS, rate=rate, mismatch=BASELINE_MISMATCH) * scale
        assert [float(f"{w:.4e}") for w in computed] == list(printed), rate
    for mismatch, printed in TABLE_4_3.items():
        computed = frequencies(MEMS, rate=2 * math.pi, mismatch=mismatch) * scale
        assert [float(f"{w:.4e}") for w in computed] == list(printed), mismatch


def test_relative_changes_of_tables_4_2_and_4_3():
    stationary = frequencies(MEMS, mismatch=BASELINE_MISMATCH)[0]

    def change_percent(**where):
        return 100 * (1 - frequencies(MEMS, **where)[0] / stationary)

    # Table 4.3 at 2 pi rad/s: 0.49 % at dm = 1e-2, 4.65 % at dm = 0.1.
    assert round(change_percent(rate=2 * math.pi, mismatch=1e-2), 2) == 0.49
    assert round(change_percent(rate=2 * math.pi, mismatch=1e-1), 2) == 4.65
    # The printed 0.04 % at dm = 1e-3 is 0.045 %: the thesis's own rounded entries give it too.
    assert change_percent(rate=2 * math.pi, mismatch=1e-3) == pytest.approx(
        100 * (1 - 1.9855 / 1.9864), abs=2e-3
    )
    # Ratio of first to second frequency at dm = 0.1: 1.8940 / 1.9865 = 0.953.
    omega1, omega2 = frequencies(MEMS, rate=2 * math.pi, mismatch=0.1)
    assert f"{omega1 / omega2:.3g}" == f"{1.8940 / 1.9865:.3g}" == "0.953"
    # Table 4.2: each frequency moves by 0.01 % at 10 pi rad/s, and the split is 2 gamma Omega.
    omega1, omega2 = frequencies(MEMS, rate=10 * math.pi, mismatch=BASELINE_MISMATCH)
    assert round(100 * (1 - omega1 / stationary), 2) == 0.01
    uniform = frequencies(MEMS, rate=10 * math.pi)
    assert f"{uniform[1] - uniform[0]:.3g}" == f"{2 * MEMS.gamma * 10 * math.pi:.3g}" == "50.3"
