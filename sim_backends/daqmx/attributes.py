"""The DAQmx properties the simulated driver answers, by their C attribute identifiers.

nidaqmx's properties (``task.in_stream.avail_samp_per_chan``, ``channel.ai_max``,
``device.product_type``, ...) are C calls such as ``DAQmxGetReadAttribute(task, 0x1223)``;
each entry here gives one identifier its name (as nidaqmx calls the property), its scope
(task, channel, timing, read, write, buffer, device, system) and how it is read and set.
An identifier that is not here is a property the simulator does not model: reading or
setting it raises -200452 saying so. The identifiers are NI-DAQmx's own (the C API's
``DAQmx_Read_AvailSampPerChan`` is 0x1223), as nidaqmx passes them.
"""

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import Any

from nidaqmx.constants import (
    ChannelType,
    Edge,
    OverwriteMode,
    ProductCategory,
    ReadRelativeTo,
    RegenerationMode,
    SampleTimingType,
    TerminalConfiguration,
    UsageTypeAI,
    UsageTypeAO,
    VoltageUnits,
    _TermCfg,
)
from nidaqmx.error_codes import DAQmxErrors
from nidaqmx.utils import flatten_channel_string

from sim_backends.daqmx.device import SimulatedDevice
from sim_backends.daqmx.errors import DeviceError, not_modelled
from sim_backends.daqmx.task import Channel, SimTask, Timing

#: The driver version the simulated NI-DAQmx reports: 24.3, the last before nidaqmx asks
#: the driver (not the library) how many samples READ_ALL_AVAILABLE means.
DRIVER_VERSION = (24, 3, 0)
#: What the simulated card calls itself.
PRODUCT_TYPE = "labgyro simulated DAQ"


@dataclass(frozen=True)
class Attribute:
    """One property: its nidaqmx name, its scope, its getter and (optional) setter."""

    name: str
    scope: str
    get: Callable[..., Any]
    set: Callable[..., None] | None = None
    only: str = ""  # a channel property of inputs ("ai") or outputs ("ao") only


def _timing(task: SimTask) -> Timing:
    return task.timing_or_error()


def _set_rate(task: SimTask, value: float) -> None:
    timing = _timing(task)
    task.set_timing(value, "", timing.mode.value, timing.samples)


def _set_mode(task: SimTask, value: int) -> None:
    timing = _timing(task)
    task.set_timing(timing.rate, "", value, timing.samples)


def _set_count(task: SimTask, value: int) -> None:
    timing = _timing(task)
    task.set_timing(timing.rate, "", timing.mode.value, value)


def _set_edge(task: SimTask, value: int) -> None:
    _timing(task).edge = Edge(value)


def _positive(name: str, value: int) -> int:
    if value < 1:
        raise DeviceError(DAQmxErrors.INVALID_ATTRIBUTE_VALUE, f"{name} {value} must be >= 1")
    return int(value)


def _set_input_buffer(task: SimTask, value: int) -> None:
    task.check_not_running("setting the input buffer")
    task.input_buffer = _positive("input_buf_size", value)


def _set_output_buffer(task: SimTask, value: int) -> None:
    task.check_not_running("setting the output buffer")
    task.output_buffer = _positive("output_buf_size", value)


def _set_channels_to_read(task: SimTask, value: str) -> None:
    task.check_not_running("changing the channels to read")
    task.channels_to_read = [c.name for c in task.find(value)] if value else []


def _set_terminal(task: SimTask, channel: Channel, value: int) -> None:
    task.check_not_running("changing the terminal configuration")
    name = TerminalConfiguration(value).name
    if name != "DEFAULT" and name not in task.device.terminal_configurations:
        raise DeviceError(
            DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
            f"terminal configuration {name} is not supported by the device",
        )
    channel.terminal = TerminalConfiguration[
        task.device.terminal_configurations[0] if name == "DEFAULT" else name
    ].value


def _set_ai_max(task: SimTask, channel: Channel, value: float) -> None:
    task.check_not_running("changing an input range")
    task.set_input_range(channel, channel.low, value)


def _set_ai_min(task: SimTask, channel: Channel, value: float) -> None:
    task.check_not_running("changing an input range")
    task.set_input_range(channel, value, channel.high)


def _set_ao_limit(which: str) -> Callable[[SimTask, Channel, float], None]:
    def set_limit(task: SimTask, channel: Channel, value: float) -> None:
        task.check_not_running("changing an output range")
        low, high = (value, channel.high) if which == "min" else (channel.low, value)
        if not low < high:
            raise DeviceError(DAQmxErrors.INVALID_ATTRIBUTE_VALUE, f"range [{low}, {high}] V")
        channel.low, channel.high = float(low), float(high)

    return set_limit


def _channel_type(task: SimTask, channel: Channel) -> int:
    return (ChannelType.ANALOG_INPUT if task.inputs else ChannelType.ANALOG_OUTPUT).value


def _set_description(task: SimTask, channel: Channel, value: str) -> None:
    channel.description = value


def _task_devices(task: SimTask) -> list[str]:
    return sorted({c.physical.split("/")[0] for c in task.channels})


def _read_position(task: SimTask) -> int:
    return 0 if task.acquisition is None else task.acquisition.read


def _device_physical(kind: str) -> Callable[[SimulatedDevice, str], str]:
    def get(device: SimulatedDevice, name: str) -> str:
        found = device.physical_inputs(name) if kind == "ai" else device.physical_outputs(name)
        return flatten_channel_string(found)

    return get


def _terminal_bits(device: SimulatedDevice, physical: str) -> int:
    """The terminal configurations an input takes, as DAQmx's bit field (RSE 1, NRSE 2, ...)."""
    if physical not in device.inputs:
        raise not_modelled(f"ai_term_cfgs of {physical} (not an analog input)")
    return sum(_TermCfg[name].value for name in device.terminal_configurations)


def _timing_type(task: SimTask) -> int:
    kind = SampleTimingType.ON_DEMAND if task.timing is None else SampleTimingType.SAMPLE_CLOCK
    return kind.value


def _channels_to_read(task: SimTask) -> str:
    return flatten_channel_string([c.name for c in task.read_channels()])


def _flag(name: str, field: str) -> Attribute:
    """A read property kept as the task's boolean ``field``."""

    def set_value(task: SimTask, value: Any) -> None:
        setattr(task, field, bool(value))

    return Attribute(name, "read", lambda task: getattr(task, field), set_value)


def _one_value(scope: str, name: str, value: Any) -> Attribute:
    """A property of which only ``value`` is modelled: read as it, set to it or refused."""
    kind = type(value)

    def set_value(task: SimTask, given: Any) -> None:
        if kind(given) != value:
            raise not_modelled(
                f"{name} = {kind(given)!r} (only {value!r})", DAQmxErrors.INVALID_ATTRIBUTE_VALUE
            )

    number = value.value if isinstance(value, Enum) else value
    return Attribute(name, scope, lambda task: number, set_value)


def _chan(name: str, get: Callable[..., Any], set_value: Any = None, only: str = "") -> Attribute:
    return Attribute(name, "chan", get, set_value, only)


def _scoped(scope: str) -> Callable[..., Attribute]:
    return lambda name, get, set_value=None: Attribute(name, scope, get, set_value)


_task, _clock, _read, _write, _buffer, _device, _physical, _system = (
    _scoped(scope)
    for scope in ("task", "timing", "read", "write", "buffer", "device", "physical", "system")
)
_VOLTAGE, _VOLTS = UsageTypeAI.VOLTAGE.value, VoltageUnits.VOLTS.value

ATTRIBUTES: dict[int, Attribute] = {
    # the task
    0x1276: _task("name", lambda t: t.name),
    0x1273: _task("channel_names", lambda t: flatten_channel_string([c.name for c in t.channels])),
    0x2181: _task("number_of_channels", lambda t: len(t.channels)),
    0x230E: _task("devices", lambda t: flatten_channel_string(_task_devices(t))),
    0x29BA: _task("number_of_devices", lambda t: len(_task_devices(t))),
    0x1274: _task("task_complete", lambda t: t.is_done()),
    # channels
    0x187F: _chan("chan_type", _channel_type),
    0x18F5: _chan("physical_channel", lambda t, c: c.physical),
    0x1926: _chan("description", lambda t, c: c.description, _set_description),
    0x0695: _chan("ai_meas_type", lambda t, c: _VOLTAGE, only="ai"),
    0x1094: _chan("ai_voltage_units", lambda t, c: _VOLTS, only="ai"),
    0x17DD: _chan("ai_max", lambda t, c: c.high, _set_ai_max, "ai"),
    0x17DE: _chan("ai_min", lambda t, c: c.low, _set_ai_min, "ai"),
    0x1815: _chan("ai_rng_high", lambda t, c: c.high, only="ai"),
    0x1816: _chan("ai_rng_low", lambda t, c: c.low, only="ai"),
    0x1097: _chan("ai_term_cfg", lambda t, c: c.terminal, _set_terminal, "ai"),
    0x1108: _chan("ao_output_type", lambda t, c: UsageTypeAO.VOLTAGE.value, only="ao"),
    0x1184: _chan("ao_voltage_units", lambda t, c: _VOLTS, only="ao"),
    0x1186: _chan("ao_max", lambda t, c: c.high, _set_ao_limit("max"), "ao"),
    0x1187: _chan("ao_min", lambda t, c: c.low, _set_ao_limit("min"), "ao"),
    # timing
    0x1344: _clock("samp_clk_rate", lambda t: _timing(t).rate, _set_rate),
    0x1300: _clock("samp_quant_samp_mode", lambda t: _timing(t).mode.value, _set_mode),
    0x1310: _clock("samp_quant_samp_per_chan", lambda t: _timing(t).samples, _set_count),
    0x1301: _clock("samp_clk_active_edge", lambda t: _timing(t).edge.value, _set_edge),
    0x1852: _clock("samp_clk_src", lambda t: (_timing(t), "OnboardClock")[1]),
    0x22C8: _clock("samp_clk_max_rate", lambda t: t.device.world.settings.sample_rate),
    0x1347: _clock("samp_timing_type", lambda t: _timing_type(t)),
    # reading
    0x1223: _read("avail_samp_per_chan", lambda t: t.available()),
    0x192A: _read("total_samp_per_chan_acquired", lambda t: t.acquired()),
    0x1221: _read("curr_read_pos", _read_position),
    0x217B: _read("num_chans", lambda t: len(t.read_channels())),
    0x1823: _read("channels_to_read", _channels_to_read, _set_channels_to_read),
    0x1215: _flag("read_all_avail_samp", "read_all_available"),
    0x1826: _flag("auto_start", "auto_start"),
    0x1211: _one_value("read", "overwrite", OverwriteMode.DO_NOT_OVERWRITE_UNREAD_SAMPLES),
    0x190A: _one_value("read", "relative_to", ReadRelativeTo.CURRENT_READ_POSITION),
    0x190B: _one_value("read", "offset", 0),
    # writing
    0x217E: _write("num_chans", lambda t: len(t.outputs)),
    0x1453: _one_value("write", "regen_mode", RegenerationMode.ALLOW_REGENERATION),
    0x192B: _write("total_samp_per_chan_generated", lambda t: t.generated()),
    # buffers
    0x186C: _buffer("input_buf_size", lambda t: t.input_buffer_size, _set_input_buffer),
    0x186D: _buffer("output_buf_size", lambda t: t.output_buffer_size, _set_output_buffer),
    # devices
    0x0631: _device("product_type", lambda d, n: PRODUCT_TYPE),
    0x22CA: _device("is_simulated", lambda d, n: True),
    0x0632: _device("serial_num", lambda d, n: 0),
    0x29A9: _device("product_category", lambda d, n: ProductCategory.X_SERIES_DAQ.value),
    0x231E: _device("ai_physical_chans", _device_physical("ai")),
    0x231F: _device("ao_physical_chans", _device_physical("ao")),
    **{
        key: _device(name, lambda d, n: "")
        for key, name in (
            (0x2324, "ci_physical_chans"), (0x2325, "co_physical_chans"), (0x2320, "di_lines"),
            (0x2322, "di_ports"), (0x2321, "do_lines"), (0x2323, "do_ports"),
        )
    },
    0x298C: _device("ai_max_single_chan_rate", lambda d, n: d.world.settings.sample_rate),
    0x298D: _device("ai_max_multi_chan_rate", lambda d, n: d.world.settings.sample_rate),
    0x298F: _device("ai_simultaneous_sampling_supported", lambda d, n: True),
    0x2990: _device("ai_voltage_rngs", lambda d, n: [-d.max_input_range, d.max_input_range]),
    0x299B: _device("ao_voltage_rngs", lambda d, n: [-10.0, 10.0]),
    # physical channels
    0x2342: _physical("ai_term_cfgs", lambda d, p: _terminal_bits(d, p)),
    # the system
    0x193B: _system("devices", lambda d: flatten_channel_string(d.names)),
    0x1272: _system("major_version", lambda d: DRIVER_VERSION[0]),
    0x1923: _system("minor_version", lambda d: DRIVER_VERSION[1]),
    0x2F22: _system("update_version", lambda d: DRIVER_VERSION[2]),
}  # fmt: skip


def lookup(attribute: int, scope: str) -> Attribute:
    """The property ``attribute`` of ``scope``; -200452 naming it when it is not modelled."""
    found = ATTRIBUTES.get(attribute)
    if found is None or found.scope != scope:
        raise not_modelled(f"{scope} property 0x{attribute:X}")
    return found


def _channel_property(task: SimTask, attribute: int) -> Attribute:
    found = lookup(attribute, "chan")
    kind = "ai" if task.inputs else "ao"
    if found.only and found.only != kind:
        raise not_modelled(f"{found.name} of an {'output' if kind == 'ao' else 'input'} channel")
    return found


def get_channel_attribute(task: SimTask, channels: str, attribute: int) -> Any:
    """A channel property of every channel ``channels`` names; they must agree."""
    found = _channel_property(task, attribute)
    values = [found.get(task, channel) for channel in task.find(channels)]
    if any(value != values[0] for value in values):
        raise DeviceError(
            DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
            f"{found.name} differs between the channels {channels!r}: {values}; ask one channel",
        )
    return values[0]


def set_channel_attribute(task: SimTask, channels: str, attribute: int, value: Any) -> None:
    """Set a channel property on every channel ``channels`` names."""
    found = _channel_property(task, attribute)
    if found.set is None:
        raise DeviceError(DAQmxErrors.ATTR_CANNOT_BE_SET, f"{found.name} is read-only")
    for channel in task.find(channels):
        found.set(task, channel, value)


def get_attribute(target: Any, scope: str, attribute: int, *rest: Any) -> Any:
    """A property of ``target`` (a task, or the device and a device name, or the device)."""
    return lookup(attribute, scope).get(target, *rest)


def set_attribute(target: Any, scope: str, attribute: int, value: Any) -> None:
    """Set a property of a task."""
    found = lookup(attribute, scope)
    if found.set is None:
        raise DeviceError(DAQmxErrors.ATTR_CANNOT_BE_SET, f"{found.name} is read-only")
    found.set(target, value)
