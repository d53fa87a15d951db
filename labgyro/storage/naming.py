"""Unique, sortable file names: a new file never replaces an existing one."""

from datetime import UTC, datetime
from pathlib import Path


def new_file(directory: Path, prefix: str, suffix: str = ".h5") -> Path:
    """Create and return an empty file ``prefix-YYYYmmddTHHMMSSZ-NNN<suffix>`` in ``directory``.

    NNN counts the files started in the same second (000, 001, ...), so names sort in the
    order the files were created (UTC). The file is created exclusively, so two writers
    cannot get the same name.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    for counter in range(1000):
        path = directory / f"{prefix}-{stamp}-{counter:03d}{suffix}"
        try:
            path.touch(exist_ok=False)
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"more than 1000 files named {prefix}-{stamp}-NNN in {directory}")
