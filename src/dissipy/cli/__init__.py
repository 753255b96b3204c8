"""The ``dissipy`` command line (see :mod:`dissipy.cli.main`)."""
