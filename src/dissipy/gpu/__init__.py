"""The GPU backend (numba-cuda); see docs/gpu.md."""
