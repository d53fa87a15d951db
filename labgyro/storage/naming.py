"""Unique, sortable file names: a new file never replaces an existing one."""

from datetime import UTC, datetime
from pathlib import Path


def new_file(directory: Path, prefix: str, suffix: str = ".h5") -> Path:
    """Create and return an empty file ``prefix-YYYYmmddTHHMMSSZ[-k]suffix`` in ``directory``.

    The name sorts by creation time (UTC); if it is taken, ``-1``, ``-2``, ... is added.
    The file is created exclusively, so two writers cannot get the same name.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    for attempt in range(10_000):
        name = f"{prefix}-{stamp}{f'-{attempt}' if attempt else ''}{suffix}"
        path = directory / name
        try:
            path.touch(exist_ok=False)
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"no free file name for {prefix}-{stamp} in {directory}")
