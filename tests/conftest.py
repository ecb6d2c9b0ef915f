"""Session-wide test settings: headless rendering, and nothing written into the repository.

MuJoCo appends every warning (e.g. the unstable-physics ones the error-path tests provoke) to
``MUJOCO_LOG.TXT`` in the working directory, and Hypothesis keeps its example database and a
cache of constants in ``.hypothesis/`` there (the directory it fixes at import, before any
``chdir``). The tests therefore run in a scratch working directory, Hypothesis keeps its
examples in memory (a failing example still replays within the session, and is printed for
reproduction) and its other files in a temporary directory removed at exit.
"""

import atexit
import os
import shutil
import tempfile

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

try:
    from hypothesis import settings
    from hypothesis.database import InMemoryExampleDatabase
except ImportError:  # hypothesis is a test extra; its tests are skipped without it
    pass
else:
    from hypothesis.configuration import set_hypothesis_home_dir

    # No per-example deadline: the 2-core CI host runs other work beside the tests, and a slow
    # example is not a failure (the fuzz tests time every case themselves).
    settings.register_profile("cablefx", database=InMemoryExampleDatabase(), deadline=None)
    settings.load_profile("cablefx")
    _home = tempfile.mkdtemp(prefix="cablefx-hypothesis-")
    set_hypothesis_home_dir(_home)
    atexit.register(shutil.rmtree, _home, ignore_errors=True)


@pytest.fixture(autouse=True, scope="session")
def _scratch_working_directory(tmp_path_factory):
    """Run every test with the working directory in pytest's temporary tree."""
    before = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    try:
        yield
    finally:
        os.chdir(before)


def pytest_terminal_summary(terminalreporter):
    """Print the fuzz tests' case counts (tests/fuzz_support.py)."""
    import sys

    mod = sys.modules.get("tests.fuzz_support")
    lines = mod.summary() if mod is not None else []
    if lines:
        terminalreporter.section("fuzz cases")
        for line in lines:
            terminalreporter.write_line(line)
