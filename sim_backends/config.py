"""Settings of the simulated rig, SI units throughout; every value the thesis does not fix is here.

Defaults follow the thesis where it gives a number (10.4 Hz, 1 kHz sampling, probes at
0 and 45 deg, magnets at 0 and 180 deg) and are otherwise plausible values marked
[unknown] in shared/reference/INSTRUMENTS.md: change them here, not in the model.
The byte simulators' wire settings (:class:`AerosmithWire`, :class:`DS345Wire`) are in
the instruments' units, as on the wire, and come from INSTRUMENTS.md, not from the drivers.
"""

import math
from dataclasses import dataclass, field

from labgyro.errors import InputError
from labgyro.ring import MACRO_MEASURED_FREQUENCY_HZ
from labgyro.validation import require_finite, require_non_negative, require_positive


@dataclass(frozen=True)
class RingSettings:
    """The macro ring, calibrated to ``frequency_hz`` at rest.

    Attributes:
        frequency_hz: stationary natural frequency the support is calibrated to, Hz.
        damping_ratio: zeta, >= 0.
        point_mass_fraction: point mass over the ring's mass, >= 0 (0.025 for 2.5 %).
        point_mass_angle: the point mass's angle from the drive anti-node, rad.
        point_mass_share: the share of the ring's mass that moves in the n = 2 mode, in
            (0, 1]: a point mass weighs ``fraction / share`` of the modal mass (1: the thin
            ring; manuals/theory.md section 3's axial modal-mass hypothesis is about 1/3).
        rate_derivative_terms: keep the Euler force Omega' gamma J q.
    """

    frequency_hz: float = MACRO_MEASURED_FREQUENCY_HZ
    damping_ratio: float = 0.005
    point_mass_fraction: float = 0.0
    point_mass_angle: float = 0.0
    point_mass_share: float = 1.0
    rate_derivative_terms: bool = True

    def __post_init__(self) -> None:
        require_positive("ring frequency", self.frequency_hz, "Hz")
        require_non_negative("damping ratio", self.damping_ratio)
        require_non_negative("point-mass fraction", self.point_mass_fraction)
        require_finite("point-mass angle", self.point_mass_angle, "rad")
        if not 0.0 < self.point_mass_share <= 1.0:
            raise InputError(f"point-mass share {self.point_mass_share!r} must be in (0, 1]")


@dataclass(frozen=True)
class ExcitationSettings:
    """Generator -> amplifier -> electromagnets, each magnet a radial force on the ring.

    Attributes:
        amplifier_gain: amplifier output over generator output, V/V (> 0).
        force_constant: force of one magnet per amplifier volt, N/V (linear model).
        magnet_angles: magnet positions, rad (the rig: one diameter, 0 and pi, in phase).
    """

    amplifier_gain: float = 10.0
    force_constant: float = 2e-5
    magnet_angles: tuple[float, ...] = (0.0, math.pi)

    def __post_init__(self) -> None:
        require_positive("amplifier gain", self.amplifier_gain, "V/V")
        require_finite("magnet force constant", self.force_constant, "N/V")
        if not self.magnet_angles:
            raise InputError("at least one magnet angle is needed")
        for angle in self.magnet_angles:
            require_finite("magnet angle", angle, "rad")


@dataclass(frozen=True)
class ProbeSettings:
    """One eddy-current probe: volts = sensitivity * (u_r over the spot) + offset + noise.

    Attributes:
        name: channel name, e.g. ``"antinode"``.
        angle: probe position from the drive anti-node, rad.
        sensitivity: V/m (Lion Precision ranges are of the order of 10 V/mm), not zero.
        offset: voltage at zero deflection, V.
        noise: RMS of white voltage noise per sample, V (>= 0).
        spot_half_angle: half-width of the sensed spot seen from the ring's centre, rad.
        nonlinearity: quadratic coefficient c of the probe's response to a deflection d,
            1/m: volts = sensitivity (d + c d^2) + offset (0: linear; eddy-current probes
            lose linearity at large deflections, as the rig's large vibrations showed).
    """

    name: str
    angle: float
    sensitivity: float = 1e4
    offset: float = 0.0
    noise: float = 1e-3
    spot_half_angle: float = 0.05
    nonlinearity: float = 0.0

    def __post_init__(self) -> None:
        require_finite(f"probe {self.name!r} angle", self.angle, "rad")
        sensitivity = require_finite(f"probe {self.name!r} sensitivity", self.sensitivity, "V/m")
        if sensitivity == 0.0:
            raise InputError(f"probe {self.name!r} sensitivity 0.0 V/m must not be zero")
        require_finite(f"probe {self.name!r} offset", self.offset, "V")
        require_non_negative(f"probe {self.name!r} noise", self.noise, "V")
        require_finite(f"probe {self.name!r} nonlinearity", self.nonlinearity, "1/m")
        spot = require_non_negative(f"probe {self.name!r} spot half-angle", self.spot_half_angle)
        if spot >= math.pi / 2:
            raise InputError(f"probe {self.name!r} spot half-angle {spot!r} rad must be < pi/2")


@dataclass(frozen=True)
class TableSettings:
    """The rate table's controller.

    Attributes:
        max_rate: largest allowed |rate|, rad/s (MXV; 500 deg/s by default).
        acceleration: acceleration of jogs, moves and stops, rad/s^2 (ACL).
        profile_velocity: cruise rate of position moves, rad/s (VEL).
        standstill_rate: |rate| below which the table counts as stopped, rad/s.
    """

    max_rate: float = math.radians(500.0)
    acceleration: float = 2.0 * math.pi
    profile_velocity: float = 1.0
    standstill_rate: float = 1e-9

    def __post_init__(self) -> None:
        require_positive("table maximum rate", self.max_rate, "rad/s")
        require_positive("table acceleration", self.acceleration, "rad/s^2")
        require_positive("table profile velocity", self.profile_velocity, "rad/s")
        require_non_negative("table standstill rate", self.standstill_rate, "rad/s")
        if self.profile_velocity > self.max_rate:
            raise InputError(
                f"table profile velocity {self.profile_velocity!r} rad/s exceeds the maximum "
                f"rate {self.max_rate!r} rad/s"
            )


@dataclass(frozen=True)
class GeneratorSettings:
    """The function generator's limits (the DS345's exact ranges are [unknown]).

    Attributes:
        min_amplitude: smallest amplitude, V peak-to-peak (the safe "off"; 0 allowed).
        max_amplitude: largest amplitude, V peak-to-peak.
        max_frequency: largest frequency, Hz (30.2 MHz, as :class:`DS345Wire`).
        max_offset: largest |DC offset|, V.
    """

    min_amplitude: float = 0.01
    max_amplitude: float = 10.0
    max_frequency: float = 30.2e6
    max_offset: float = 5.0

    def __post_init__(self) -> None:
        require_non_negative("generator minimum amplitude", self.min_amplitude, "Vpp")
        require_positive("generator maximum frequency", self.max_frequency, "Hz")
        require_non_negative("generator maximum offset", self.max_offset, "V")
        if self.max_amplitude < self.min_amplitude:
            raise InputError(
                f"generator maximum amplitude {self.max_amplitude!r} Vpp is below the minimum "
                f"{self.min_amplitude!r} Vpp"
            )


@dataclass(frozen=True)
class AerosmithWire:
    """The 1291BR controller's framing and quirks as its simulator plays them (INSTRUMENTS.md).

    Each is a field so that a simulator variant can differ from the driver's guess.

    Attributes:
        terminator: ends a command: CR [drivers] (an LF after it, as some drivers send, is
            dropped).
        reply_end: ends the reply, before the prompt [unknown: CR LF].
        prompt: follows every reply: ``>`` [drivers].
        error_reply: the reply to an unknown, malformed or refused command [unknown: ``?``,
            which one driver takes for an error].
        signed_arguments: a negative JOG or RMO argument is taken, times the DIR sense
            [unknown: one driver sends them; the thesis gives DIR and a magnitude].
        positive_direction: the DIR argument whose sense is the world's positive rate
            (DIR1 is clockwise [thesis]; which sense the world calls positive is [unknown]).
        motion_complete_reply: the MCO reply meaning "complete" [drivers disagree: 1 or 0].
        argument_separator: between mnemonic and number: ``either`` (``JOG360`` and
            ``JOG 360`` both taken), ``none`` (joined only, the thesis's form) or
            ``space`` (spaced only, the drivers' form) [unknown].
        ppo_wrap_degrees: PPO replies the position modulo this, deg, or unwrapped if None
            [unknown: 360].
        reply_decimals: decimals of the PPO and PVE replies, trailing zeros dropped
            [unknown: 4].
        interlock_reply: the reply to an energising command (SRV1, JOG, RMO, MOV, HOM)
            while the interlock input is open, the emergency brake knob engaged (the
            thesis's safety rule); the command is not acted on [unknown: by default the
            error reply, a plain refusal].
        interlock_open: the interlock input is open from the start (the simulator's
            :meth:`~sim_backends.aerosmith_sim.AerosmithSimulator.open_interlock` and
            ``close_interlock`` change it out of band).
        status_word: the controller has STA [drivers]; False: STA gets ``error_reply``.
        fault_bits: (bit, description) of the faults it can report in the STA word, bits
            2-31 (0 and 1 are servo on and moving) [unknown: bit 3 an amplifier fault].
        active_faults: descriptions of ``fault_bits`` present from the start (the
            simulator's ``raise_fault`` and ``clear_fault`` change them out of band).
    """

    terminator: bytes = b"\r"
    reply_end: bytes = b"\r\n"
    prompt: bytes = b">"
    error_reply: bytes = b"?"
    signed_arguments: bool = False
    positive_direction: int = 1
    motion_complete_reply: int = 1
    argument_separator: str = "either"
    ppo_wrap_degrees: float | None = 360.0
    reply_decimals: int = 4
    interlock_reply: bytes = b"?"
    interlock_open: bool = False
    status_word: bool = True
    fault_bits: tuple[tuple[int, str], ...] = ((3, "amplifier fault"),)
    active_faults: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for label, value in (
            ("positive_direction", self.positive_direction),
            ("motion_complete_reply", self.motion_complete_reply),
        ):
            if value not in (0, 1):
                raise InputError(f"1291BR {label} {value!r} must be 0 or 1")
        if self.argument_separator not in ("either", "none", "space"):
            raise InputError(
                f"1291BR argument_separator {self.argument_separator!r} must be either, none "
                "or space"
            )
        bits = [bit for bit, _ in self.fault_bits]
        if any(not 2 <= bit <= 31 for bit in bits) or len(set(bits)) != len(bits):
            raise InputError(
                f"1291BR fault_bits {list(self.fault_bits)!r}: bits must be distinct and in "
                "2-31 (0 and 1 are servo on and moving)"
            )
        for fault in self.active_faults:
            self.fault_bit(fault)

    def fault_bit(self, fault: str) -> int:
        """The STA bit of the fault described ``fault``; InputError if it has none."""
        for bit, description in self.fault_bits:
            if description == fault:
                return bit
        named = ", ".join(repr(description) for _, description in self.fault_bits) or "none"
        raise InputError(f"1291BR fault {fault!r} is not one of its fault_bits ({named})")


@dataclass(frozen=True)
class DS345Setup:
    """A DS345 set-up in wire units, as ``*SAV`` stores it; the defaults are what ``*RST`` gives.

    The factory defaults are [unknown] (INSTRUMENTS.md: a 1 kHz sine is usual for SRS
    generators); the others are this simulator's choice, [unknown] too. ``*RST`` is not a
    safe state here (1 Vpp), and the sweep waveform is the ramp, so a client that relies
    on the state left instead of sending MDWF gets a repeating sweep, not a single one.

    Attributes:
        frequency: FREQ, Hz. amplitude_vpp: AMPL, V peak-to-peak.
        amplitude_unit: the unit of a plain ``AMPL?`` reply: ``VP``, ``VR`` or ``DB``.
        offset: OFFS, V. phase: PHSE, deg. function: FUNC, 0-5. inverted: INVT, 0 or 1.
        modulation: MENA, 0 or 1. modulation_type: MTYP, 0-5.
        modulation_waveform: MDWF, 0-6. sweep_start, sweep_stop: STFR, SPFR, Hz.
        sweep_rate: RATE, Hz. trigger_source: TSRC, 0-4. trigger_rate: TRAT, Hz.
        am_depth: DPTH, %. fm_span: FDEV, Hz. pm_span: PDEV, deg. burst_count: BCNT,
            cycles (the settings of MTYP 2-5, which the world does not play).
    """

    frequency: float = 1e3
    amplitude_vpp: float = 1.0
    amplitude_unit: str = "VP"
    offset: float = 0.0
    phase: float = 0.0
    function: int = 0
    inverted: int = 0
    modulation: int = 0
    modulation_type: int = 0
    modulation_waveform: int = 1
    sweep_start: float = 1.0
    sweep_stop: float = 100.0
    sweep_rate: float = 1.0
    trigger_source: int = 0
    trigger_rate: float = 1.0
    am_depth: float = 100.0
    fm_span: float = 100.0
    pm_span: float = 90.0
    burst_count: int = 1


@dataclass(frozen=True)
class DS345Wire:
    """The DS345's framing, identity and ranges as its simulator plays them (INSTRUMENTS.md).

    Each is a field so that a simulator variant can differ from the driver's guess.

    Attributes:
        terminators: a command ends at any of these: LF or CR on RS-232 [the sibling
            DS360's manual] (so a CR LF ends it and an empty one); GPIB's EOI has no byte
            on a serial or TCP link, so a GPIB-style link's adapter must end with LF.
        reply_terminator: ends each query's reply: CR on RS-232, LF on GPIB [the DS360's
            manual].
        separator: between commands on one line: ``;`` [the DS360's manual].
        identity: the ``*IDN?`` reply (maker, model, serial, version [drivers]; the serial
            and version are [unknown]).
        reply_decimals: decimals of the numbers in replies [unknown: 6, the 1 uHz step].
        min_frequency, max_frequency: FREQ, STFR, SPFR range, Hz: 1 uHz to 30.2 MHz, the
            DS345's sine range (INSTRUMENTS.md: "about 30 MHz" [drivers]); the driver's
            limit is the same.
        min_amplitude_vpp, max_amplitude_vpp: AMPL range, V peak-to-peak [unknown: 10 mVpp
            to 10 Vpp; so ``AMPL 0VP`` is refused, which two drivers send as "off"].
        max_output: largest |OFFS| + amplitude / 2, V [unknown: 5 V].
        zero_amplitude_allowed: ``AMPL 0VP`` is taken besides the range [unknown].
        max_phase: PHSE range 0 to this, deg [unknown: 7199.999].
        min_rate, max_rate: RATE and TRAT range, Hz: 1 mHz to 10 kHz [drivers; for TRAT
            unknown].
        min_am_depth: DPTH range from this to 100 % [recalled from the manual,
            unconfirmed: -100, a negative depth being double sideband suppressed carrier].
        max_fm_span: FDEV range 0 to this, Hz [unknown: the frequency range, 30.2 MHz].
        max_pm_span: PDEV range 0 to this, deg [unknown: 7199.999, as PHSE].
        max_burst_count: BCNT range 1 to this [recalled from the manual: 30000].
        event_enable: ``*ESE``'s value at power-on [unknown: 255, every event in the
            status byte's bit 5; IEEE 488.2 would clear it when ``*PSC`` is 1].
        reset: the set-up ``*RST`` restores.
    """

    terminators: tuple[bytes, ...] = (b"\n", b"\r")
    reply_terminator: bytes = b"\r"
    separator: str = ";"
    identity: str = "StanfordResearchSystems,DS345,00000,sim"
    reply_decimals: int = 6
    min_frequency: float = 1e-6
    max_frequency: float = 30.2e6
    min_amplitude_vpp: float = 0.01
    max_amplitude_vpp: float = 10.0
    max_output: float = 5.0
    zero_amplitude_allowed: bool = False
    max_phase: float = 7199.999
    min_rate: float = 1e-3
    max_rate: float = 10e3
    min_am_depth: float = -100.0
    max_fm_span: float = 30.2e6
    max_pm_span: float = 7199.999
    max_burst_count: int = 30000
    event_enable: int = 255
    reset: DS345Setup = field(default_factory=DS345Setup)


@dataclass(frozen=True)
class ShakerSettings:
    """The shaker and the beam that couples it to the table axis.

    The beam is a second-order low-pass from shaker drive (V) to rate fluctuation (rad/s):
    H(s) = gain wb^2 / (s^2 + 2 zb wb s + wb^2), wb = 2 pi ``beam_frequency_hz``.

    Attributes:
        coupling_gain: static rate fluctuation per drive volt, rad/s per V.
        beam_frequency_hz: corner frequency of the beam, Hz.
        beam_damping_ratio: zb, > 0.
        max_level: largest drive level (RMS for noise, peak for sine), V.
    """

    coupling_gain: float = 0.05
    beam_frequency_hz: float = 5.0
    beam_damping_ratio: float = 0.7
    max_level: float = 10.0

    def __post_init__(self) -> None:
        require_finite("shaker coupling gain", self.coupling_gain, "rad/s/V")
        require_positive("beam frequency", self.beam_frequency_hz, "Hz")
        require_positive("beam damping ratio", self.beam_damping_ratio)
        require_positive("shaker maximum level", self.max_level, "V")


def _default_probes() -> tuple[ProbeSettings, ...]:
    return (ProbeSettings("antinode", 0.0), ProbeSettings("node", math.pi / 4))


@dataclass(frozen=True)
class RigSettings:
    """Everything the simulated rig needs.

    Attributes:
        ring, excitation, table, generator, shaker: the parts' settings.
        probes: the probes, in channel order (names unique).
        sample_rate: DAQ sample rate, Hz.
        substeps: ring integration steps per sample (step = 1 / (sample_rate substeps)).
        seed: seed of every random stream (shaker noise, probe noise).
    """

    ring: RingSettings = field(default_factory=RingSettings)
    excitation: ExcitationSettings = field(default_factory=ExcitationSettings)
    probes: tuple[ProbeSettings, ...] = field(default_factory=_default_probes)
    table: TableSettings = field(default_factory=TableSettings)
    generator: GeneratorSettings = field(default_factory=GeneratorSettings)
    shaker: ShakerSettings = field(default_factory=ShakerSettings)
    sample_rate: float = 1000.0
    substeps: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        require_positive("sample rate", self.sample_rate, "Hz")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise InputError(f"substeps {self.substeps!r} must be an integer >= 1")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise InputError(f"seed {self.seed!r} must be an integer >= 0")
        names = [probe.name for probe in self.probes]
        if not names or len(set(names)) != len(names):
            raise InputError(f"probe names {names} must be at least one and unique")

    @property
    def step(self) -> float:
        """Ring integration step, s."""
        return 1.0 / (self.sample_rate * self.substeps)
