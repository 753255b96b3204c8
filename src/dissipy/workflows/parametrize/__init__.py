"""parametrize."""
