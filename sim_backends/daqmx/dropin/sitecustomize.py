"""Start-up hook of a program ``labgyro sim run`` starts: its nidaqmx uses the simulated driver.

``labgyro sim run`` puts this folder first on the child's ``PYTHONPATH``, so Python runs
this module at start-up (``site`` imports ``sitecustomize``). When the child's
environment names the parent's driver (``LABGYRO_SIM_DAQMX``), the first ``import
nidaqmx`` imports the real nidaqmx-python package and then points its interpreter
selection (``nidaqmx.utils._select_interpreter``, used by ``Task``, ``System``,
``Device``) at :class:`sim_backends.daqmx.client.RemoteInterpreter`: the program is
unchanged and talks to the simulated card. A ``sitecustomize`` this one hides (the
system's own) is run as well.
"""

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys


def _run_the_hidden_sitecustomize() -> None:
    here = os.path.dirname(os.path.abspath(__file__))
    rest = [p for p in sys.path if os.path.abspath(p or os.curdir) != here]
    spec = importlib.machinery.PathFinder.find_spec("sitecustomize", rest)
    if spec is not None and spec.loader is not None and spec.origin != os.path.abspath(__file__):
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)


def _point_nidaqmx_at_the_simulator() -> None:
    try:
        import nidaqmx.errors
        import nidaqmx.utils

        from sim_backends.daqmx.client import RemoteInterpreter
    except ImportError as error:
        raise ImportError(
            f"labgyro sim run: {sys.executable} cannot load labgyro's simulated NI-DAQmx "
            f"({error}); run the program with the Python labgyro is installed in"
        ) from error

    def select(grpc_options=None, interpreter=None):
        if interpreter:
            return interpreter
        if grpc_options:
            raise nidaqmx.errors.DaqError(
                "gRPC sessions: not modelled by labgyro's simulated NI-DAQmx device", -209876
            )
        return RemoteInterpreter()

    nidaqmx.utils._select_interpreter = select


class _AfterNidaqmx(importlib.abc.MetaPathFinder):
    """Finds ``nidaqmx`` as usual, and patches it once it is imported."""

    def find_spec(self, name, path, target=None):
        if name != "nidaqmx":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        load = spec.loader.exec_module

        def exec_module(module):
            load(module)
            _point_nidaqmx_at_the_simulator()

        spec.loader.exec_module = exec_module
        return spec


_run_the_hidden_sitecustomize()
if os.environ.get("LABGYRO_SIM_DAQMX"):
    sys.meta_path.insert(0, _AfterNidaqmx())
