"""The simulated 33500's set-up, wire settings and ranges, in wire units (Hz, V, s, deg, %).

Sources, as in manuals/simulators.md: **[manual]** the 33500 Series Operating and Service
Guide (its pages as stored: manualshive, easymanua.ls, Keysight's 33500 web help) or
INSTRUMENTS.md; **[PyMeasure]** the ranges PyMeasure's ``Agilent33500`` validates;
**[SCPI]** IEEE 488.2 / SCPI 1999; **[guess]** this simulator's choice, nothing found.
"""

import math
from dataclasses import dataclass, field

from sim_backends import scpi

#: Choices of the character parameters, as (short, long) forms; the short one is replied.
FUNCTIONS = (
    ("SIN", "SINUSOID"),
    ("SQU", "SQUARE"),
    ("TRI", "TRIANGLE"),
    ("RAMP", "RAMP"),
    ("PULS", "PULSE"),
    ("PRBS", "PRBS"),
    ("NOIS", "NOISE"),
    ("ARB", "ARBITRARY"),
    ("DC", "DC"),
)
SPACINGS = (("LIN", "LINEAR"), ("LOG", "LOGARITHMIC"))
SOURCES = (("IMM", "IMMEDIATE"), ("EXT", "EXTERNAL"), ("TIM", "TIMER"), ("BUS", "BUS"))
UNITS = (("VPP", "VPP"), ("VRMS", "VRMS"), ("DBM", "DBM"))
SLOPES = (("POS", "POSITIVE"), ("NEG", "NEGATIVE"))
HOLDS = (("WIDT", "WIDTH"), ("DCYC", "DCYCLE"))
BURST_MODES = (("TRIG", "TRIGGERED"), ("GAT", "GATED"))
POLARITIES = (("NORM", "NORMAL"), ("INV", "INVERTED"))
ADVANCES = (("TRIG", "TRIGGER"), ("SRAT", "SRATE"))
FILTERS = (("NORM", "NORMAL"), ("STEP", "STEP"), ("OFF", "OFF"))
#: The built-in arbitrary waveforms, selectable by ``FUNC:ARB`` without a download [guess:
#: the 33500B's list as remembered].
BUILT_IN_ARBS = tuple(
    f"INT:\\BUILTIN\\{name}.ARB"
    for name in (
        "CARDIAC", "D_LORENTZ", "EXP_FALL", "EXP_RISE", "GAUSSIAN",
        "HAVERSINE", "LORENTZ", "NEGATIVE_RAMP", "SINC",
    )
)  # fmt: skip


@dataclass(frozen=True)
class Keysight33500Setup:
    """The set-up (what ``*SAV`` stores); the defaults are the power-on and ``*RST`` state.

    Attributes (all [manual] defaults unless marked):
        frequency: FREQ, Hz (1 kHz). amplitude_vpp: VOLT as shown, V pp into ``load``
            (100 mVpp). offset: VOLT:OFFS as shown, V (0). unit: VOLT:UNIT of VOLT's numbers.
        function: FUNC. load: OUTP:LOAD, ohm (50; math.inf: INF). output: OUTP (off).
        phase: PHAS, deg (0). square_duty: FUNC:SQU:DCYC, % (50). ramp_symmetry:
            FUNC:RAMP:SYMM, % (100).
        pulse_width: FUNC:PULS:WIDT, s (100 us). pulse_duty: FUNC:PULS:DCYC, % (10; the
            same parameter as the width, width = duty x period / 100). pulse_hold:
            FUNC:PULS:HOLD, which of the two a frequency change keeps (WIDT).
        pulse_lead, pulse_trail: FUNC:PULS:TRAN:LEAD, :TRA, s (10 ns [guess]).
        arb: FUNC:ARB, the selected arbitrary waveform [guess: EXP_RISE]. arb_rate:
            FUNC:ARB:SRAT, Sa/s (40 kSa/s [guess]). arb_advance: FUNC:ARB:ADV (SRAT).
            arb_filter: FUNC:ARB:FILT (NORM [guess]).
        burst: BURS:STAT (off). burst_mode: BURS:MODE (TRIG). burst_cycles: BURS:NCYC
            (1; math.inf: INF). burst_period: BURS:INT:PER, s (10 ms). burst_phase:
            BURS:PHAS, deg (0). gate_polarity: BURS:GATE:POL (NORM).
        am, fm, pm: AM:STAT, FM:STAT, PM:STAT, the modulations (off); stored, and the
            world cannot play one that is on.
        sweep: SWE:STAT (off). start, stop: FREQ:STAR, FREQ:STOP, Hz (100 Hz, 1 kHz
            [guess]). spacing: SWE:SPAC (LIN). sweep_time: SWE:TIME, s (1). hold_time,
            return_time: SWE:HTIM, SWE:RTIM, s (0).
        trigger_source: TRIG:SOUR (IMM). trigger_slope: TRIG:SLOP (POS). trigger_out:
            OUTP:TRIG (off). trigger_out_slope: OUTP:TRIG:SLOP (POS).
    """

    frequency: float = 1e3
    amplitude_vpp: float = 0.1
    offset: float = 0.0
    unit: str = "VPP"
    function: str = "SIN"
    load: float = 50.0
    output: bool = False
    phase: float = 0.0
    square_duty: float = 50.0
    ramp_symmetry: float = 100.0
    pulse_width: float = 100e-6
    pulse_duty: float = 10.0
    pulse_hold: str = "WIDT"
    pulse_lead: float = 10e-9
    pulse_trail: float = 10e-9
    arb: str = "INT:\\BUILTIN\\EXP_RISE.ARB"
    arb_rate: float = 40e3
    arb_advance: str = "SRAT"
    arb_filter: str = "NORM"
    burst: bool = False
    burst_mode: str = "TRIG"
    burst_cycles: float = 1.0
    burst_period: float = 0.01
    burst_phase: float = 0.0
    gate_polarity: str = "NORM"
    am: bool = False
    fm: bool = False
    pm: bool = False
    sweep: bool = False
    start: float = 100.0
    stop: float = 1e3
    spacing: str = "LIN"
    sweep_time: float = 1.0
    hold_time: float = 0.0
    return_time: float = 0.0
    trigger_source: str = "IMM"
    trigger_slope: str = "POS"
    trigger_out: bool = False
    trigger_out_slope: str = "POS"


@dataclass(frozen=True)
class Keysight33500Wire:
    """The 33511B's framing, identity and ranges as its simulator plays them.

    Attributes:
        terminator: ends a program message: LF [manual] (a CR before it is dropped).
        reply_terminator: ends a reply: LF [manual].
        identity: the ``*IDN?`` reply (maker, model, serial, firmware [serial, firmware
            guessed]).
        options: the ``*OPT?`` reply's options, comma-separated; none: ``0`` [SCPI].
        min_amplitude_vpp, max_amplitude_vpp: amplitude range into 50 ohm, V pp (1 mVpp
            [33500B data sheet] to 10 Vpp [manual]); the open-circuit voltage is twice.
        max_output: largest |offset| + amplitude / 2 into 50 ohm, V (5 V [manual]).
        min_frequency, max_frequency: sine frequency range, Hz: 1 uHz to 20 MHz
            [PyMeasure, QCoDeS: the 33511B].
        min_sweep_time, max_sweep_time: SWE:TIME range, s [guess: 1 ms to 250 000 s].
        max_hold_time: SWE:HTIM and SWE:RTIM range 0 to this, s [guess: 3600 s].
        min_pulse_width: FUNC:PULS:WIDT range from this to 1e6 s, and what a pulse's
            period must exceed its width by, s (16 ns [manual]).
        min_edge_time, max_edge_time: FUNC:PULS:TRAN range, s (8.4 ns [manual], 1 us
            [PyMeasure]).
        max_burst_cycles: BURS:NCYC range 1 to this, or INF (100 000 000 [manual]).
        min_burst_period, max_burst_period: BURS:INT:PER range, s (1 us to 8000 s [manual]).
        max_arb_rate: FUNC:ARB:SRAT range 1 uSa/s to this, Sa/s [guess: 160 MSa/s].
        min_arb_points, max_arb_points: points of a DATA:ARB download (8 to 65536
            [PyMeasure's docstring]).
        states: ``*SAV`` / ``*RCL`` locations (0-4 [manual, recalled]).
        queue_length: entries the error queue holds [guess: 20].
        suffixes: header suffixes taken (``""`` and ``"1"``: one channel [manual: the
            33511B]); another is -114.
        scpi_version: the ``SYST:VERS?`` reply [SCPI: the year of the standard].
        unmodelled: the error of a setting the world cannot play (a burst, a sweep with
            hold or return time, external or timer triggers): -241 "Hardware missing",
            what SCPI 1999 gives when an option is not installed [SCPI].
        reset: the set-up of power-on and ``*RST``.
    """

    terminator: bytes = b"\n"
    reply_terminator: bytes = b"\n"
    identity: str = "Keysight Technologies,33511B,MY00000000,sim"
    options: str = ""
    min_amplitude_vpp: float = 0.001
    max_amplitude_vpp: float = 10.0
    max_output: float = 5.0
    min_frequency: float = 1e-6
    max_frequency: float = 20e6
    min_sweep_time: float = 1e-3
    max_sweep_time: float = 250e3
    max_hold_time: float = 3600.0
    min_pulse_width: float = 16e-9
    min_edge_time: float = 8.4e-9
    max_edge_time: float = 1e-6
    max_burst_cycles: float = 1e8
    min_burst_period: float = 1e-6
    max_burst_period: float = 8000.0
    max_arb_rate: float = 160e6
    min_arb_points: int = 8
    max_arb_points: int = 65536
    states: range = range(5)
    queue_length: int = 20
    suffixes: tuple[str, ...] = ("", "1")
    scpi_version: str = "1999.0"
    unmodelled: tuple[int, str] = scpi.HARDWARE_MISSING
    reset: Keysight33500Setup = field(default_factory=Keysight33500Setup)


def numeric_ranges(wire: Keysight33500Wire, setup: Keysight33500Setup) -> dict[str, tuple]:
    """Each numeric field's (units, low, high) at ``setup``'s load, in shown units.

    Units are the suffixes it takes (with SI prefixes); the amplitude's are its own.
    """
    shown = 1.0 if setup.load == math.inf else setup.load / (setup.load + 50.0)
    limit = 2.0 * wire.max_output * shown
    frequencies = (("HZ",), wire.min_frequency, wire.max_frequency)
    times = (("S",), 0.0, wire.max_hold_time)
    edges = (("S",), wire.min_edge_time, wire.max_edge_time)
    angles = (("DEG",), -360.0, 360.0)
    band = wire.max_frequency - wire.min_frequency
    return {
        "frequency": frequencies,
        "start": frequencies,
        "stop": frequencies,
        "centre": frequencies,
        "span": (("HZ",), -band, band),
        "amplitude_vpp": (
            ("V", "VPP", "VRMS", "DBM"),
            2.0 * wire.min_amplitude_vpp * shown,
            2.0 * wire.max_amplitude_vpp * shown,
        ),
        "offset": (("V",), -limit, limit),
        "high": (("V",), -limit, limit),
        "low": (("V",), -limit, limit),
        "phase": angles,
        "burst_phase": angles,
        "square_duty": ((), 0.01, 99.99),
        "ramp_symmetry": ((), 0.0, 100.0),
        "pulse_period": (("S",), 1.0 / wire.max_frequency, 1.0 / wire.min_frequency),
        "pulse_width": (("S",), wire.min_pulse_width, 1e6),
        "pulse_duty": ((), 0.0, 100.0),
        "pulse_edge": edges,
        "pulse_lead": edges,
        "pulse_trail": edges,
        "burst_cycles": ((), 1.0, wire.max_burst_cycles),
        "burst_period": (("S",), wire.min_burst_period, wire.max_burst_period),
        "sweep_time": (("S",), wire.min_sweep_time, wire.max_sweep_time),
        "hold_time": times,
        "return_time": times,
        "arb_rate": ((), 1e-6, wire.max_arb_rate),
    }


#: The plain parameters: (header, set-up field, kind), kind None for a number (its range in
#: :func:`numeric_ranges`), ``bool`` for ON|OFF, else the (short, long) choices.
FIELDS: tuple[tuple[str, str, object], ...] = (
    ("[SOURce]:FREQuency[:CW]", "frequency", None),
    ("[SOURce]:FREQuency:STARt", "start", None),
    ("[SOURce]:FREQuency:STOP", "stop", None),
    ("[SOURce]:FUNCtion", "function", FUNCTIONS),
    ("[SOURce]:FUNCtion:SQUare:DCYCle", "square_duty", None),
    ("[SOURce]:FUNCtion:RAMP:SYMMetry", "ramp_symmetry", None),
    ("[SOURce]:FUNCtion:PULSe:WIDTh", "pulse_width", None),
    ("[SOURce]:FUNCtion:PULSe:DCYCle", "pulse_duty", None),
    ("[SOURce]:FUNCtion:PULSe:HOLD", "pulse_hold", HOLDS),
    ("[SOURce]:FUNCtion:PULSe:TRANsition:LEADing", "pulse_lead", None),
    ("[SOURce]:FUNCtion:PULSe:TRANsition:TRAiling", "pulse_trail", None),
    ("[SOURce]:FUNCtion:ARBitrary:SRATe", "arb_rate", None),
    ("[SOURce]:FUNCtion:ARBitrary:ADVance", "arb_advance", ADVANCES),
    ("[SOURce]:FUNCtion:ARBitrary:FILTer", "arb_filter", FILTERS),
    ("[SOURce]:VOLTage[:LEVel][:IMMediate]:OFFSet", "offset", None),
    ("[SOURce]:VOLTage:UNIT", "unit", UNITS),
    ("[SOURce]:PHASe[:ADJust]", "phase", None),
    ("[SOURce]:BURSt:STATe", "burst", bool),
    ("[SOURce]:BURSt:MODE", "burst_mode", BURST_MODES),
    ("[SOURce]:BURSt:NCYCles", "burst_cycles", None),
    ("[SOURce]:BURSt:INTernal:PERiod", "burst_period", None),
    ("[SOURce]:BURSt:PHASe", "burst_phase", None),
    ("[SOURce]:BURSt:GATE:POLarity", "gate_polarity", POLARITIES),
    ("[SOURce]:AM:STATe", "am", bool),
    ("[SOURce]:FM:STATe", "fm", bool),
    ("[SOURce]:PM:STATe", "pm", bool),
    ("[SOURce]:SWEep:STATe", "sweep", bool),
    ("[SOURce]:SWEep:SPACing", "spacing", SPACINGS),
    ("[SOURce]:SWEep:TIME", "sweep_time", None),
    ("[SOURce]:SWEep:HTIMe", "hold_time", None),
    ("[SOURce]:SWEep:RTIMe", "return_time", None),
    ("OUTPut[:STATe]", "output", bool),
    ("OUTPut:TRIGger[:STATe]", "trigger_out", bool),
    ("OUTPut:TRIGger:SLOPe", "trigger_out_slope", SLOPES),
    ("TRIGger[:SEQuence]:SOURce", "trigger_source", SOURCES),
    ("TRIGger[:SEQuence]:SLOPe", "trigger_slope", SLOPES),
)
