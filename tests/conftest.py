"""Test-session set-up: no test may read or write the user's own run cache; BLAS on one thread."""

import os

# One BLAS thread unless the caller chose (set before numpy loads OpenBLAS, and inherited by the
# tests' subprocesses: CLI runs, the wheel's demo, worker processes). OpenBLAS otherwise starts a
# thread per core, and on cores that other work shares its threads spin waiting for each other:
# the module set-up of tests/test_solver_paper.py (Green's functions, springs at A-D and eight
# static curves through compute_contact, whose dense solves tyreroad.threads does not pin) took
# 157 s with the default pool and 13 s with one thread, side by side in one shell at load ~5
# (user CPU 96 s against 8 s). The
# tests check results, not speed; the results that must not depend on thread counts are tested
# with explicit counts in fresh processes (tests/test_engine.py).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import matplotlib  # noqa: E402
import pytest  # noqa: E402

matplotlib.use("Agg")


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    previous = os.environ.get("TYREROAD_CACHE")
    os.environ["TYREROAD_CACHE"] = str(tmp_path_factory.mktemp("tyreroad-cache"))
    yield
    if previous is None:
        os.environ.pop("TYREROAD_CACHE", None)
    else:
        os.environ["TYREROAD_CACHE"] = previous
