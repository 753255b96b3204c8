"""Helper for the command-line tests: run ``dissipy`` in-process."""

import pytest

from dissipy.cli.main import main


@pytest.fixture
def cli(capsys):
    """``cli(*args) -> (exit_code, stdout, stderr)``."""

    def call(*args):
        code = main([str(a) for a in args])
        out = capsys.readouterr()
        return code, out.out, out.err

    return call
