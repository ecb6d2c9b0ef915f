import os
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
# Hypothesis keeps its files (example database, caches) under this directory: never the
# repository (the fuzz tests also pass database=None).
_HYPOTHESIS_DIR = os.path.join(tempfile.gettempdir(), "cablefx-hypothesis")
os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY", _HYPOTHESIS_DIR)
try:  # hypothesis' pytest plugin imported it before this file: move its directory now
    from hypothesis.configuration import set_hypothesis_home_dir

    set_hypothesis_home_dir(os.environ["HYPOTHESIS_STORAGE_DIRECTORY"])
except ImportError:  # pragma: no cover - hypothesis not installed
    pass


def pytest_terminal_summary(terminalreporter):
    """Print the fuzz tests' case counts (tests/fuzz_support.py)."""
    import sys

    mod = sys.modules.get("tests.fuzz_support")
    lines = mod.summary() if mod is not None else []
    if lines:
        terminalreporter.section("fuzz cases")
        for line in lines:
            terminalreporter.write_line(line)
