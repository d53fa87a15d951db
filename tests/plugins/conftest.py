"""The plug-in tests: lab packages built and installed apart, and inner pytest sessions.

``fixtures/`` holds the packages' sources, a lab's own tests among them: they run in a
session of their own (``test_worked_example.py``), not in this one.
"""

import pytest

collect_ignore = ["fixtures"]


@pytest.fixture(scope="module", autouse=True)
def imported_before_the_inner_sessions():
    """Every module a rig and a run import, imported here first: an inner session of
    pytester forgets the modules it imported, and a C extension cannot load twice."""
    import labgyro.testing.injection
    import labgyro.testing.rigs
    import labgyro.testing.runs
    import labgyro.testing.wire_log  # noqa: F401
    from labgyro.rig import build_rig

    with build_rig():
        pass
