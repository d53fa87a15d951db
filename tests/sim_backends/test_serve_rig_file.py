"""Serving a rig file's serial instruments (``labgyro sim serve --rig``), in-process."""

from pathlib import Path

import pytest

from drivers.keysight_33500 import Keysight33500
from drivers.srs_ds345 import DS345
from labgyro.cli import main
from labgyro.errors import InputError
from labgyro.rig_config import load_rig_config
from labgyro.served_rig import serve_rig_file, served_sections

RIGS = Path(__file__).resolve().parents[2] / "protocols" / "rigs"


def test_the_sections_the_file_names_come_first_in_its_order():
    assert served_sections(load_rig_config(RIGS / "simulated.toml")) == ["table", "generator"]
    assert served_sections(load_rig_config(RIGS / "keysight-33500.toml")) == [
        "generator",
        "table",
    ]


def test_a_33500_rig_file_serves_the_33500_with_its_quirks_to_our_driver():
    config = load_rig_config(RIGS / "keysight-33500.toml")
    with serve_rig_file(config, tcp_port=0, speed=None) as rig:
        assert list(rig.addresses) == ["generator", "rate_table"]
        with Keysight33500.open(rig.addresses["generator"]) as generator:
            assert "33511B" in generator.identify()
            generator.sine(10.4, 1.0)
            with rig.lock:
                assert rig.world.generator.frequency == 10.4


def test_the_default_rig_serves_the_ds345_with_the_rig_files_framing():
    with serve_rig_file(load_rig_config(None), tcp_port=0, speed=None) as rig:
        generator = DS345.open(rig.addresses["generator"])
        try:
            assert generator.identify().split(",")[1] == "DS345"
        finally:
            generator.close()


def test_ports_beyond_65535_are_refused_before_anything_is_served():
    served = serve_rig_file(load_rig_config(None), tcp_port=65535, speed=None)
    with pytest.raises(InputError, match="the 2 ports from it must be in 0-65535"):
        served.__enter__()


def test_the_cli_names_a_bad_port_and_exits_2(capsys):
    assert main(["sim", "serve", "--rig", str(RIGS / "keysight-33500.toml"), "--tcp", "65535"]) == 2
    assert "--tcp 65535" in capsys.readouterr().err
