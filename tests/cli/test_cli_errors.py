"""Bad inputs: one-screen errors naming the key, exit code 2, nothing written over old results."""

import pytest

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))

GROOT = [p for p in EXAMPLES if p.stem == "groot_warren"][0]

# (what, extra --set overrides or None, text written instead of the example, expected text)
BAD = [
    ("wrong type", ["dynamics.timestep='fast'"], None, "dynamics.timestep = 'fast'"),
    ("unknown key", ["dynamics.timestpe=0.01"], None, "dynamics.timestpe"),
    ("negative timestep", ["dynamics.timestep=-0.04"], None, "must be > 0"),
    ("missing pair", ['system.types=["A", "B"]'], None, "no parameters for type pair(s) A-B"),
    ("unknown integrator", ["dynamics.integrator=leapfrog"], None, "dynamics.integrator"),
    ("unknown pair style", ["pair.morse=[]"], None, "pair.morse"),
    ("cut-off > half box", ["system.box=1.5"], None, "half the shortest periodic box"),
    ("bad --set syntax", ["no-equals-sign"], None, "--set"),
    ("malformed TOML", None, "[system\nbox = 5", "not valid TOML"),
]


@pytest.mark.parametrize("what, overrides, text, expected", BAD, ids=[b[0] for b in BAD])
def test_bad_input_fails_cleanly_and_keeps_earlier_results(cli, tmp_path, what, overrides,
                                                           text, expected):
    out = tmp_path / "o"
    assert cli("run", GROOT, "-o", out, "-q", "--set", "run.steps=2")[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    source = GROOT
    if text is not None:
        source = tmp_path / "bad.toml"
        source.write_text(text)
    sets = [a for o in (overrides or []) for a in ("--set", o)]
    code, _, err = cli("run", source, "-o", out, "--overwrite", *sets)
    assert code == 2
    assert expected in err, err
    assert "Traceback" not in err and len(err.splitlines()) <= 25
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_unwritable_output_directory(cli, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    code, _, err = cli("run", GROOT, "-o", blocker / "sub", "-q")
    assert code == 2 and "output.directory" in err and "cannot write" in err
    code, _, err = cli("run", GROOT, "-o", blocker, "-q")
    assert code == 2 and "not a directory" in err


def test_missing_input_file_and_bad_resume_usage(cli, tmp_path):
    code, _, err = cli("run", tmp_path / "nope.toml")
    assert code == 2 and "cannot read the input file" in err
    code, _, err = cli("run", "--resume", tmp_path)
    assert code == 2 and "no checkpoint.h5" in err
    code, _, err = cli("run", GROOT, "--resume", tmp_path)
    assert code == 2 and "give no INPUT" in err
    code, _, _ = cli("run", "--bogus-flag")
    assert code == 2
