"""What a run prints and keeps: the compile notice, progress timed after compilation, the
equilibration stage, ``run.log`` and its stage timings."""

import io
from pathlib import Path

import numba as nb
import pytest

from dissipy import kernels
from dissipy.cli.compilation import CompileNotice
from dissipy.cli.progress import BarProgress, LineProgress
from dissipy.config import build_simulation, load_file
from dissipy.io.runlog import RunLog, capture

ROOT = Path(__file__).resolve().parents[2]
GROOT = ROOT / "examples" / "groot_warren.toml"


def _fresh_kernel():
    """A jitted function numba has not compiled in this process (no cache)."""
    @nb.njit
    def twice(x):
        return 2.0 * x
    return twice


def test_compile_notice_says_once_what_is_compiled_and_times_it():
    out = io.StringIO()
    with CompileNotice(out, tick=10.0) as notice:
        assert _fresh_kernel()(1.5) == 3.0
        assert _fresh_kernel()(2.0) == 4.0
    text = out.getvalue()
    assert text.count("compiling the numba kernels") == 1, text
    assert "once per installation" in text
    assert len(notice.compiled) == 2 and notice.compiled[0][0] == "twice"
    assert notice.seconds == pytest.approx(sum(dt for _, dt in notice.compiled))
    assert notice.seconds > 0.0
    assert notice.summary().startswith("compiled 2 kernel(s) in")


def test_compile_notice_prints_nothing_without_compilation():
    f = _fresh_kernel()
    f(1.0)
    out = io.StringIO()
    with CompileNotice(out) as notice:
        f(3.0)  # already compiled for float64
    assert out.getvalue() == "" and notice.summary() == "" and notice.seconds == 0.0


def test_line_progress_restarts_its_clock_after_a_compilation():
    compiled = [0.0]
    out = io.StringIO()
    p = LineProgress(out, parts=4, compile_seconds=lambda: compiled[0])
    p.start(100, 0, 10, "production")
    compiled[0] = 30.0          # a kernel was compiled during the first quarter
    p.update(25)
    p.update(50)
    lines = out.getvalue().splitlines()
    assert lines[0] == "production: step 25/100 (25%) (kernels compiled; speed from here on)"
    assert lines[1].startswith("production: step 50/100 (50%), ") and "s left" in lines[1]
    assert p.first == 25        # the rate counts the steps made after compilation only


def test_bar_progress_restarts_after_a_compilation():
    pytest.importorskip("tqdm")
    compiled = [0.0]
    p = BarProgress(io.StringIO(), compile_seconds=lambda: compiled[0])
    p.start(100, 0, 10, "production")
    p.update(10)
    compiled[0] = 5.0
    p.update(20)
    assert p.bar.initial == 20 and p.bar.n == 20   # the rate is measured from step 20 on
    p.update(30)
    assert p.bar.n == 30
    p.close()


def test_run_log_buffers_until_attached_and_keeps_the_last_state_of_a_line(tmp_path):
    log = RunLog()
    log.feed("before the folder exists\n")
    log.feed("bar 10%\rbar 50%\rbar 100%\n")
    log.attach(tmp_path)
    log.feed("after\n")
    log.feed("unfinished")
    log.close()
    lines = (tmp_path / "run.log").read_text().splitlines()
    assert lines[0].startswith("# dissipy") and "started" in lines[0]
    assert lines[1:] == ["before the folder exists", "bar 100%", "after", "unfinished"]
    again = RunLog()
    again.attach(tmp_path, resumed=True)
    again.feed("resumed\n")
    again.close()
    lines = (tmp_path / "run.log").read_text().splitlines()
    assert len(lines) == 7  # appended: the first run's five lines are kept
    assert lines[1:5] == ["before the folder exists", "bar 100%", "after", "unfinished"]
    assert lines[5].startswith("# dissipy") and "resumed" in lines[5]
    assert lines[6] == "resumed"


def test_capture_tees_stdout_and_stderr(tmp_path, capsys):
    import sys
    with capture(RunLog()) as log:
        print("to stdout")
        print("to stderr", file=sys.stderr)
        log.attach(tmp_path)
    seen = capsys.readouterr()
    assert seen.out == "to stdout\n" and seen.err == "to stderr\n"
    assert (tmp_path / "run.log").read_text().splitlines()[1:] == ["to stdout", "to stderr"]


def test_dissipy_run_writes_run_log_with_stage_timings(cli, tmp_path):
    code, out, err = cli("run", GROOT, "-o", tmp_path / "o", "--set", "run.steps=20")
    assert code == 0, err
    text = (tmp_path / "o" / "run.log").read_text()
    assert "done: 20 steps" in text and "done: 20 steps" in out
    assert "stage timings: set-up" in text and "production" in text and "output" in text
    assert "production: step 20/20" in text
    # --resume appends to the same log
    code, _, err = cli("run", "--resume", tmp_path / "o", "--set", "run.steps=30")
    assert code == 0, err
    text = (tmp_path / "o" / "run.log").read_text()
    assert text.count("# dissipy") == 2 and "resumed" in text and "done: 10 steps" in text


def test_quiet_run_still_logs(cli, tmp_path):
    code, out, err = cli("run", GROOT, "-o", tmp_path / "o", "--set", "run.steps=10", "-q")
    assert code == 0 and out == "" and err == ""
    assert "done: 10 steps" in (tmp_path / "o" / "run.log").read_text()


class _Recorder:
    interval = 5

    def __init__(self):
        self.events = []

    def start(self, total, done, n, label=""):
        self.events.append(("start", total, done, label))

    def update(self, done):
        self.events.append(("update", done))

    def close(self):
        self.events.append(("close",))


def test_equilibration_is_reported_as_a_stage():
    cfg = load_file(GROOT, ["system.fill.equilibrate_steps=12"])
    rec = _Recorder()
    build_simulation(cfg, progress=rec)
    assert rec.events[0] == ("start", 12, 0, "equilibration")
    assert [e[1] for e in rec.events if e[0] == "update"] == [5, 10, 12]
    assert rec.events[-1] == ("close",)
    # the same relaxed state as without progress reporting (the chunks change nothing)
    plain = build_simulation(load_file(GROOT, ["system.fill.equilibrate_steps=12"]))
    reported = build_simulation(cfg, progress=_Recorder())
    assert (plain.state.positions == reported.state.positions).all()


def test_specialised_kernel_must_close_over_threaded():
    def body(x):
        return x

    with pytest.raises(TypeError, match="THREADED"):
        kernels.specialised(body, False)
