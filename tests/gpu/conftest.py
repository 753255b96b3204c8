"""Run the GPU kernels of these tests in numba-cuda's CPU simulator.

``NUMBA_ENABLE_CUDASIM=1`` must be set before :mod:`numba.cuda` is first imported; numba
itself is imported already (the root conftest imports dissipy), so its configuration is
re-read (:func:`numba.config.reload_config`). Only :mod:`numba.cuda` reads that setting: the
CPU kernels of the other test folders are unaffected (and no CPU code path imports
:mod:`numba.cuda`). The variable stays set for the rest of the session; tests that need a
process without the simulator (the PTX compile, the no-GPU error) start a subprocess with it
removed from the environment.

If :mod:`numba.cuda` was imported without the simulator before this file (a test elsewhere
imported it), the kernel tests here fail at once with that reason instead of trying a driver
that is not there.
"""

import os
import sys

import numba
import pytest

_ALREADY = "numba.cuda" in sys.modules
os.environ["NUMBA_ENABLE_CUDASIM"] = "1"
numba.config.reload_config()

from numba import cuda  # noqa: E402  (after the simulator is switched on)

SIMULATOR = bool(cuda.config.ENABLE_CUDASIM)


@pytest.fixture(autouse=True)
def _cuda_simulator(request):
    """Kernel tests need the simulator (``no_simulator`` tests run their own subprocess)."""
    if request.node.get_closest_marker("no_simulator") is None and not SIMULATOR:
        pytest.fail("numba.cuda was imported without NUMBA_ENABLE_CUDASIM=1 before "
                    f"tests/gpu/conftest.py (already imported: {_ALREADY}); run the GPU tests "
                    "on their own: python -m pytest tests/gpu")


def pytest_configure(config):
    config.addinivalue_line("markers", "no_simulator: the test runs a subprocess without the "
                                       "CUDA simulator")


def clean_env():
    """The environment of a subprocess without the simulator (and with this checkout's
    sources first on the path)."""
    env = dict(os.environ)
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    return env
