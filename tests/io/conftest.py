"""Small simulations built from the examples, for the I/O tests."""

from pathlib import Path

import pytest

from dissipy.config import build_simulation, load_file

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def example_sim():
    """``make(name, *overrides) -> (cfg, sim)`` from ``examples/<name>.toml``."""

    def make(name, *overrides):
        cfg = load_file(ROOT / "examples" / f"{name}.toml", list(overrides))
        return cfg, build_simulation(cfg)

    return make
