"""The messages between ``labgyro sim run`` and its child: data only, JSON and array bytes.

A message is one frame of a ``multiprocessing.connection`` (``send_bytes``: length-
prefixed bytes, no object serialisation): a 4-byte length, JSON (strings, numbers,
booleans, None, lists) in which each NumPy array is ``{"array": k, "dtype": ...,
"shape": ...}``, then the arrays' bytes in that order. One frame a message, so that a
small write never waits for the acknowledgement of another (Nagle's algorithm). Tuples
arrive as lists; numbers keep every digit (JSON floats are Python's repr).
"""

import json
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

#: The array element types a message may carry (those of DAQmx's reads and writes).
DTYPES = ("float64", "int16", "int32", "uint8", "uint16", "uint32", "bool")


def send(connection: Connection, message: Any) -> None:
    """Send ``message`` (JSON data and NumPy arrays) in one frame."""
    arrays: list[np.ndarray] = []
    header = json.dumps(_encoded(message, arrays), default=_number).encode("utf-8")
    body = b"".join(np.ascontiguousarray(array).tobytes() for array in arrays)
    connection.send_bytes(len(header).to_bytes(4, "big") + header + body)


def receive(connection: Connection) -> Any:
    """The next message; ValueError for a malformed one."""
    frame = connection.recv_bytes()
    size = int.from_bytes(frame[:4], "big")
    message = json.loads(frame[4 : 4 + size].decode("utf-8"))
    data = memoryview(frame)[4 + size :]
    decoded, used = _decoded(message, data, 0)
    if used != len(data):
        raise ValueError(f"malformed message: {len(data) - used} bytes after its arrays")
    return decoded


def _encoded(value: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(value, np.ndarray):
        if value.dtype.name not in DTYPES:
            raise ValueError(f"arrays of {value.dtype} are not sent")
        arrays.append(value)
        return {"array": len(arrays) - 1, "dtype": value.dtype.name, "shape": list(value.shape)}
    if isinstance(value, list | tuple):
        return [_encoded(item, arrays) for item in value]
    return value


def _decoded(value: Any, data: memoryview, used: int) -> tuple[Any, int]:
    if isinstance(value, dict):
        if set(value) != {"array", "dtype", "shape"} or value["dtype"] not in DTYPES:
            raise ValueError(f"malformed message part {value!r}")
        dtype, shape = np.dtype(value["dtype"]), [int(n) for n in value["shape"]]
        size = dtype.itemsize * int(np.prod(shape))
        if used + size > len(data):
            raise ValueError("malformed message: an array is cut short")
        array = np.frombuffer(data[used : used + size], dtype=dtype).reshape(shape).copy()
        return array, used + size
    if isinstance(value, list):
        items = []
        for item in value:
            decoded, used = _decoded(item, data, used)
            items.append(decoded)
        return items, used
    return value, used


def _number(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not sent")
