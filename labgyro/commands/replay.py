"""``labgyro replay FILE``: stream a stored run through the replay DAQ and summarise it.

The samples go through :class:`labgyro.storage.replay.ReplayDAQ`, the same interface a
live acquisition uses, and each channel's range, mean and RMS are reported with the
run's metadata, status, event count and stored results.
"""

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from labgyro.commands import emit_json
from labgyro.commands.progress import ProgressBar
from labgyro.storage.replay import EndOfReplay, ReplayDAQ


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``replay`` subcommand."""
    parser = subparsers.add_parser(
        "replay",
        help="replay a stored run through the DAQ interface and summarise it",
        description=(
            "Replay the samples of a run file through the replay DAQ (as fast as possible, or "
            "in real time with --speed) and print the run's metadata, status, channels with "
            "their range, mean and RMS, events and results."
        ),
    )
    parser.add_argument("file", type=Path, help="the run file (.h5)")
    parser.add_argument(
        "--block-samples", type=int, default=10_000, help="samples per block (default 10000)"
    )
    parser.add_argument(
        "--speed",
        type=float,
        help="replay in real time times this factor (default: as fast as possible)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Replay the run and print the summary."""
    daq = ReplayDAQ(args.file, block_samples=args.block_samples, speed=args.speed)
    try:
        document = _summarise(daq, args.file)
    finally:
        daq.close()
    if args.json:
        emit_json(document)
    else:
        print(_as_text(document))
    return 0


def _summarise(daq: ReplayDAQ, path: Path) -> dict[str, Any]:
    reader = daq.reader
    total = reader.n_samples
    count = 0
    columns = len(daq.channels)
    low, high = np.full(columns, np.inf), np.full(columns, -np.inf)
    sums, squares = np.zeros(columns), np.zeros(columns)
    bar = ProgressBar("replay")
    daq.start()
    blocks = 0
    while True:
        try:
            block = daq.read_block()
        except EndOfReplay:
            break
        data = block.data
        low, high = np.minimum(low, data.min(axis=0)), np.maximum(high, data.max(axis=0))
        sums += data.sum(axis=0)
        squares += np.square(data).sum(axis=0)
        count += block.n_samples
        blocks += 1
        bar.update(count, total)
    daq.stop()
    channels = []
    for k, channel in enumerate(daq.channels):
        channels.append(
            {
                "name": channel.name,
                "unit": channel.unit,
                "sensitivity_v_per_unit": channel.sensitivity,
                "offset_v": channel.offset,
                "minimum": float(low[k]) if count else None,
                "maximum": float(high[k]) if count else None,
                "mean": float(sums[k] / count) if count else None,
                "rms": math.sqrt(squares[k] / count) if count else None,
            }
        )
    metadata = reader.metadata
    return {
        "file": str(path),
        "schema_version": reader.schema_version,
        "labgyro_version": reader.labgyro_version,
        "protocol": metadata.protocol,
        "protocol_parameters": metadata.protocol_parameters,
        "backend": metadata.backend.value,
        "host": metadata.host,
        "seeds": metadata.seeds,
        "operator_notes": metadata.operator_notes,
        "rig_config": metadata.rig_config,
        "start_utc": reader.start_utc,
        "end_utc": reader.end_utc,
        "status": reader.status.value,
        "status_text": reader.status_text(),
        "completed": reader.completed,
        "rate_hz": daq.rate,
        "t0_s": reader.t0_s,
        "samples": count,
        "blocks": blocks,
        "duration_s": count / daq.rate,
        "channels": channels,
        "events": len(reader.events()),
        "results": sorted(reader.results()),
    }


def _as_text(document: dict[str, Any]) -> str:
    lines = [
        f"run file {document['file']} (schema {document['schema_version']}, "
        f"written by labgyro {document['labgyro_version']} on {document['host']})",
        f"protocol {document['protocol']!r} on {document['backend']} backend, "
        f"parameters {document['protocol_parameters']}",
        f"started {document['start_utc']}, ended {document['end_utc'] or '-'}: "
        f"{document['status_text']}",
        f"{document['samples']} samples per channel at {document['rate_hz']:g} Hz "
        f"({document['duration_s']:.6g} s from t0 = {document['t0_s']:g} s), "
        f"replayed in {document['blocks']} blocks",
        "",
        f"{'channel':<16} {'unit':<6} {'minimum':>12} {'maximum':>12} {'mean':>12} {'rms':>12}",
    ]
    for channel in document["channels"]:
        values = [channel[key] for key in ("minimum", "maximum", "mean", "rms")]
        shown = " ".join("-".rjust(12) if v is None else f"{v:>12.6g}" for v in values)
        lines.append(f"{channel['name']:<16} {channel['unit']:<6} {shown}")
    lines += [
        "",
        f"events logged: {document['events']}",
        f"results: {', '.join(document['results']) or 'none'}",
    ]
    if document["operator_notes"]:
        lines.append(f"notes: {document['operator_notes']}")
    return "\n".join(lines)
