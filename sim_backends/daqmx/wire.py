"""The messages between ``labgyro sim run`` and its child: data only, JSON and array bytes.

A message is JSON (strings, numbers, booleans, None, lists) in one frame of a
``multiprocessing.connection`` (``send_bytes``: length-prefixed bytes, no object
serialisation), each NumPy array in it replaced by ``{"array": k, "dtype": ..., "shape":
...}`` and its bytes in the k-th frame after it. Tuples arrive as lists; numbers keep
every digit (JSON floats are Python's repr).
"""

import json
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

#: The array element types a message may carry (those of DAQmx's reads and writes).
DTYPES = ("float64", "int16", "int32", "uint8", "uint16", "uint32", "bool")


def send(connection: Connection, message: Any) -> None:
    """Send ``message`` (JSON data and NumPy arrays)."""
    arrays: list[np.ndarray] = []
    header = json.dumps(_encoded(message, arrays), default=_number).encode("utf-8")
    connection.send_bytes(header)
    for array in arrays:
        connection.send_bytes(np.ascontiguousarray(array).tobytes())


def receive(connection: Connection) -> Any:
    """The next message; ValueError for a malformed one."""
    message = json.loads(connection.recv_bytes().decode("utf-8"))
    return _decoded(message, connection)


def _encoded(value: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype.name not in DTYPES:
            raise ValueError(f"arrays of {value.dtype} are not sent")
        arrays.append(value)
        return {"array": len(arrays) - 1, "dtype": value.dtype.name, "shape": list(value.shape)}
    if isinstance(value, list | tuple):
        return [_encoded(item, arrays) for item in value]
    return value


def _decoded(value: Any, connection: Connection) -> Any:
    if isinstance(value, dict):
        if set(value) != {"array", "dtype", "shape"} or value["dtype"] not in DTYPES:
            raise ValueError(f"malformed message part {value!r}")
        data = np.frombuffer(connection.recv_bytes(), dtype=value["dtype"])
        return data.reshape(value["shape"]).copy()
    if isinstance(value, list):
        return [_decoded(item, connection) for item in value]
    return value


def _number(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not sent")
