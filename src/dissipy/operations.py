"""What :meth:`Simulation.run <dissipy.Simulation.run>` does after each step besides the
dynamics: callbacks and writers, each acting at the steps its trigger selects (HOOMD-blue's
operations and triggers).

::

    import dissipy.io
    from dissipy.triggers import Periodic
    sim.operations.writers.append(dissipy.io.ThermoWriter("thermo.csv", trigger=Periodic(100)))
    sim.add_callback(lambda s: print(s.step, s.thermo()["T_kin"]), Periodic(500))
    sim.run(10_000)
    sim.operations.close()          # complete and close the writers' files

After each step, the callbacks run first (in order; they may change the state, like HOOMD's
updaters), then every writer whose trigger fires at the new step writes. A writer opens its
file on its first write (or call its ``open`` first).
"""

from .triggers import Periodic, as_trigger
from .errors import InputError


class Callback:
    """``fn(sim)`` called after the steps where ``trigger`` fires."""
    def __init__(self, fn, trigger):
        if not callable(fn):
            raise InputError(f"callback: {fn!r} is not callable (expected fn(sim))")
        self.fn = fn
        self.trigger = as_trigger(trigger, "callback trigger")

    def __call__(self, sim):
        if self.trigger(sim.step):
            self.fn(sim)

    def __repr__(self) -> str:
        return f"Callback({self.fn!r}, {self.trigger!r})"


class Operations:
    """The operations attached to a simulation.

    Attributes
    ----------
    callbacks : list
        Called as ``cb(sim)`` after every step (a :class:`Callback` acts only when its
        trigger fires); the same list as ``Simulation.callbacks``.
    writers : list of dissipy.io.Writer
        Each writes ``writer.write(sim)`` after the steps where ``writer.trigger`` fires.
    """

    def __init__(self, callbacks=None):
        self.callbacks = [] if callbacks is None else callbacks
        self.writers = []

    def add_callback(self, fn, trigger=None):
        """Call ``fn(sim)`` after every step, or at the steps ``trigger`` (a
        :class:`~dissipy.triggers.Trigger` or a period in steps) selects; returns the entry
        appended to :attr:`callbacks` (remove it from there to stop it)."""
        entry = Callback(fn, Periodic(1) if trigger is None else trigger)
        if trigger is None:
            entry = fn  # every step: the plain function, as in Simulation.callbacks
        self.callbacks.append(entry)
        return entry

    def add_writer(self, writer):
        """Attach ``writer`` (a :class:`dissipy.io.Writer`); returns it."""
        if not (callable(getattr(writer, "write", None)) and hasattr(writer, "trigger")):
            raise InputError(f"writer: {writer!r} is not a dissipy.io.Writer (it needs "
                             "write(sim) and a trigger)")
        self.writers.append(writer)
        return writer

    def write_due(self, sim):
        """Write with every writer whose trigger fires at ``sim.step`` (after the
        callbacks)."""
        step = sim.step
        for w in self.writers:
            if w.trigger(step):
                w.write(sim)

    def close(self):
        """Complete (``flush``) and close every writer's files."""
        for w in self.writers:
            if getattr(w, "is_open", True):
                if hasattr(w, "flush"):
                    w.flush()
                if hasattr(w, "close"):
                    w.close()
