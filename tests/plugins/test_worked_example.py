"""The developer guide's worked example, and the issue's first test, run as a lab runs them.

``fixtures/labgyro_resonance_lab`` is a lab's own package (manuals/developer-guide.md,
"Testing your own protocols and instruments"): a plug-in protocol and its tests, which
use only labgyro's pytest plugin. It is built into a wheel from its own pyproject.toml,
pip-installed into a folder of its own, and its tests run by pytest in a subprocess in a
folder outside the repository, where no conftest or ini file of labgyro's is in reach:
the fixtures come through the plugin's entry point alone.
"""

import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LAB = Path(__file__).parent / "fixtures" / "labgyro_resonance_lab"
#: The issue's "done when" test, as written.
FIRST_TEST = """\
def test_sweep(run, truth):
    r = run("frequency-sweep", rates="0")
    assert r.status == "complete"
    assert abs(r.results["natural_frequency_hz"][0] - truth(0.0)["natural_frequencies_hz"][0]) < 0.05
"""  # noqa: E501 (the issue's line, as written)


def _pytest(folder: Path, python: Path, site: Path | None = None) -> subprocess.CompletedProcess:
    """Plain pytest in ``folder`` (the interpreter's ``pytest`` script), ``site`` on the path."""
    env = {key: value for key, value in os.environ.items() if not key.startswith("PYTEST")}
    env.pop("PYTHONPATH", None)
    if site is not None:
        env["PYTHONPATH"] = str(site)
    env["QT_QPA_PLATFORM"] = "offscreen"
    return subprocess.run(
        [str(python.parent / "pytest"), "-q", "-p", "no:cacheprovider"],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
    )


def test_the_lab_package_builds_installs_and_its_tests_pass_on_the_plugin(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir",
         str(wheels), str(LAB)],
        check=True,
    )
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
         "--disable-pip-version-check", "--target", str(site), *map(str, wheels.glob("*.whl"))],
        check=True,
    )
    checkout = tmp_path / "checkout"
    shutil.copytree(LAB / "tests", checkout / "tests")
    ran = _pytest(checkout, Path(sys.executable), site)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert "4 passed" in ran.stdout, ran.stdout


def test_the_issues_first_test_passes_with_plain_pytest_in_a_folder_of_its_own(tmp_path):
    (tmp_path / "test_sweep.py").write_text(FIRST_TEST)
    ran = _pytest(tmp_path, Path(sys.executable))
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert "1 passed" in ran.stdout, ran.stdout


@pytest.mark.slow
def test_the_issues_first_test_passes_after_pip_install_into_a_fresh_venv(tmp_path):
    """A new user: a fresh virtual environment, ``pip install`` of the repository (not
    editable) and of pytest, then ``pytest`` in an empty folder holding the one file."""
    environment = tmp_path / "venv"
    venv.create(environment, with_pip=True)
    python = environment / ("Scripts" if os.name == "nt" else "bin") / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
         str(ROOT), "pytest"],
        check=True,
        timeout=1800,
    )
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "test_sweep.py").write_text(FIRST_TEST)
    ran = _pytest(folder, python)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert "1 passed" in ran.stdout, ran.stdout
