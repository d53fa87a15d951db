"""Security hygiene (issue 11, item 4).

- The simulator servers listen on 127.0.0.1 or a pseudo-terminal, never on every interface.
- No pickle, eval, exec, marshal, shelve, unsafe YAML, shell=True, allow_pickle or
  object-dtype loading anywhere in the shipped packages: file and network data are data.
- The rig configuration is read with the standard library's tomllib (data only).
"""

import ast
import inspect
import re
import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

import labgyro.rig_config
from sim_backends.aerosmith_sim import AerosmithSimulator
from sim_backends.serve import TcpServer, serve_rig
from sim_backends.world import World

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("labgyro", "drivers", "sim_backends", "protocols")

#: Text that must not appear in the shipped sources (a regular expression each, and why).
FORBIDDEN = {
    r"\bpickle\b|\bcPickle\b|\bdill\b|\bcloudpickle\b": "pickle runs code when it loads",
    r"(?<![\w.])eval\s*\(": "eval of text",
    r"(?<![\w.])exec\s*\(": "exec of text",
    r"\bmarshal\b": "marshal loads code objects",
    r"\bshelve\b": "shelve is pickle",
    r"yaml\.(?:unsafe_)?load\s*\(|yaml\.full_load|yaml\.Loader\b": "YAML that builds objects",
    r"shell\s*=\s*True": "a shell parses the command",
    r"allow_pickle\s*=\s*True": "numpy loading pickled objects",
    r"dtype\s*=\s*(?:object\b|[\"']O[\"'])|np\.object_|h5py\.vlen_dtype\(\s*object": (
        "object arrays: h5py and numpy may unpickle them"
    ),
    r"\b__import__\s*\(|importlib\.import_module\s*\(": "import of a name taken from data",
    r"\bos\.system\s*\(|\bos\.popen\s*\(": "a shell parses the command",
}

#: (package-relative path, the regular expression of FORBIDDEN, why it is acceptable).
ALLOWED = [
    (
        "labgyro/cli.py",
        r"\b__import__\s*\(|importlib\.import_module\s*\(",
        "`labgyro --version` imports the four names of PACKAGES, constants of the code",
    ),
    (
        "labgyro/commands/bench.py",
        r"\b__import__\s*\(|importlib\.import_module\s*\(",
        "imports a module of the constant TARGETS table; argparse's choices= limit the key",
    ),
    (
        "labgyro/instruments/__init__.py",
        r"\b__import__\s*\(|importlib\.import_module\s*\(",
        "the registry imports the modules of its own package, named by pkgutil from its folder",
    ),
    (
        "labgyro/storage/export.py",
        r"dtype\s*=\s*(?:object\b|[\"']O[\"'])|np\.object_|h5py\.vlen_dtype\(\s*object",
        "a MATLAB cell array of the run's own text, built in memory for scipy.io.savemat to "
        "write (savemat does not pickle); nothing is loaded from it",
    ),
]


def _sources() -> list[Path]:
    return sorted(path for package in PACKAGES for path in (ROOT / package).rglob("*.py"))


def _syntax_nodes() -> Iterator[tuple[Path, ast.AST]]:
    """Every node of every source's syntax tree, with its file."""
    for path in _sources():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            yield path, node


def _hits() -> list[tuple[str, int, str, str]]:
    found = []
    for path in _sources():
        relative = path.relative_to(ROOT).as_posix()
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            for pattern, why in FORBIDDEN.items():
                if re.search(pattern, line) and not any(
                    relative == file and pattern == allowed for file, allowed, _ in ALLOWED
                ):
                    found.append((relative, number, line.strip(), why))
    return found


def test_the_scan_reads_every_shipped_package():
    sources = _sources()
    assert len(sources) > 50
    assert {path.relative_to(ROOT).parts[0] for path in sources} == set(PACKAGES)


def test_no_pickle_eval_exec_or_unsafe_loading_in_the_sources():
    hits = _hits()
    assert not hits, "\n".join(f"{file}:{line}: {text}  ({why})" for file, line, text, why in hits)


def test_every_allowed_exception_is_still_needed():
    for file, pattern, _why in ALLOWED:
        text = (ROOT / file).read_text(encoding="utf-8")
        assert re.search(pattern, text), f"{file} no longer needs its exception for {pattern}"


def test_no_call_of_eval_exec_compile_or_pickle_by_the_syntax_tree():
    """The same, by the parsed code, so that no spelling slips past the text scan."""
    calls = []
    for path, node in _syntax_nodes():
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("eval", "exec", "compile", "__import__")
        ):
            calls.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.func.id}()")
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [alias.name for alias in node.names]
            module = getattr(node, "module", None) or ""
            for name in [module, *names]:
                if name.split(".")[0] in ("pickle", "marshal", "shelve", "dill", "yaml"):
                    calls.append(f"{path.relative_to(ROOT)}:{node.lineno} import {name}")
        if (
            isinstance(node, ast.keyword)
            and node.arg in ("shell", "allow_pickle")
            and isinstance(node.value, ast.Constant)
            and node.value.value is True
        ):
            calls.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.arg}=True")
    assert not calls, "\n".join(calls)


def test_subprocesses_get_an_argument_list_never_a_command_line():
    """Every subprocess call passes a list (no shell, nothing parsed): the docs' figure
    recipes, and `sim run`'s child (the user's own argument list, as typed after --)."""
    calls = []
    for path, node in _syntax_nodes():
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and isinstance(node.func.value, ast.Name)
            and node.func.value.id == "subprocess"
        ):
            calls.append((path.relative_to(ROOT).as_posix(), node))
    assert [file for file, _ in calls] == ["labgyro/commands/sim_run.py", "labgyro/docs/figures.py"]
    for _, node in calls:
        assert isinstance(node.args[0], ast.List)  # [sys.executable, "-m", "labgyro", ...]
        assert not any(keyword.arg == "shell" for keyword in node.keywords)


def test_the_rig_configuration_is_parsed_with_tomllib():
    source = inspect.getsource(labgyro.rig_config)
    assert "import tomllib" in source and "tomllib.loads(" in source
    assert "import toml\n" not in source and "yaml" not in source
    tree = ast.parse(source)
    imported = {
        alias.name.split(".")[0]
        for node in ast.walk(tree)
        if isinstance(node, ast.Import | ast.ImportFrom)
        for alias in node.names
    } | {
        node.module.split(".")[0]
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module
    }
    assert "tomllib" in imported
    assert not imported & {"toml", "tomli", "yaml", "json5", "configparser", "pickle"}


def test_a_tcp_server_listens_on_127_0_0_1_only():
    server = TcpServer("rate_table", AerosmithSimulator(World()), threading.RLock(), port=0)
    try:
        host, port = server._listener.getsockname()[:2]
        assert host == "127.0.0.1"
        assert server.address == f"socket://127.0.0.1:{port}"
        assert server._listener.family == socket.AF_INET
    finally:
        server.stop()


def _addresses_of_other_interfaces() -> list[str]:
    """IPv4 addresses of this host other than loopback (may be none in a sandbox)."""
    found = set()
    try:
        for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET):
            found.add(info[4][0])
    except OSError:
        pass
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.connect(("192.0.2.1", 9))  # no packet is sent for UDP connect
            found.add(probe.getsockname()[0])
    except OSError:
        pass
    return sorted(address for address in found if not address.startswith("127."))


@pytest.mark.parametrize("tcp_port", [0, None])
def test_serve_rig_binds_loopback_or_pseudo_terminals_never_every_interface(tcp_port):
    with serve_rig(World(), tcp_port=tcp_port, speed=None) as rig:
        for name, link in rig.links.items():
            if tcp_port is None:
                assert link.address.startswith("/dev/"), (name, link.address)
                assert not hasattr(link, "_listener")
                continue
            host, port = link._listener.getsockname()[:2]
            assert host == "127.0.0.1" and host != "0.0.0.0", (name, host)
            assert link.address == f"socket://127.0.0.1:{port}"
            for address in _addresses_of_other_interfaces():
                with socket.socket() as client:
                    client.settimeout(0.5)
                    assert client.connect_ex((address, port)) != 0, (name, address, port)


def test_the_servers_source_names_no_wildcard_address():
    source = inspect.getsource(inspect.getmodule(TcpServer))
    assert "0.0.0.0" not in source and "INADDR_ANY" not in source
    assert re.search(r"create_server\(\(\"127\.0\.0\.1\"", source)
    assert "bind(" not in source or "127.0.0.1" in source
