"""Helpers of the GPU tests that start subprocesses."""

import os
import pathlib

SRC = str(pathlib.Path(__file__).resolve().parents[2] / "src")


def clean_env():
    """The environment of a subprocess without the CUDA simulator, this checkout's sources
    first on the path."""
    env = dict(os.environ)
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env
