"""Analysis results in a run file's ``/results`` group: named arrays with units, never overwritten.

Each result is an NXdata group ``/results/<analysis>-<NNN>`` (001, 002, ... per analysis)
with attributes ``analysis``, ``parameters`` (JSON), ``labgyro_version``, ``created_utc``,
``signal`` and ``axes`` (the default plot), and one dataset per array with ``units``.
Results are added after the run, when the writer has closed the file.
"""

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

import labgyro
from labgyro.errors import InputError
from labgyro.storage import schema
from labgyro.storage.schema import RunFileError, describe


@dataclass(frozen=True, eq=False)
class ResultArray:
    """An array of an analysis result and its unit, e.g. ``ResultArray(f, "Hz")``."""

    values: np.ndarray
    unit: str


@dataclass(frozen=True, eq=False)
class AnalysisResult:
    """What an analysis returns.

    Attributes:
        arrays: the result's arrays (scalars as 0-d arrays) by name; names carry their
            unit where it is fixed, e.g. ``peak_frequency_hz``.
        signal: the array a viewer plots by default.
        axes: the arrays along the signal's dimensions (NeXus ``axes``), if any.
    """

    arrays: dict[str, ResultArray]
    signal: str
    axes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in (self.signal, *self.axes):
            if name not in self.arrays:
                raise InputError(f"result array {name!r} is named for the plot but not given")


@dataclass(frozen=True, eq=False)
class StoredResult:
    """A result as stored in a run file.

    Attributes:
        name: its group name, e.g. ``cross-spectrum-001``.
        analysis: the analysis that produced it.
        parameters: the parameters it was run with.
        labgyro_version: version of labgyro that computed it.
        created_utc: when it was stored, ISO 8601 UTC.
        result: the arrays.
    """

    name: str
    analysis: str
    parameters: dict[str, Any]
    labgyro_version: str
    created_utc: str
    result: AnalysisResult


def store_result(
    path: Path, analysis: str, result: AnalysisResult, parameters: dict[str, Any]
) -> str:
    """Add ``result`` of ``analysis`` run with ``parameters`` to the run file; return its name.

    The name is ``<analysis>-<NNN>``, one more than the last of that analysis: an earlier
    result is never replaced. Raises RunFileError when the file cannot be opened for
    writing (a writer still has it open, or was killed before closing it).
    """
    parameters_json = schema.to_json("analysis parameters", parameters)
    try:
        file = h5py.File(path, "r+")
    except OSError as error:
        raise RunFileError(
            f"{describe(path)} cannot be opened to add results ({error}); if its writer was "
            "killed, clear HDF5's open-for-writing mark with `h5clear -s FILE` first"
        ) from None
    with file:
        group = file.require_group(schema.RESULTS)
        name = f"{analysis}-{_next_number(group, analysis):03d}"
        target = group.create_group(name)
        target.attrs.update(
            NX_class="NXdata",
            analysis=analysis,
            parameters=parameters_json,
            labgyro_version=labgyro.__version__,
            created_utc=schema.utc_now(),
            signal=result.signal,
            axes=np.array(result.axes, dtype=h5py.string_dtype()),
        )
        for key, array in result.arrays.items():
            dataset = target.create_dataset(key, data=np.asarray(array.values))
            dataset.attrs["units"] = array.unit
    return name


def read_results(group: h5py.Group) -> dict[str, StoredResult]:
    """Every result in ``group`` (a run file's ``/results``), by name, in name order."""
    stored = {}
    for name in sorted(group):
        item = group[name]
        arrays = {
            key: ResultArray(dataset[()], str(dataset.attrs["units"]))
            for key, dataset in item.items()
        }
        attrs = item.attrs
        stored[name] = StoredResult(
            name=name,
            analysis=str(attrs["analysis"]),
            parameters=json.loads(attrs["parameters"]),
            labgyro_version=str(attrs["labgyro_version"]),
            created_utc=str(attrs["created_utc"]),
            result=AnalysisResult(
                arrays, str(attrs["signal"]), tuple(str(axis) for axis in attrs["axes"])
            ),
        )
    return stored


def _next_number(group: h5py.Group, analysis: str) -> int:
    pattern = re.compile(rf"{re.escape(analysis)}-(\d+)")
    numbers = [int(match[1]) for name in group if (match := pattern.fullmatch(name))]
    return max(numbers, default=0) + 1
