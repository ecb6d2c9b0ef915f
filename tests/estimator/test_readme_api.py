"""The README's "Python API" snippet runs as written against a tiny trained run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cablefx.estimator.training import train

README = Path(__file__).parents[2] / "README.md"
RUN_IN_README = '"results/train/rcen"'


def _snippet() -> str:
    text = README.read_text()
    api = text.split("## Python API", 1)[1]
    return api.split("```python\n", 1)[1].split("```", 1)[0]


@pytest.mark.parametrize(
    "gripper, tool_axis", [("twist", False), ("difference", False), ("twist", True)]
)
def test_readme_python_api_snippet_runs(data_dir, tmp_path, gripper, tool_axis):
    """Also for a tool-axis run, as the quick reproduce trains every run: the snippet passes
    the clamp orientation, which that run needs and the others check and ignore."""
    code = _snippet()
    assert RUN_IN_README in code and "twist=" in code and "orientation=" in code
    # The snippet builds 10 feature points: a tiny PLSR run with m = 10 of the 11 nodes.
    run = train(data_dir, tmp_path / "run", model="plsr", representation="efm", m=10,
                progress=False, n_components=4, gripper_velocity=gripper,
                tool_axis=tool_axis)  # fmt: skip
    ns: dict = {}
    exec(compile(code.replace(RUN_IN_README, repr(str(run))), str(README), "exec"), ns)
    est, w, manip, rot = ns["est"], ns["w"], ns["manip"], ns["rot"]
    assert est.gripper_velocity == gripper and est.n_points == 10
    assert est.tool_axis is tool_axis
    assert w.shape == (6,) and np.isfinite(w).all()
    single = est.predict(ns["points"], orientation=rot)
    np.testing.assert_allclose(manip, ns["measured"] - single)
    # At rest (qd = 0) the streamed first frame equals the single-frame estimate.
    np.testing.assert_allclose(w, single, rtol=1e-5, atol=1e-6)
