"""``dissipy warmup``: compiles or loads every kernel group, in-process, and says so.

With a warm numba cache the whole command takes a few seconds (kernels are loaded, tiny
systems run 2-3 steps); from an empty cache it compiles everything, once.
"""

import pytest

from dissipy.workflows import warmup as wu
from dissipy.errors import InputError


def test_warmup_command_quiet_exits_0(cli):
    code, out, err = cli("warmup", "--quiet")
    assert code == 0, err
    assert out == ""


def test_warmup_reports_groups_and_cache(capsys):
    report = wu.warmup(verbose=True, groups=["dpd", "noise"])
    out = capsys.readouterr().out
    assert report["ok"] and report["failed"] == []
    assert list(report["groups"]) == ["dpd", "noise"]
    for name, g in report["groups"].items():
        assert g["seconds"] >= 0.0 and "error" not in g
        assert g["cases"], name
        assert g["compiled"] == sum(g["kernels"]["compiled"].values())
        assert g["loaded"] == sum(g["kernels"]["loaded"].values())
        assert name in out
    assert "shardlow strang" in report["groups"]["dpd"]["cases"]
    assert report["compiled"] + report["loaded"] == sum(
        g["compiled"] + g["loaded"] for g in report["groups"].values())
    assert report["cache_paths"] and report["cache_common"] in out
    if report["cache_dir"]:
        assert report["cache_dir"] in out
    # every kernel the group needs is now in memory: a second pass compiles and loads nothing
    again = wu.warmup(verbose=False, groups=["dpd"])
    assert again["compiled"] == 0 and again["loaded"] == 0


def test_warmup_covers_every_group():
    assert set(wu.GROUPS) == {"dpd", "pair_styles", "dpde", "molecules", "neighbor", "shock",
                              "sdpd", "threads", "run", "noise"}


def test_warmup_threads_group_compiles_every_threaded_twin():
    from dissipy import kernels
    from dissipy.forces import ser
    from dissipy.neighbor import verlet

    report = wu.warmup(verbose=False, groups=["threads"])
    assert report["ok"], report["failed"]
    threaded = {k.py_func.__name__ for k in kernels.BUILT
                if k.targetoptions.get("parallel") and k.signatures}
    assert {"pair_forces_kernel", "pair_forces_dpde_kernel", "fd_sweep_kernel",
            "dpde_sweep_kernel"} <= threaded
    assert ser.ser_step_parallel_kernel.signatures
    # the specialised kernels are counted under names that carry their constants
    names = list(wu._dispatchers())
    assert any(n.startswith("forces.driver.pair_forces_kernel(") and "threaded=True" in n
               for n in names), names
    # the group leaves the thread selection as it found it
    assert verlet.NeighborList.threaded.__name__ == "threaded"


def test_warmup_in_parallel_processes_reports_every_group():
    report = wu.warmup(verbose=False, groups=["dpd", "noise"], jobs=2)
    assert report["ok"], report["failed"]
    assert sorted(report["groups"]) == ["dpd", "noise"]
    assert all(g["cases"] for g in report["groups"].values())


def test_warmup_unknown_group():
    with pytest.raises(InputError, match="unknown group"):
        wu.warmup(verbose=False, groups=["nope"])


def test_help_lists_warmup(cli):
    code, out, _ = cli("--help")
    assert code == 0
    assert "warmup" in out
    code, out, _ = cli("warmup", "--help")
    assert code == 0 and "--quiet" in out
