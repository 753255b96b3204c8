"""Will it fit? The memory a run needs, estimated from its input before anything is allocated.

A run's memory grows with its particle count ``N`` and, through the Verlet list, with the
number of neighbours within ``r_cut + skin``::

    bytes ~ N * (BYTES_PER_PARTICLE + 4 * capacity),   capacity = 1.5 rho (2 pi / 3) r_list^3 + 8

``capacity`` is the half list's width the neighbour list allocates (int32 columns);
``BYTES_PER_PARTICLE`` covers the state fields, the cell list, the forces and the integrators'
scratch arrays (measured on the examples: 1.5-1.8 kB per particle for DPD and DPDE at
density 3, r_c = 1, with the kernels loaded). The estimate is compared with the memory this
process may use (the kernel's ``MemAvailable``, or a cgroup's ``memory.max`` when lower) before
the state is built; a run that cannot fit is refused with both figures, naming the keys that
set ``N``. Inputs read from a file (``system.fill.method = "file"``) are not estimated: their
state is read as it is.
"""

import math
import os
from pathlib import Path

from ..errors import ConfigError, Problem
from ..units import UnitSystem

#: bytes per particle besides the neighbour list (state, cells, forces, scratch)
BYTES_PER_PARTICLE = 2048
#: per process: the interpreter, numpy, numba and the loaded kernels
BASE_BYTES = 300 * 2**20
_LATTICE_SITES = {"sc": 1, "bcc": 2, "fcc": 4}


def available_bytes() -> int | None:
    """Memory this process can still get [bytes]: ``MemAvailable`` of ``/proc/meminfo``, or
    the room left under the cgroup (v2) limit when that is smaller; ``None`` when unknown."""
    found = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                found.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    try:
        group = Path("/sys/fs/cgroup")
        limit = (group / "memory.max").read_text().strip()
        if limit != "max":
            used = int((group / "memory.current").read_text().strip())
            found.append(max(int(limit) - used, 0))
    except (OSError, ValueError):
        pass
    if not found:
        try:
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (OSError, ValueError, AttributeError):
            return None
    return min(found)


def _volume(cfg, units) -> float:
    return math.prod(units.to_internal(x, "length") for x in cfg.system.box)


def expected_particles(cfg) -> tuple[int, str, object] | None:
    """``(N, key, value)``: the particle count an input asks for, the key that sets it and its
    value (``None`` for a state read from a file)."""
    s = cfg.system
    units = UnitSystem(cfg.units)
    fluid = getattr(s, "sdpd_fluid", None)
    if fluid is not None:
        spacing = (fluid.particle_mass / fluid.density) ** (1.0 / 3.0)
        n = math.prod(max(round(b / spacing), 1) for b in s.box)
        return n, "system.box", list(s.box)
    fill = s.fill
    method = getattr(fill, "method", None)
    if method == "lattice":
        n = math.prod(int(c) for c in fill.cells) * _LATTICE_SITES[fill.lattice]
        return n, "system.fill.cells", list(fill.cells)
    if method == "random":
        if fill.n is not None:
            return int(fill.n), "system.fill.n", fill.n
        if fill.density is not None and s.box is not None:
            rho = units.to_internal(fill.density, "1/length^3")
            return int(rho * _volume(cfg, units)), "system.box", list(s.box)
    return None


def _list_radius(cfg, units) -> float:
    """Largest pair cut-off (or SDPD smoothing length) plus the skin [internal length]."""
    cuts = []

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if k in ("r_cut", "smoothing_length") and isinstance(v, (int, float)):
                    cuts.append(float(v))
                else:
                    walk(v)
        elif isinstance(node, (list, tuple)):
            for v in node:
                walk(v)

    for section in ("pair", "sdpd", "thermostat", "dpde"):
        part = getattr(cfg, section, None)
        if part is not None and hasattr(part, "model_dump"):
            walk(part.model_dump())
    r = max(cuts) if cuts else 1.0
    return units.to_internal(r, "length") + units.to_internal(cfg.neighbor.skin, "length")


def estimate_bytes(cfg) -> tuple[int, int, str, object] | None:
    """``(bytes, N, key, value)`` a run of ``cfg`` needs (module docstring), or ``None``."""
    found = expected_particles(cfg)
    if found is None:
        return None
    n, key, value = found
    units = UnitSystem(cfg.units)
    rho = n / _volume(cfg, units) if cfg.system.box is not None else 3.0
    capacity = 1.5 * rho * 2.0 * math.pi / 3.0 * _list_radius(cfg, units) ** 3 + 8
    return int(BASE_BYTES + n * (BYTES_PER_PARTICLE + 4 * capacity)), n, key, value


def _size(b: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if b < 1024 or unit == "PiB":
            return f"{b:.3g} {unit}"
        b /= 1024.0
    return f"{b:.3g} PiB"


def check_memory(cfg, available=None) -> None:
    """Refuse (:class:`ConfigError`) an input whose estimated memory exceeds ``available``
    (default: :func:`available_bytes`), before anything is allocated."""
    estimate = estimate_bytes(cfg)
    if estimate is None:
        return
    need, n, key, value = estimate
    have = available_bytes() if available is None else available
    if have is None or need <= have:
        return
    raise ConfigError([Problem(key, (
        f"gives {n:,} particles, which need about {_size(need)} of memory; this machine has "
        f"{_size(have)} available: use a smaller system (fewer particles) or a machine with "
        "more memory"), value)], cfg.source)
