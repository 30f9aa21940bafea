"""CI runs what the README says, with the pinned versions the recorded test data were made with (issue 14)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readmes_test_command_with_the_constraints_and_lints():
    readme = (ROOT / "README.md").read_text()
    command = re.search(r"^    (python3 -m venv .*pytest.*)$", readme, flags=re.MULTILINE).group(1)
    ci = (ROOT / ".ci" / "run").read_text().replace("pip install -q ", "pip install ")
    assert command in ci.splitlines()
    assert "-c .ci/constraints.txt" in command
    assert ".venv/bin/ruff check ." in ci.splitlines()


def test_the_constraints_pin_what_the_golden_trajectories_depend_on():
    pins = dict(line.split("==") for line in (ROOT / ".ci" / "constraints.txt").read_text().splitlines()
                if line and not line.startswith("#"))
    for package in ("numpy", "pymunk", "cffi", "numba", "llvmlite", "torch", "stable_baselines3", "ruff"):
        assert re.fullmatch(r"\d+(\.\d+)+", pins.get(package, "")), package
    assert pins["torch"] == "2.13.0"


def test_the_readmes_quick_start_runs():
    readme = (ROOT / "README.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", readme, flags=re.DOTALL)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - the README's own example
    assert namespace["frame"].shape == (600, 600, 3) and namespace["infos"]["robot_0"]["time"] >= 60
