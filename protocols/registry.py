"""Every protocol by name, and their analyses registered for ``labgyro analyze``.

The built-in protocols come first; installed distributions add theirs through the
``labgyro.protocols`` entry-point group (:mod:`labgyro.plugins`): an entry point names a
:class:`~protocols.base.Protocol` subclass or instance. A plug-in that fails to load is
one line of :data:`PLUGIN_ERRORS` (shown by ``labgyro protocols`` and the GUI) and the
others still work.
"""

from typing import Any

from labgyro.errors import InputError
from labgyro.plugins import load_entry_points
from labgyro.storage.analyses import Analysis, register_analysis
from labgyro.storage.reader import RunReader
from labgyro.storage.results import AnalysisResult
from protocols.base import Protocol
from protocols.frequency_sweep import FrequencySweep
from protocols.mass_mismatch import MassMismatch
from protocols.noise_sigma import NoiseSigma
from protocols.rate_linearity import RateLinearity
from protocols.rate_output import RateOutput
from protocols.resonance_tracking import ResonanceTracking
from protocols.ring_down import RingDown
from protocols.shutdown import Shutdown
from protocols.stability_study import StabilityStudy
from protocols.table_startup import TableStartup

#: The protocols, in the order ``labgyro protocols`` and the GUI list them: an operator's
#: day at the rig (start-up first, the thesis's experiments in its order, shutdown last).
PROTOCOLS: dict[str, Protocol] = {
    protocol.name: protocol
    for protocol in (
        TableStartup(),
        FrequencySweep(),
        RingDown(),
        RateLinearity(),
        MassMismatch(),
        NoiseSigma(),
        RateOutput(),
        ResonanceTracking(),
        StabilityStudy(),
        Shutdown(),
    )
}

#: One line per protocol plug-in that could not be loaded.
PLUGIN_ERRORS: list[str] = []


def _add_plugins() -> None:
    loaded, PLUGIN_ERRORS[:] = load_entry_points("labgyro.protocols", Protocol)
    for distribution, protocol in loaded:
        if protocol.name in PROTOCOLS:
            PLUGIN_ERRORS.append(
                f"labgyro.protocols plug-in {protocol.name!r} of {distribution} is not loaded: "
                "a protocol of that name exists"
            )
        else:
            PROTOCOLS[protocol.name] = protocol


_add_plugins()


def get_protocol(name: str) -> Protocol:
    """The protocol called ``name``; InputError listing the known ones."""
    try:
        return PROTOCOLS[name]
    except KeyError:
        raise InputError(
            f"unknown protocol {name!r}; known: {', '.join(PROTOCOLS)} (see `labgyro protocols`)"
        ) from None


def _stored_analysis(protocol: Protocol) -> Analysis:
    def analyze(reader: RunReader, given: dict[str, Any]) -> AnalysisResult:
        values = protocol.resolve({**reader.metadata.protocol_parameters, **given})
        result = protocol.analyze(reader, values)
        if result is None or result.arrays is None:
            raise InputError(f"protocol {protocol.name} stores no analysis result")
        return result.arrays

    return Analysis(protocol.name, analyze, {}, f"{protocol.title}, with the run's parameters")


for _protocol in PROTOCOLS.values():
    register_analysis(_stored_analysis(_protocol), protocols=[_protocol.name])
