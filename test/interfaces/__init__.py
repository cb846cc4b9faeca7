"""The tests' build of the interface packages PyPI has no wheel of: build.py."""
