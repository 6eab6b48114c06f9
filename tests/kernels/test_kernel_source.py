"""The generated code is only the straight-line RK4 step; no long source strings in the
package; the kernels run as plain Python under NUMBA_DISABLE_JIT=1."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import flutter_gym
from flutter_gym import kernels

PACKAGE = Path(flutter_gym.__file__).parent


#: A task's env class docstring is its reference page (docs/tasks/, rendered by
#: scripts/task_pages.py), Gymnasium's sections in full: it may run to this many lines.
TASK_DOCSTRING_LINES = 120


def _is_task_reference(node: ast.ClassDef) -> bool:
    doc = ast.get_docstring(node) or ""
    return "## Version History" in doc and doc.count("\n") < TASK_DOCSTRING_LINES


def _long_strings() -> tuple[list[str], list[str]]:
    """(code-like strings, docstrings) of 60 lines or more in the package (a task's
    reference docstring up to ``TASK_DOCSTRING_LINES``)."""
    code, docs = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        docstrings, exempt = set(), set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
                first = node.body[0]
                if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                    docstrings.add(id(first.value))
                    if isinstance(node, ast.ClassDef) and _is_task_reference(node):
                        exempt.add(id(first.value))
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Constant)
                and isinstance(node.value, str)
                and node.value.count("\n") >= 60
                and id(node) not in exempt
            ):
                where = str(path.relative_to(PACKAGE))
                (docs if id(node) in docstrings else code).append(where)
    return code, docs


def test_no_string_literal_longer_than_60_lines():
    code, docs = _long_strings()
    assert not code, code
    assert not docs, docs


def _generated_functions(n: int) -> dict[str, ast.FunctionDef]:
    tree = ast.parse(kernels._source(n))
    return {node.name: node for node in tree.body if isinstance(node, ast.FunctionDef)}


def test_generated_source_is_straight_line_steps():
    """No loop, branch or call other than the fma/pair intrinsics in generated code."""
    allowed_calls = {"fma", "pfma", "padd", "psub", "pmul", "plo_hi", "pswap"}
    for n in (3, 6):
        funcs = _generated_functions(n)
        expected = {"consts", "forcing", "forcing_const", "step", "step_const", "tangent_step"}
        expected |= {f"{op}_{what}" for op in ("load", "store") for what in ("x", "c", "f")}
        if n % 2 == 0:
            expected |= {
                "pair_consts",
                "pair_forcing",
                "pair_forcing_const",
                "pair_step",
                "pair_step_const",
                "to_pairs",
                "from_pairs",
            }
        assert set(funcs) == expected
        for name, fn in funcs.items():
            for node in (sub for stmt in fn.body for sub in ast.walk(stmt)):
                assert not isinstance(node, (ast.For, ast.While, ast.If, ast.IfExp, ast.With, ast.Try)), name
                if isinstance(node, ast.Call):
                    assert isinstance(node.func, ast.Name) and node.func.id in allowed_calls, name


_SCRIPT = """
import json, sys
import numpy as np
import flutter_gym as fg
from flutter_gym.envs import PanelFlutterPullUpEnv

p = fg.PanelParams(lam=150.0, rx=-3.0 * np.pi**2)
tr = fg.simulate(p, fg.SinusoidalPullUp(load_factor=2.0, t_start=0.1, t_end=0.4), 0.5, dt=1e-3)
env = PanelFlutterPullUpEnv(start="paper")
obs, _ = env.reset(seed=1)
rows = [obs.tolist()]
for a in (0.5, -0.3, 1.0):
    obs, r, *_ = env.step(np.array([a], dtype=np.float32))
    core = env._core
    rows.append(core.x[0].tolist() + core.y[0].tolist() + core.stats[0].tolist() + core.book[0].tolist())
print(json.dumps({"sim": np.concatenate((tr.a, tr.adot), axis=1).tolist(), "env": rows}))
"""


def _run(disable_jit: bool) -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1" if disable_jit else "0")
    out = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_disable_jit_runs_simulate_and_env_like_the_compiled_kernels():
    plain, compiled = _run(True), _run(False)
    sim_p, sim_c = np.array(plain["sim"]), np.array(compiled["sim"])
    assert sim_p.shape == sim_c.shape == (501, 12)
    np.testing.assert_allclose(sim_p, sim_c, rtol=0, atol=1e-12)
    for row_p, row_c in zip(plain["env"], compiled["env"], strict=True):
        np.testing.assert_allclose(row_p, row_c, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(sim_c[-1] - sim_c[0])) > 1e-3  # the run moves
