"""Counter-based random numbers (Philox4x32-10, Salmon et al. 2011).

See :mod:`dissipy.random.philox` for the counter/key convention shared by every
stochastic kernel in dissipy, and :mod:`dissipy.random.reference` for a slow pure-Python
reference used by the tests.
"""

from dissipy._numba_setup import ensure_numba_cache_dir

ensure_numba_cache_dir()

from dissipy.random.philox import (  # noqa: E402
    MAX_TAG,
    STREAM_CONDUCTION,
    STREAM_DPD_FORCE,
    STREAM_DPDE_ACCEPT,
    STREAM_DPDE_COND,
    STREAM_DPDE_MECH,
    STREAM_INIT,
    STREAM_LANGEVIN,
    STREAM_METROPOLIS,
    STREAM_PETERS,
    STREAM_SER,
    STREAM_SHARDLOW,
    pair_counter_key,
    pair_noise,
    pair_noise_array,
    pair_noise_scalar,
    pair_normals,
    pair_uniforms,
    particle_counter_key,
    particle_noise,
    particle_noise_array,
    particle_normals,
    particle_uniforms,
    philox4x32_10,
    uint32_to_open_unit,
)

__all__ = [
    "MAX_TAG",
    "STREAM_CONDUCTION",
    "STREAM_DPD_FORCE",
    "STREAM_DPDE_ACCEPT",
    "STREAM_DPDE_COND",
    "STREAM_DPDE_MECH",
    "STREAM_INIT",
    "STREAM_LANGEVIN",
    "STREAM_METROPOLIS",
    "STREAM_PETERS",
    "STREAM_SER",
    "STREAM_SHARDLOW",
    "pair_counter_key",
    "pair_noise",
    "pair_noise_array",
    "pair_noise_scalar",
    "pair_normals",
    "pair_uniforms",
    "particle_counter_key",
    "particle_noise",
    "particle_noise_array",
    "particle_normals",
    "particle_uniforms",
    "philox4x32_10",
    "uint32_to_open_unit",
]
