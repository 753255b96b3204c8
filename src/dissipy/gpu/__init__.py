"""The GPU backend (numba-cuda): device kernels of the hot loops."""
