"""No module of ``sim_backends`` imports a POSIX-only module at module level (issue 29): the
serving code imports on a system without ``pty``, ``tty``, ``termios`` or ``fcntl`` (the rig
PC runs Windows) and serves TCP there; the pseudo-terminal server imports ``tty`` when used."""

import ast
import subprocess
import sys
from pathlib import Path

POSIX_ONLY = ("pty", "tty", "termios", "fcntl")
PACKAGE = Path(__file__).resolve().parents[2] / "sim_backends"

#: A fresh interpreter where the POSIX-only modules cannot be imported, as on Windows.
WITHOUT_POSIX = f"""
import importlib.abc, sys
BLOCKED = {POSIX_ONLY!r}
class Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"{{name}} is POSIX-only (blocked by the test)")
        return None
for name in BLOCKED:
    sys.modules.pop(name, None)
sys.meta_path.insert(0, Refuse())
import sim_backends.serve as serve
from sim_backends.world import World
with serve.serve_rig(World(), tcp_port=0, speed=None) as rig:
    assert set(rig.addresses) == {{"rate_table", "generator"}}
try:
    import tty
except ImportError:
    print("served without", ", ".join(BLOCKED))
"""


def test_the_serving_code_imports_and_serves_tcp_without_posix_only_modules():
    done = subprocess.run(
        [sys.executable, "-c", WITHOUT_POSIX], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "served without pty, tty, termios, fcntl"


def test_no_module_of_sim_backends_imports_one_at_module_level():
    found = []
    for path in sorted(PACKAGE.glob("*.py")):
        for node in ast.parse(path.read_text(encoding="utf-8")).body:  # module level only
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            found += [f"{path.name}: {n}" for n in names if n.split(".")[0] in POSIX_ONLY]
    assert not found, found
