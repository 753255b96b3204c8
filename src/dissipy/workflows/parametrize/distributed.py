"""How the parametrization chain shares its work among the processes of ``mpiexec -n P``.

Every rank runs the chain's Python code (:func:`dissipy.workflows.parametrize.chain.run_chain`)
with the same communicator ``comm``; ``comm=None`` is one process, as without MPI. The work
is shared in three ways, each giving the values of one process bit for bit:

* **rank 0, value broadcast** (:func:`root`): the fine-grained force-matching run, the
  force matching, every relaxation fit, reading the check runs' thermo and every file.
* **one replica per process** (:func:`replicas` with ``distributed=False``): the
  fine-grained replicas (molecular topologies do not run distributed) and the DPDE runs whose
  box is too small to cut (:func:`decomposes`): replica ``k`` runs on rank ``k mod P`` as
  one process runs it, and every rank receives all of them in replica order.
* **every run on all processes** (``distributed=True``): the DPDE runs whose box can be cut
  over ``P`` ranks run one after another, each on every rank
  (:class:`dissipy.parallel.Domain`), as ``dissipy run`` does under ``mpiexec``.

An exception in :func:`root` or in one rank's replica is sent to every rank and raised on
each, so that all ranks take the same path (the kappa stage catches a failed fit the same
way everywhere) and end together; its attribute :data:`ORIGIN` is the rank it came from
(``dissipy parametrize`` names it in its one message). A failure inside a distributed run
is every rank's at once (the runs reduce their checks over the ranks), or else ends the
whole job (:func:`dissipy.cli.main._guarded`).
"""

import pickle

from ...errors import InputError
from ...parallel.comm import portable_exception

#: the attribute of an exception raised on every rank that names the rank it came from
ORIGIN = "dissipy_rank"


def root(comm, fn):
    """``fn()`` on rank 0 of ``comm``; its value on every rank, or its exception raised on
    every rank. Plain ``fn()`` without a communicator."""
    if comm is None:
        return fn()
    from ...runner_mpi import on_root  # lazy: MPI runs only

    try:
        return on_root(comm, fn)
    except BaseException as exc:  # noqa: BLE001 - the same on every rank, re-raised
        _mark(exc, 0)
        raise


def _mark(exc, rank: int) -> None:
    try:
        setattr(exc, ORIGIN, getattr(exc, ORIGIN, rank))
    except AttributeError:  # an exception without a __dict__: its origin stays unnamed
        pass


def each(comm, fn) -> list:
    """``fn()`` on every rank; the list of the ranks' values on every rank, or the exception
    of the lowest rank that raised, raised on every rank."""
    if comm is None:
        return [fn()]
    value, payload = None, None
    try:
        value = fn()
    except BaseException as exc:  # noqa: BLE001 - handed to every rank
        payload = portable_exception(exc)
    got = comm.allgather((payload, None if payload is not None else value))
    for q, (p, _) in enumerate(got):
        if p is not None:
            exc = pickle.loads(p)
            _mark(exc, q)
            raise exc
    return [v for _, v in got]


def replicas(comm, make, count: int, seed0: int, distributed: bool) -> list:
    """``[make(seed0 + 1000 r, c) for r in range(count)]`` (module docstring).

    ``make(seed, c)`` runs one replica on the communicator ``c``: ``comm`` when
    ``distributed`` (every replica on every rank, one after another), None otherwise
    (replica ``r`` on rank ``r mod P`` alone).
    """
    seeds = [seed0 + 1000 * r for r in range(count)]
    if comm is None or distributed:
        return [make(seed, comm) for seed in seeds]
    size, rank = comm.size, comm.rank
    parts = each(comm, lambda: [make(seed, None) for k, seed in enumerate(seeds)
                                if k % size == rank])
    return [parts[k % size][k // size] for k in range(count)]


def decomposes(comm, build) -> tuple:
    """``(True, "")`` when the simulation ``build(domain)`` accepts a domain of ``comm``
    (its box holds enough cells to be cut over the ranks), else ``(False, why)``; the same
    answer on every rank (the test is the same arithmetic everywhere)."""
    if comm is None:
        return False, "one process"
    from ...parallel import Domain  # lazy: MPI runs only

    why = ""
    try:
        build(Domain(comm))
    except InputError as exc:
        why = str(exc)
    whys = comm.allgather(why)  # rank 0's reason where any rank refused
    refused = [w for w in whys if w]
    return (False, refused[0]) if refused else (True, "")
