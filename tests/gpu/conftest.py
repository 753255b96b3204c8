"""Run the GPU kernels of these tests in numba-cuda's CPU simulator.

``NUMBA_ENABLE_CUDASIM=1`` must be set before :mod:`numba.cuda` is first imported; numba
itself is imported already (the root conftest imports dissipy), so its configuration is
re-read (:func:`numba.config.reload_config`), :mod:`numba.cuda` is imported (it keeps the
simulator for the rest of the process: :func:`dissipy.gpu.runtime.simulating` reads the mode
from the loaded module), and the variable and the configuration are then put back as they
were. So nothing else changes for the other test folders: their CPU kernels never read that
setting, and the subprocesses they start do not inherit it. Tests here that need a process
without the simulator (the PTX compile, the no-GPU error) start one with ``gpu_env.clean_env``.

If :mod:`numba.cuda` was imported without the simulator before this file (a test elsewhere
imported it), the kernel tests here fail at once with that reason instead of trying a driver
that is not there.
"""

import importlib
import os
import sys

import numba
import pytest

_ALREADY = "numba.cuda" in sys.modules
_BEFORE = os.environ.get("NUMBA_ENABLE_CUDASIM")
os.environ["NUMBA_ENABLE_CUDASIM"] = "1"
numba.config.reload_config()

importlib.import_module("numba.cuda")  # here, with the simulator on

from dissipy.gpu import runtime  # noqa: E402

if _BEFORE is None:
    del os.environ["NUMBA_ENABLE_CUDASIM"]
else:
    os.environ["NUMBA_ENABLE_CUDASIM"] = _BEFORE
numba.config.reload_config()
SIMULATOR = runtime.simulating()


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
