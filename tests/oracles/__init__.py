"""Test-only reference methods (oracles) the tests compare the package against.

They are slow, plain or need test-only dependencies (mpmath), so they live here and not in the
runtime package; ``tests/`` is on ``sys.path`` under pytest, so tests import them as
``from oracles.<module> import ...``.
"""
