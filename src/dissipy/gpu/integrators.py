"""The registry of GPU step functions: integrator name -> how to advance it on the device.

One line of :data:`ENTRIES` per integrator the GPU path runs: ``(name, "module:function")``,
``name`` the integrator's input name (:data:`dissipy.dynamics.registry.ENTRIES`). The function
is a *builder*, imported when a GPU run of that integrator starts::

    make_step(dev, sim) -> step

``dev`` is the :class:`~dissipy.gpu.engine.DeviceSystem` (state already on the device),
``sim`` the :class:`~dissipy.Simulation` (its integrator's parameters; read-only). The builder
checks what its scheme supports (raising :class:`~dissipy.errors.InputError` with
``param="device"`` otherwise), uploads its parameters and registers its extra per-particle
fields (``dev.add_field``). It returns ``step(dev, thermo)``, which advances the device by one
time step, from ``dev.step`` to ``dev.step + 1``, drawing the noise of level
``dev.noise_step`` (``= dev.step + 1``, set by the engine, as the CPU's
``Simulation.noise_step``); on return ``dev.forces`` are the forces at the new positions (the
CPU's ``state.forces`` between steps). When ``thermo`` is True (the last step before a sync
to the host) its force evaluation must fill the per-particle partial sums ``dev.part``
(:data:`dissipy.gpu.forces.NPART` columns) and set ``dev.virial_has_thermostat``. It may set
the blow-up flags ``dev.bad`` (:mod:`dissipy.gpu.forces`) and must never raise in a kernel.

Integrators not listed here are refused by ``device = "gpu"`` with a clear error.
"""

from importlib import import_module

from ..errors import InputError

#: (integrator input name, "module:builder"); the sweeps and SDPD schemes add their lines
ENTRIES = (
    ("velocity_verlet", "dissipy.gpu.steps:make_verlet_step"),
    ("groot_warren", "dissipy.gpu.steps:make_verlet_step"),
    ("shardlow", "dissipy.gpu.sweeps:make_fd_step"),
    ("peters", "dissipy.gpu.sweeps:make_fd_step"),
    ("dpde_shardlow", "dissipy.gpu.sweeps:make_dpde_step"),
    ("dpde_metropolis", "dissipy.gpu.sweeps:make_dpde_step"),
    ("dpde_ser", "dissipy.gpu.sweeps:make_dpde_step"),
    ("sph", "dissipy.gpu.sdpd:make_step"),
    ("sdpd_shardlow", "dissipy.gpu.sdpd:make_step"),
    ("sdpd_metropolis", "dissipy.gpu.sdpd:make_step"),
    ("sdpd_ser", "dissipy.gpu.sdpd:make_step"),
)


def names() -> tuple:
    """The integrators the GPU path runs, in registry order."""
    return tuple(n for n, _ in ENTRIES)


def builder(name: str):
    """The step builder of integrator ``name``; InputError (``param="device"``) if none."""
    paths = dict(ENTRIES)
    if name not in paths:
        raise InputError(f"device = \"gpu\": the integrator {name!r} has no GPU path; the GPU "
                         f"runs {list(names())}; use device = \"cpu\" for {name!r}",
                         param="device")
    module, attr = paths[name].split(":")
    return getattr(import_module(module), attr)
