"""Files that are not readable labgyro runs: a clear RunFileError, and one line from the CLI."""

import shutil

import h5py
import pytest

from labgyro import cli
from labgyro.storage.reader import RunReader
from labgyro.storage.schema import RunFileError


def _read_everything(path) -> None:
    with RunReader(path) as reader:
        reader.samples()
        reader.events()
        reader.results()
        reader.status_text()


def _one_line_exit_2(capsys, path) -> str:
    assert cli.main(["replay", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert "Traceback" not in captured.err
    return captured.err


def test_a_text_file_is_not_a_run(tmp_path, capsys):
    path = tmp_path / "notes.h5"
    path.write_text("ring 3: 10.4 Hz\n")
    with pytest.raises(RunFileError, match="is not an HDF5 file"):
        RunReader(path)
    assert "notes.h5' is not an HDF5 file" in _one_line_exit_2(capsys, path)


def test_missing_and_empty_files(tmp_path, capsys):
    with pytest.raises(RunFileError, match="does not exist"):
        RunReader(tmp_path / "absent.h5")
    (tmp_path / "empty.h5").touch()
    with pytest.raises(RunFileError, match="is empty"):
        RunReader(tmp_path / "empty.h5")
    assert "is empty" in _one_line_exit_2(capsys, tmp_path / "empty.h5")


@pytest.mark.parametrize(
    ("attrs", "message"),
    [
        ({}, "not a labgyro run file \\(it has no 'schema' attribute\\)"),
        ({"schema": "labgyro.simulation"}, "is a simulation file of `labgyro simulate`"),
        ({"schema": "nexus.scan"}, "has schema 'nexus.scan', not 'labgyro.run'"),
    ],
)
def test_other_hdf5_files_are_named_for_what_they_are(tmp_path, capsys, attrs, message):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as file:
        file.attrs.update(attrs)
        file["x"] = [1.0, 2.0]
    with pytest.raises(RunFileError, match=message):
        RunReader(path)
    _one_line_exit_2(capsys, path)


def test_a_newer_schema_version_asks_for_a_newer_labgyro(written_run, capsys):
    with h5py.File(written_run.path, "r+") as file:
        file.attrs["schema_version"] = 99
    with pytest.raises(RunFileError, match="has schema version 99, newer than version 1 that"):
        RunReader(written_run.path)
    assert "update labgyro" in _one_line_exit_2(capsys, written_run.path)


def test_a_run_file_without_its_event_log_is_incomplete(written_run):
    with h5py.File(written_run.path, "r+") as file:
        del file["events/records"]
    with pytest.raises(RunFileError, match="lacks events/records: an incomplete run file"):
        RunReader(written_run.path)


@pytest.mark.parametrize("kept", [0.999, 0.6, 0.2, 0.01])
def test_a_truncated_file_is_reported_never_read_as_zeros(written_run, tmp_path, capsys, kept):
    path = tmp_path / "cut.h5"
    whole = written_run.path.read_bytes()
    path.write_bytes(whole[: int(len(whole) * kept)])
    with pytest.raises(RunFileError, match="truncated"):
        _read_everything(path)
    _one_line_exit_2(capsys, path)


def test_a_corrupt_superblock_is_reported(written_run, tmp_path, capsys):
    path = tmp_path / "corrupt.h5"
    shutil.copy(written_run.path, path)
    with path.open("r+b") as stream:
        stream.seek(20)
        stream.write(b"\x5a" * 16)
    with pytest.raises(RunFileError, match=r"corrupt\.h5"):
        _read_everything(path)
    _one_line_exit_2(capsys, path)
