"""Bad input, fuzzed (issue 11, item 2): every case a clear error or a correct result.

Protocol parameters, rig configuration files, CLI arguments, instrument replies and
replayed files are generated at random (hypothesis). Each case must end in the error
the layer promises (InputError naming the parameter or file, ProtocolError with the raw
bytes, RunFileError naming the file, exit status 2 and one line on stderr) or in a
correct result; never another exception, never a traceback, never a partial write.

The counts of the table in ``manuals/reliability.md`` come from this module::

    LABGYRO_FUZZ_REPORT=fuzz-counts.json QT_QPA_PLATFORM=offscreen \\
        .venv/bin/python -m pytest tests/reliability/test_bad_input.py -s

(they are printed at the end of the module and written to the file named, as JSON).
"""

import collections
import contextlib
import json
import math
import os
import random
import shutil
import tomllib
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivers import aerosmith_1291br as aerosmith
from drivers import replies, srs_ds345
from drivers.interfaces import Block, Channel, ProtocolError
from labgyro import cli
from labgyro.errors import InputError
from labgyro.rig_config import RATINGS, RIG_FOLDER, RigConfig, load_rig_config, parse_rig_config
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import SCHEMA_VERSION, RunFileError, RunMetadata
from labgyro.storage.writer import RunWriter
from labgyro.units import UNITS
from protocols.base import Plan, PlanError, dry_run
from protocols.registry import PROTOCOLS

#: (kind, "tried" | "clear error" | "accepted") -> count, reported at the end of the module.
COUNTS: collections.Counter = collections.Counter()

#: LABGYRO_FUZZ_SCALE=10 tries ten times as many cases of each kind (not in the default run).
SCALE = float(os.environ.get("LABGYRO_FUZZ_SCALE", "1"))


def _examples(count: int) -> int:
    return max(1, round(count * SCALE))


FUZZ = settings(
    max_examples=_examples(100),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@pytest.fixture(scope="module", autouse=True)
def _report_counts():
    yield
    table = {}
    for (kind, what), count in sorted(COUNTS.items()):
        table.setdefault(kind, {})[what] = count
    print("\nbad inputs tried, by kind:", json.dumps(table, indent=1))
    if os.environ.get("LABGYRO_FUZZ_REPORT"):
        Path(os.environ["LABGYRO_FUZZ_REPORT"]).write_text(json.dumps(table, indent=1))


def _count(kind: str, outcome: str) -> None:
    COUNTS[kind, "tried"] += 1
    COUNTS[kind, outcome] += 1


# -- text strategies -----------------------------------------------------------------------

ALL_UNITS = sorted({unit for units in UNITS.values() for unit in units})
ODD_UNITS = ["deg/s/s", "furlong", "Hz Hz", "µs", "DEG", "hz", "V/", "%%", "rad /s", "°"]
ODD_NUMBERS = [
    *[
        "nan",
        "NaN",
        "inf",
        "-inf",
        "1e999",
        "-1e999",
        "1e-999",
        "0x10",
        "1_000",
        "١٢",
        "½",
        "pi",
        "2pi",
        "-pi",
        "2*pi",
        "1,5",
    ],
    *["1.2.3", "--1", "+", ".", "e3"],
    "0.5 pi",
    "9" * 400,
]

numbers = st.one_of(
    st.integers(-(10**30), 10**30).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(-2000.0, 2000.0).map(lambda value: f"{value:g}"),
    st.sampled_from(ODD_NUMBERS),
)
quantities = st.builds(
    lambda number, space, unit: f"{number}{space}{unit}",
    numbers,
    st.sampled_from(["", " ", "  "]),
    st.sampled_from(["", *ALL_UNITS, *ODD_UNITS]),
)
junk = st.one_of(st.text(max_size=30), st.binary(max_size=20).map(lambda b: b.decode("latin-1")))
lists = st.lists(st.one_of(quantities, junk), max_size=6).map(",".join)
PLAIN_WORDS = [
    "",
    " ",
    ",",
    ",,",
    " , ",
    "true",
    "yes",
    "no",
    "0",
    "1",
    "TRUE",
    "antinode",
    "node",
    "excitation",
    "ito",
    "exact-ms",
    "dual",
    "single",
]
parameter_texts = st.one_of(quantities, junk, lists, st.sampled_from(PLAIN_WORDS))

SIMULATED = load_rig_config(RIG_FOLDER / "simulated.toml")
PARAMETERS = [
    (protocol, parameter) for protocol in PROTOCOLS.values() for parameter in protocol.parameters
]


# -- protocol parameters -------------------------------------------------------------------


def _check_accepted(parameter, value) -> None:
    values = value if parameter.is_list else (value,)
    for item in values:
        if parameter.kind == "choice":
            assert item in parameter.choices
        elif parameter.kind == "text":
            assert isinstance(item, str)
        elif parameter.kind == "boolean":
            assert isinstance(item, bool)
        else:
            assert isinstance(item, int | float) and not isinstance(item, bool)
            assert math.isfinite(item)
            if parameter.kind == "integer":
                assert isinstance(item, int)
            if parameter.minimum is not None:
                assert item >= parameter.minimum, (parameter.name, item)
            if parameter.maximum is not None:
                assert item <= parameter.maximum, (parameter.name, item)


@pytest.mark.parametrize("protocol", list(PROTOCOLS.values()), ids=list(PROTOCOLS))
@FUZZ
@given(data=st.data())
def test_fuzzed_protocol_parameters_are_a_plan_or_an_input_error(protocol, data):
    parameter = data.draw(st.sampled_from(protocol.parameters), label="parameter")
    texts = st.one_of(parameter_texts, _near_the_range(parameter))
    _dry_run_checked(protocol, parameter, data.draw(texts, label="text"))


def _near_the_range(parameter) -> st.SearchStrategy[str]:
    """Values at, just inside and just beyond the parameter's range, in its display unit."""
    if parameter.minimum is None or parameter.maximum is None:
        return st.sampled_from(PLAIN_WORDS)
    low, high = parameter.minimum, parameter.maximum
    span = high - low
    edges = [low, high, low - 1e-6 * span, high + 1e-6 * span, low + 1e-6 * span, -high]
    value = st.one_of(st.sampled_from(edges), st.floats(low - span, high + span))
    if parameter.kind == "integer":
        return value.map(lambda v: str(round(v)))
    scale, unit = parameter.scale, parameter.unit
    one = value.map(lambda v: f"{v / scale!r}{unit}")
    return st.lists(one, min_size=1, max_size=3).map(",".join) if parameter.is_list else one


def _dry_run_checked(protocol, parameter, given) -> None:
    """The value is refused naming the parameter, the plan is refused, or the value is good."""
    try:
        protocol.resolve({parameter.name: given})
    except InputError as error:
        assert not isinstance(error, PlanError)
        assert f"parameter {parameter.name}" in str(error), str(error)
        _count("protocol parameters", "clear error")
        return
    try:
        plan = dry_run(protocol, SIMULATED, {parameter.name: given}, rehearse=False)
    except InputError as refused:  # a good value, a refused plan (a step, or two values)
        if isinstance(refused, PlanError):
            assert str(refused).startswith(f"dry run of {protocol.name} refused the plan")
        _count("protocol parameters", "clear error")
        return
    assert isinstance(plan, Plan)
    _check_accepted(parameter, plan.values[parameter.name])
    _count("protocol parameters", "accepted")


CLASSIC_BAD = ["", " ", ",", "nan", "-inf", "1e999", "9" * 400, "-" + "9" * 400, "9" * 5000,
               "1e-999", "½", "pi rad", "1,,2", "0x10", "\x00", "1 2", "true"]  # fmt: skip
CLASSIC_BAD_VALUES = [None, math.nan, math.inf, 10**400, -(10**400), True, "", (), [math.nan]]


def test_every_parameter_of_every_protocol_refuses_the_classic_bad_values():
    for protocol, parameter in PARAMETERS:
        for bad in CLASSIC_BAD + CLASSIC_BAD_VALUES:
            _dry_run_checked(protocol, parameter, bad)


@FUZZ
@given(data=st.data())
def test_fuzzed_parameter_values_of_any_type_are_checked(data):
    """Values that are not text (the GUI's forms, JSON): the same range checks."""
    protocol, parameter = data.draw(st.sampled_from(PARAMETERS), label="parameter")
    value = data.draw(
        st.one_of(
            st.none(),
            st.booleans(),
            st.integers(),
            st.floats(),
            st.text(max_size=10),
            st.lists(st.one_of(st.integers(), st.floats(), st.text(max_size=5)), max_size=4),
            st.tuples(st.floats(-10, 10)),
            st.dictionaries(st.text(max_size=3), st.integers()),
        ),
        label="value",
    )
    _dry_run_checked(protocol, parameter, value)


# -- rig configuration files ---------------------------------------------------------------

EXAMPLES = {
    path.name: path for path in (RIG_FOLDER / "simulated.toml", RIG_FOLDER / "thesis-hardware.toml")
}


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(item) for item in value) + "]"
    if isinstance(value, dict):
        items = (f"{json.dumps(key)} = {_toml_value(item)}" for key, item in value.items())
        return "{" + ", ".join(items) + "}"
    raise TypeError(value)


def _is_tables(value) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def dump_toml(document: dict) -> str:
    """``document`` as TOML text (enough for the rig configurations and their mutants)."""
    lines: list[str] = []

    def table(prefix: str, section: dict) -> None:
        for key, value in section.items():
            if not isinstance(value, dict) and not _is_tables(value):
                lines.append(f"{json.dumps(key)} = {_toml_value(value)}")
        for key, value in section.items():
            name = f"{prefix}{json.dumps(key)}"
            if isinstance(value, dict):
                lines.append(f"[{name}]")
                table(f"{name}.", value)
            elif _is_tables(value):
                for item in value:
                    lines.append(f"[[{name}]]")
                    table(f"{name}.", item)

    table("", document)
    return "\n".join(lines) + "\n"


def _paths(node, prefix=()):
    """Every (container path, key) of the document, tables and arrays of tables entered."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for key, value in items:
        yield prefix, key
        if isinstance(value, dict) or _is_tables(value):
            yield from _paths(value, (*prefix, key))


def _at(document, path):
    for key in path:
        document = document[key]
    return document


wrong_values = st.one_of(
    st.integers(-(10**6), 10**6),
    st.integers(),
    st.floats(),
    st.booleans(),
    st.text(max_size=12),
    quantities,
    st.lists(st.integers(0, 9), max_size=3),
    st.just([]),
    st.just({}),
    st.dictionaries(st.sampled_from(["name", "x", "gain"]), st.integers(0, 9), max_size=2),
    st.sampled_from([10**400, -(10**309), 2**63, 1e308, -0.0, 5e-324]),
)
new_keys = st.one_of(
    st.text(min_size=1, max_size=12),
    st.sampled_from(["Name", "max_rates", "rate ", "backends", "channel"]),
)


def test_the_toml_writer_round_trips_the_examples():
    for path in EXAMPLES.values():
        document = tomllib.loads(path.read_text())
        assert tomllib.loads(dump_toml(document)) == document


def _check_config(config: RigConfig) -> None:
    limits = config.limits
    for key, (rating, _, _) in RATINGS.items():
        value = getattr(limits, key)
        assert 0.0 < value <= rating * (1 + 1e-12), (key, value)
    assert limits.max_run_time > 0.0
    assert config.daq.rate > 0.0 and config.daq.samples_per_block > 0
    assert "excitation" in [channel.name for channel in config.daq.channels]


@pytest.mark.parametrize("example", list(EXAMPLES))
@FUZZ
@given(data=st.data())
def test_mutated_rig_configurations_are_a_config_or_an_error_naming_the_file(example, data):
    document = tomllib.loads(EXAMPLES[example].read_text())
    for _ in range(data.draw(st.integers(1, 4), label="mutations")):
        places = list(_paths(document))
        if not places:
            break
        path, key = data.draw(st.sampled_from(places), label="where")
        container = _at(document, path)
        action = data.draw(st.sampled_from(["delete", "rename", "retype"]), label="action")
        if action == "delete":
            del container[key]
        elif action == "rename" and isinstance(container, dict):
            container[data.draw(new_keys, label="new key")] = container.pop(key)
        else:
            container[key] = data.draw(wrong_values, label="value")
    try:
        text = dump_toml(document)
    except TypeError:
        return
    try:
        config = parse_rig_config(text, source=f"fuzzed-{example}")
    except InputError as error:
        assert f"rig configuration fuzzed-{example}" in str(error), str(error)
        _count("rig configuration files", "clear error")
        return
    _check_config(config)
    _count("rig configuration files", "accepted")


@pytest.mark.parametrize(
    "text",
    [
        "[amplifier]\ngain = " + "9" * 400,  # a number key: too large for a float
        "[daq]\nrate = " + "9" * 400,  # a quantity key
        "[limits]\nmax_run_time = -" + "9" * 400,
        "[table]\nbaudrate = " + "9" * 5000,  # beyond Python's 4300-digit int conversion
    ],
    ids=["number", "quantity", "negative", "5000-digits"],
)
def test_integers_too_large_for_a_float_are_refused_naming_the_file(text):
    with pytest.raises(InputError, match=r"rig configuration huge\.toml: "):
        parse_rig_config(text, source="huge.toml")
    _count("rig configuration files", "clear error")


@pytest.mark.parametrize("example", list(EXAMPLES))
@FUZZ
@given(data=st.data())
def test_rig_configuration_files_with_random_bytes_are_an_error_naming_the_file(
    example, data, tmp_path
):
    raw = bytearray(EXAMPLES[example].read_bytes())
    for _ in range(data.draw(st.integers(1, 8), label="edits")):
        where = data.draw(st.integers(0, len(raw)), label="where")
        what = data.draw(st.sampled_from(["flip", "insert", "delete", "cut"]), label="edit")
        if what == "flip" and where < len(raw):
            raw[where] = data.draw(st.integers(0, 255), label="byte")
        elif what == "insert":
            raw[where:where] = data.draw(st.binary(min_size=1, max_size=8), label="bytes")
        elif what == "delete":
            del raw[where : where + data.draw(st.integers(1, 40), label="length")]
        elif what == "cut":
            del raw[where:]
    path = tmp_path / f"mutant-{example}"
    path.write_bytes(bytes(raw))
    try:
        config = load_rig_config(path)
    except InputError as error:
        assert str(path) in str(error), str(error)
        _count("rig configuration files", "clear error")
        return
    _check_config(config)
    _count("rig configuration files", "accepted")


# -- CLI arguments ---------------------------------------------------------------------------

cli_values = st.one_of(
    quantities, st.text(max_size=12), lists, st.sampled_from(["", "-", "--", "-1", "0", "1e9"])
)
small_ints = st.one_of(st.integers(-3, 300).map(str), st.text(max_size=5), st.just("1e3"))
tiny_ints = st.one_of(st.integers(-3, 40).map(str), st.text(max_size=5), st.just("1e3"))

#: For each subcommand: its words, its options and how to draw their values (None: a flag).
#: Values that would make a run long are drawn small (the sizes of simulate, the criteria
#: of stability); everything else is drawn at large.
SUBCOMMANDS = {
    "run": (
        ["run"],
        {
            "--sim": None,
            "--rig": st.sampled_from(["missing.toml", "", ".", "garbage.toml", "huge.toml"]),
            "--param": st.builds(
                lambda n, v: f"{n}={v}",
                st.sampled_from([*sorted({p.name for _, p in PARAMETERS}), "x", ""]),
                parameter_texts,
            ),
            "--output": st.sampled_from(["out", ""]),
            "--notes": st.text(max_size=8),
            "--json": None,
        },
    ),
    "protocols": (["protocols"], {"--json": None}),
    "model": (
        ["model"],
        {
            "--preset": st.sampled_from(["macro", "mems", "x"]),
            "--rates": cli_values,
            "--mismatches": cli_values,
            "--point-mass": cli_values,
            "--angles": cli_values,
            "--damping-ratio": cli_values,
            "--kappa2-form": st.sampled_from(["thesis-code", "consistent", "y"]),
            "--calibrate-to": cli_values,
            "--json": None,
        },
    ),
    "simulate": (
        ["simulate"],
        {
            "--preset": st.sampled_from(["macro", "mems", "x"]),
            "--zeta": cli_values,
            "--mu0": cli_values,
            "--scheme": st.sampled_from(["euler", "all", "rk4"]),
            "--interpretation": st.sampled_from(["ito", "stratonovich", "x"]),
            "--rate": cli_values,
            "--mismatch": cli_values,
            "--duration": st.sampled_from(["1ms", "0", "-1ms", "x", "nan", "2us"]),
            "--steps": tiny_ints,
            "--paths": st.sampled_from(["1", "2", "0", "-1", "x"]),
            "--seed": small_ints,
            "--out": st.sampled_from(["out", ""]),
            "--json": None,
        },
    ),
    "stability": (
        ["stability"],
        {
            "--criterion": st.sampled_from(["exact-ms", "x", "", "exact-ms,x", ","]),
            "--zeta": cli_values,
            "--interpretation": st.sampled_from(["ito", "x"]),
            "--preset": st.sampled_from(["macro", "mems", "x"]),
            "--rate": cli_values,
            "--mismatch": cli_values,
            "--scheme": st.sampled_from(["euler", "x"]),
            "--dt": cli_values,
            "--executor": st.sampled_from(["local", "serial", "x"]),
            "--out": st.sampled_from(["out", ""]),
            "--json": None,
        },
    ),
    "replay": (
        ["replay"],
        {
            "--block-samples": small_ints,
            "--speed": cli_values,
            "--json": None,
        },
    ),
    "analyze": (
        ["analyze"],
        {
            "--analysis": st.sampled_from(["cross-spectrum", "x", "", "frequency-sweep"]),
            "--parameter": st.builds(
                lambda n, v: f"{n}={v}",
                st.sampled_from(["segment_samples", "response_channel", "band_hz", "x", ""]),
                cli_values,
            ),
            "--json": None,
        },
    ),
    "sim info": (["sim", "info"], {"--rate": cli_values, "--json": None}),
    "docs check": (
        ["docs", "check"],
        {"--root": st.sampled_from(["manuals", "", "x"]), "--json": None},
    ),
}


#: Put before the drawn options (a drawn one replaces it): sizes that keep a run short.
SMALL = {"simulate": ["--steps", "20"]}


def _one_line_or_warnings(err: str) -> bool:
    lines = [line for line in err.splitlines() if ": warning: " not in line]
    return err.endswith("\n") and len(lines) == 1


def _run_cli(capsys, arguments: list[str]) -> tuple[int, str, str]:
    code = cli.main(arguments)
    captured = capsys.readouterr()
    assert code in (0, 1, 2), (arguments, code)
    assert "Traceback" not in captured.out + captured.err, arguments
    if code != 0:
        assert _one_line_or_warnings(captured.err), (arguments, captured.err)
    return code, captured.out, captured.err


@pytest.fixture
def run_file_for_cli(tmp_path_factory):
    return _write_run(tmp_path_factory.mktemp("cli-run"))


@pytest.mark.parametrize("command", list(SUBCOMMANDS))
@settings(FUZZ, max_examples=_examples(40))
@given(data=st.data())
def test_fuzzed_cli_arguments_exit_0_1_or_2_in_one_line(
    command, data, capsys, tmp_path, monkeypatch, run_file_for_cli
):
    monkeypatch.chdir(tmp_path)  # whatever a command writes lands here
    words, options = SUBCOMMANDS[command]
    arguments = [*words, *SMALL.get(command, [])]
    chosen = data.draw(st.lists(st.sampled_from(sorted(options)), max_size=5), label="options")
    for option in chosen:
        arguments.append(option)
        if options[option] is not None:
            arguments.append(data.draw(options[option], label=option))
    if command == "run":
        (tmp_path / "garbage.toml").write_bytes(b"\x80\xff[daq]\n")
        (tmp_path / "huge.toml").write_text("[daq]\nrate = " + "9" * 400 + "\n")
        arguments += [data.draw(st.sampled_from([*PROTOCOLS, "x", ""]), label="protocol")]
        arguments.append("--dry-run")
    if command in ("replay", "analyze"):
        copy = tmp_path / "run.h5"
        shutil.copy(run_file_for_cli, copy)
        arguments.append(data.draw(st.sampled_from([str(copy), "absent.h5", "", "."])))
    arguments += data.draw(st.lists(st.sampled_from(["--x", "-", "junk", "--json"]), max_size=1))
    code, _, _ = _run_cli(capsys, arguments)
    _count(f"CLI arguments ({command})", _OUTCOMES[code])


_OUTCOMES = {0: "accepted", 1: "clear error (exit 1)", 2: "clear error"}


# -- instrument replies --------------------------------------------------------------------

reply_bytes = st.one_of(
    st.binary(max_size=40),
    st.builds(
        lambda prefix, number, suffix: (prefix + number + suffix).encode("utf-8"),
        st.sampled_from(["", "STA", "MCO", "POS?", " ", "\r", "\x00"]),
        numbers,
        st.sampled_from(["", "\r\n", "VP", "VR", "DB", "\n", " x", "Hz"]),
    ),
    st.sampled_from(
        [
            b"",
            b"\r\n",
            b"nan",
            b"inf",
            b"1e999",
            b"STA",
            b"1.0VP",
            b"-1e400DB",
            b"StanfordResearchSystems,DS345,1,1.0",
            b"a,DS345,b,c",
            b"9" * 30,
        ]
    ),
)

PARSERS = {
    "aerosmith parse_number": lambda raw: aerosmith.parse_number(raw, "1291BR", "POS?", "deg"),
    "aerosmith parse_status_word": lambda raw: aerosmith.parse_status_word(raw, "1291BR"),
    "aerosmith parse_motion_complete": lambda raw: aerosmith.parse_motion_complete(
        raw, "1291BR", "MCO", 1
    ),
    "ds345 parse_esr": lambda raw: srs_ds345.parse_esr(raw, "DS345"),
    "ds345 parse_amplitude": lambda raw: srs_ds345.parse_amplitude(raw, "DS345"),
    "ds345 parse_identity": lambda raw: srs_ds345.parse_identity(raw, "DS345", "DS345"),
    "replies reply_text": lambda raw: replies.reply_text(raw, "X", "CMD", echo="CMD"),
}


@pytest.mark.parametrize("name", list(PARSERS))
@settings(FUZZ, max_examples=_examples(300))
@given(raw=reply_bytes)
def test_fuzzed_instrument_replies_are_a_value_or_a_protocol_error_with_the_bytes(name, raw):
    try:
        value = PARSERS[name](raw)
    except ProtocolError as error:
        assert error.raw == raw and repr(raw) in str(error)
        _count("instrument replies", "clear error")
        return
    if isinstance(value, float):
        assert math.isfinite(value)
    if isinstance(value, tuple):
        assert math.isfinite(value[0])
    _count("instrument replies", "accepted")


# -- replayed files ------------------------------------------------------------------------

RATE = 1000.0
CHANNELS = (
    Channel("excitation", "V"),
    Channel("antinode", "m", sensitivity=2.5e3, offset=0.125),
    Channel("node", "m", sensitivity=-1.75e3, offset=-0.5),
)


def _write_run(directory: Path) -> Path:
    """A small complete run: 2000 samples of three channels and a few events."""
    rng = np.random.default_rng(3)
    metadata = RunMetadata(
        protocol="frequency-sweep",
        backend="simulated",
        protocol_parameters={"start": 5.0, "stop": 15.0},
        rig_config={"daq": {"rate": RATE}},
        seeds={"simulation": 1},
    )
    names = tuple(channel.name for channel in CHANNELS)
    units = tuple(channel.unit for channel in CHANNELS)
    with RunWriter.create(directory, metadata, CHANNELS, RATE) as run:
        for k in range(4):
            run.append_block(Block(500 * k, RATE, names, units, rng.standard_normal((500, 3))))
    return run.path


@pytest.fixture(scope="module")
def good_run(tmp_path_factory) -> Path:
    return _write_run(tmp_path_factory.mktemp("good-run"))


def _read_everything(path: Path) -> None:
    with RunReader(path) as reader:
        reader.samples()
        reader.events()
        reader.results()
        reader.status_text()


def _results_of(path: Path):
    """The names and attributes under /results, or None when h5py cannot read them."""
    with contextlib.suppress(Exception), h5py.File(path, "r") as file:
        group = file["results"]
        return {name: dict(group[name].attrs) for name in group}, sorted(group.attrs)
    return None


def _check_bad_file(path: Path, capsys, kind: str) -> None:
    """RunReader, replay and analyze: an error naming the file, or a correct result."""
    try:
        _read_everything(path)
        readable = True
    except RunFileError as error:
        assert path.name in str(error), str(error)
        readable = False
    for command in (["replay", str(path)], ["analyze", str(path), "--analysis", "cross-spectrum"]):
        before = _results_of(path)
        code, _, err = _run_cli(capsys, command)
        if code != 0:
            assert path.name in err, err
            assert _results_of(path) == before, "a failing analyze changed /results"
        if not readable:
            assert code == 2, (command, err)
        _count(f"replayed files ({kind})", _OUTCOMES[code])


@settings(FUZZ, max_examples=_examples(30))
@given(fraction=st.floats(0.0, 0.9999))
def test_truncated_run_files_are_reported(good_run, fraction, tmp_path_factory, capsys):
    path = tmp_path_factory.mktemp("cut") / "cut.h5"
    whole = good_run.read_bytes()
    path.write_bytes(whole[: int(len(whole) * fraction)])
    with pytest.raises(RunFileError, match=r"cut\.h5"):
        _read_everything(path)
    _check_bad_file(path, capsys, "truncated")


@settings(FUZZ, max_examples=_examples(40))
@given(data=st.data())
def test_run_files_with_flipped_bytes_are_an_error_or_read_correctly(
    good_run, data, tmp_path_factory, capsys
):
    path = tmp_path_factory.mktemp("flip") / "flipped.h5"
    raw = bytearray(good_run.read_bytes())
    # Mostly the metadata at the start and end of the file, sometimes anywhere.
    head = st.integers(0, 4096)
    tail = st.integers(max(0, len(raw) - 4096), len(raw) - 1)
    for _ in range(data.draw(st.integers(1, 6), label="flips")):
        where = data.draw(st.one_of(head, tail, st.integers(0, len(raw) - 1)), label="at")
        raw[where] ^= data.draw(st.integers(1, 255), label="xor")
    path.write_bytes(bytes(raw))
    _check_bad_file(path, capsys, "corrupt")


@pytest.mark.parametrize("flags", [0x01, 0x05, 0x6F])
def test_a_closed_file_flagged_open_for_writing_with_a_bad_checksum_does_not_hang(
    good_run, tmp_path, capsys, flags
):
    """Found by the fuzz: SWMR read mode retried the bad checksum for minutes."""
    path = tmp_path / "flagged.h5"
    raw = bytearray(good_run.read_bytes())
    raw[11] = flags  # the superblock's flags; its checksum no longer matches
    path.write_bytes(bytes(raw))
    with pytest.raises(RunFileError, match=r"flagged\.h5"):
        _read_everything(path)
    _check_bad_file(path, capsys, "corrupt")


def test_foreign_empty_text_and_newer_files(good_run, tmp_path, capsys):
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as file:
        file["scan/data"] = np.arange(10.0)
        file.create_group("results")
        file.attrs["schema"] = "nexus.scan"
    bare = tmp_path / "bare.h5"
    with h5py.File(bare, "w") as file:
        file["samples/data"] = np.zeros((3, 3))
    fake = tmp_path / "fake.h5"
    with h5py.File(fake, "w") as file:  # claims to be a run, has nothing of one
        file.attrs.update(schema="labgyro.run", schema_version=SCHEMA_VERSION)
    bad_version = tmp_path / "bad-version.h5"
    with h5py.File(bad_version, "w") as file:
        file.attrs.update(schema="labgyro.run", schema_version="one")
    newer = tmp_path / "newer.h5"
    shutil.copy(good_run, newer)
    with h5py.File(newer, "r+") as file:
        file.attrs["schema_version"] = SCHEMA_VERSION + 1
    empty = tmp_path / "empty.h5"
    empty.touch()
    text = tmp_path / "notes.h5"
    text.write_text("ring 3: 10.4 Hz\n")
    random_bytes = tmp_path / "random.h5"
    random_bytes.write_bytes(random.Random(5).randbytes(5000))
    signature_only = tmp_path / "signature.h5"
    signature_only.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(100))
    for path in (
        foreign,
        bare,
        fake,
        bad_version,
        newer,
        empty,
        text,
        random_bytes,
        signature_only,
        tmp_path,
    ):
        with pytest.raises(RunFileError, match=path.name):
            _read_everything(path)
        _check_bad_file(path, capsys, "foreign, empty, text, newer")
    with h5py.File(newer, "r") as file:
        assert list(file["results"]) == []


def test_a_good_run_file_replays_and_analyzes(good_run, tmp_path, capsys):
    path = tmp_path / "good.h5"
    shutil.copy(good_run, path)
    assert _run_cli(capsys, ["replay", str(path)])[0] == 0
    assert _run_cli(capsys, ["analyze", str(path), "--analysis", "cross-spectrum"])[0] == 0
    with RunReader(path) as reader:
        assert list(reader.results()) == ["cross-spectrum-001"]
