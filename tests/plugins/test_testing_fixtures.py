"""labgyro's pytest plugin (labgyro.testing): the rig fixtures, their markers and errors.

Most checks run a small test file of the kind a lab writes in an inner pytest session
(pytester), where the plugin is found by its entry point as in any project, and judge
the inner session's reports; the rig they build is judged against the simulated world
and against what ``labgyro`` itself prints.
"""

import json
import subprocess
import sys
import textwrap

import pytest

from labgyro.rig_config import DEFAULT_RIG, load_rig_config
from labgyro.testing.config import simulated_config

pytest_plugins = ["pytester"]


def _reports(recorder, when: str):
    return [r for r in recorder.getreports("pytest_runtest_logreport") if r.when == when]


def _one_line_failure(recorder, when: str) -> str:
    """The one failed report of phase ``when``: its message, which must be one line."""
    (failed,) = [r for r in _reports(recorder, when) if r.failed]
    message = str(failed.longrepr).strip()
    assert "\n" not in message, message
    return message


def test_marker_overrides_reach_the_world_the_closest_marker_winning(pytester):
    pytester.makepyfile(
        """
        import pytest

        pytestmark = pytest.mark.sim_rig(damping_ratio=0.01, seed=7)

        @pytest.mark.sim_rig(
            damping_ratio=0.02,
            operator_response_time="75 s",
            link="tcp",
            point_mass_fraction=0.01,
            generator={"identity": "StanfordResearchSystems,DS345,31415,sim"},
        )
        def test_overridden(sim_rig, truth):
            simulation = sim_rig.config.simulation
            assert sim_rig.world.settings.ring.damping_ratio == 0.02
            assert sim_rig.world.settings.seed == 7  # the module's marker, not overridden
            assert simulation.operator_response_time == 75.0
            assert all(a.startswith("socket://127.0.0.1:") for a in
                       (sim_rig.links["rate_table"].address, sim_rig.links["generator"].address))
            assert "31415" in sim_rig.generator.identify()  # *IDN? answered by the simulator
            assert simulation.generator.max_output == 5.0  # the rig file's, not overridden
            assert truth(0.0)["damping_ratio"] == 0.02
            assert truth(0.0)["mass_anomaly"]["fraction"] == 0.01

        def test_module_marker_only(sim_rig):
            assert sim_rig.world.settings.ring.damping_ratio == 0.01
        """
    )
    pytester.runpytest_inprocess().assert_outcomes(passed=2)


def test_an_unknown_override_key_fails_at_setup_in_one_line_naming_the_known_keys(pytester):
    pytester.makepyfile(
        """
        import pytest

        @pytest.mark.sim_rig(dampin_ratio=0.02)
        def test_misspelt(sim_rig):
            pass

        @pytest.mark.sim_rig(generator={"min_amplitud": "0 V"})
        def test_misspelt_quirk(sim_rig):
            pass
        """
    )
    recorder = pytester.inline_run()
    failures = [str(r.longrepr).strip() for r in _reports(recorder, "setup") if r.failed]
    assert len(failures) == 2 and all("\n" not in f for f in failures), failures
    world, quirk = failures
    assert "unknown key 'dampin_ratio' in [simulation]" in world
    known = world.split("known keys: ")[1].split(", ")
    assert {"damping_ratio", "operator_response_time", "speed", "link", "generator"} <= set(known)
    assert "unknown key 'min_amplitud' in [simulation.generator]" in quirk
    assert "min_amplitude" in quirk.split("known keys:")[1]


def test_a_refused_override_value_fails_at_setup_in_one_line(pytester):
    pytester.makepyfile(
        """
        import pytest

        @pytest.mark.sim_rig(operator_response_time="75 V")
        def test_wrong_unit(sim_rig):
            pass
        """
    )
    message = _one_line_failure(pytester.inline_run(), "setup")
    assert "simulation.operator_response_time" in message


def test_a_module_may_override_sim_rig_config_with_its_own_rig_file(pytester):
    text = DEFAULT_RIG.read_text().replace('ring_frequency = "10.4 Hz"', 'ring_frequency = "12 Hz"')
    (pytester.path / "our-rig.toml").write_text(text)
    pytester.makepyfile(
        """
        import pathlib
        import pytest

        @pytest.fixture
        def sim_rig_config():
            return pathlib.Path(__file__).with_name("our-rig.toml")

        @pytest.mark.sim_rig(damping_ratio=0.004)
        def test_our_rig(sim_rig, truth):
            assert truth(0.0)["calibration_hz"] == 12.0
            assert truth(0.0)["natural_frequencies_hz"][0] == pytest.approx(12.0)
            assert truth(0.0)["damping_ratio"] == 0.004
        """
    )
    pytester.runpytest_inprocess().assert_outcomes(passed=1)


def test_the_rig_is_closed_safe_whatever_the_test_left(pytester):
    pytester.makepyfile(
        """
        import math

        RIGS = []

        def test_leaves_a_mess(sim_rig, faults):
            RIGS.append(sim_rig)
            sim_rig.table.servo_on()
            sim_rig.table.jog(math.radians(30.0))
            sim_rig.generator.sine(10.4, 1.0)
            faults.drop("generator")  # the test ends with the link down
            sim_rig.inhibit.latch("the test pressed STOP")

        def test_the_world_of_the_last_rig_is_safe():
            (rig,) = RIGS
            world = rig.world
            final = world.table._plan[-1]
            assert (final.rate, final.acceleration) == (0.0, 0.0)
            assert world.generator.amplitude == world.generator.limits.min_amplitude
            assert world.shaker.state().mode.value == "off"
            assert not rig.links["generator"].faults.dropped
            assert rig.stop_latched  # the safe state went through the latch
        """
    )
    pytester.runpytest_inprocess().assert_outcomes(passed=2)


def test_a_rig_the_fixture_cannot_make_safe_fails_the_teardown_naming_it(pytester):
    pytester.makepyfile(
        """
        from labgyro.wrappers import unwrapped

        def test_breaks_the_generator_safe_state(sim_rig):
            sim_rig.generator.sine(10.4, 2.0)
            unwrapped(sim_rig.generator).safe_state = lambda: None  # reaches nothing
        """
    )
    message = _one_line_failure(pytester.inline_run(), "teardown")
    assert "sim_rig was not left safe after the test" in message
    assert "generator outputs 2 Vpp" in message


def test_truth_is_what_labgyro_sim_info_prints(sim_rig, truth, tmp_path):
    printed = subprocess.run(
        [sys.executable, "-m", "labgyro", "sim", "info", "--json", "--rate", "180deg/s"],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
    )
    assert truth(3.141592653589793) == json.loads(printed.stdout)


def test_realtime_runs_the_world_at_speed_one_with_the_rig_files_buffer(pytester):
    pytester.makepyfile(
        """
        import dataclasses
        import pytest
        from labgyro.rig_config import load_rig_config
        from sim_backends.world import RealTimeClock

        @pytest.fixture
        def sim_rig_config():
            config = load_rig_config()  # as the GUI tests do: a buffer scaled up 30 times
            return dataclasses.replace(
                config, daq=dataclasses.replace(config.daq, buffer_samples=300_000))

        @pytest.mark.realtime
        def test_real_time(sim_rig):
            assert sim_rig.config.simulation.speed == 1.0
            assert isinstance(sim_rig.world.clock, RealTimeClock)
            assert sim_rig.world.clock.speed == 1.0
            assert sim_rig.config.daq.buffer_samples == 10_000

        def test_virtual_time(sim_rig):
            assert sim_rig.config.simulation.speed == 0.0
            assert sim_rig.config.daq.buffer_samples == 300_000
        """
    )
    pytester.runpytest_inprocess().assert_outcomes(passed=2)
    assert load_rig_config().daq.buffer_samples == 10_000  # the rig file's, the card's


def test_simulated_config_changes_only_the_overridden_keys():
    base = load_rig_config()
    changed = simulated_config(base, damping_ratio=0.02, table={"prompt": "#"})
    assert changed.simulation.damping_ratio == 0.02
    assert changed.simulation.table.prompt == b"#"
    assert changed.simulation.table.terminator == base.simulation.table.terminator
    assert changed.simulation.ring_frequency == base.simulation.ring_frequency
    assert changed.daq == base.daq and changed.limits == base.limits


def test_the_plugin_imports_nothing_heavy_until_a_fixture_asks(tmp_path):
    code = textwrap.dedent(
        """
        import sys
        import labgyro.testing
        heavy = ("numpy", "scipy", "h5py", "serial", "drivers", "sim_backends", "protocols",
                 "labgyro.rig", "labgyro.storage", "PySide6")
        print(sorted(m for m in sys.modules if m.startswith(heavy)))
        """
    )
    loaded = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path
    )
    assert loaded.stdout.strip() == "[]"


HARDWARE_TESTS = """
import pytest

@pytest.mark.hardware
def test_on_the_rig_file(sim_rig):
    assert sim_rig.world is None and sim_rig.backend == "replay"
    assert sim_rig.config.source.endswith("our-hardware.toml")
    assert sim_rig.table.status().servo_on is False  # read from the served 1291BR (TCP)

@pytest.mark.hardware
def test_truth_needs_the_simulated_rig(truth):
    pass
"""


def test_hardware_tests_are_skipped_without_a_rig_file(pytester):
    pytester.makepyfile(HARDWARE_TESTS)
    result = pytester.runpytest_inprocess("-rs")
    result.assert_outcomes(skipped=2)
    result.stdout.fnmatch_lines(["*a hardware test: give the real rig file with --labgyro-rig*"])


@pytest.mark.slow  # about a minute: a recorded run, then a pytest process on the served ports
def test_hardware_tests_run_on_the_rig_file_given(run, tmp_path):
    from sim_backends.serve import serve_rig
    from sim_backends.world import World
    from tests.protocols.test_hardware_rig import hardware_config

    recorded = run("frequency-sweep", rates="0", sweep_time="5", tail="1").run_file
    (tmp_path / "test_on_hardware.py").write_text(HARDWARE_TESTS)
    with serve_rig(World(), tcp_port=0, speed=None) as served:
        addresses = served.addresses
        (tmp_path / "our-hardware.toml").write_text(
            hardware_config(addresses["rate_table"], addresses["generator"], recorded)
        )
        ran = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
             "--labgyro-rig", "our-hardware.toml", "test_on_hardware.py"],
            cwd=tmp_path,
            input="\n" * 4,  # the operator confirms the manual shaker's safe state
            capture_output=True,
            text=True,
            timeout=300,
        )
    assert "1 passed, 1 error" in ran.stdout, ran.stdout + ran.stderr
    assert (
        "the truth fixture needs the simulated rig; this test runs on our-hardware.toml (replay)"
        in ran.stdout
    )
