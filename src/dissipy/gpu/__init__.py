"""The GPU backend (numba-cuda): the hot loops of a run on one NVIDIA GPU.

Selected by ``run.device = "gpu"`` in the input, ``dissipy run --device gpu`` or
``Simulation(..., device="gpu")``. Nothing here imports :mod:`numba.cuda` at import time:
:mod:`dissipy.gpu.runtime` imports it when a GPU run starts (a CPU run never loads it).

Modules: :mod:`.runtime` (lazy import, detection, the error when no GPU is usable),
:mod:`.cells` (the device cell list), :mod:`.forces` (the pair-force loop), :mod:`.steps`
(kick, drift, wrap), :mod:`.engine` (:class:`~dissipy.gpu.engine.DeviceSystem`, the state on
the device), :mod:`.integrators` (integrator name -> GPU step function). Kernel modules
define ``ptx_cases()`` (tests/gpu/test_ptx.py compiles them to PTX without a GPU).
See docs/gpu.md.
"""
