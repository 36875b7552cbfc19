"""The README's two set-up commands and `.ci/run` cannot drift apart: CI runs the README's test
command exactly (the main job's command is not run here)."""

from __future__ import annotations

import re
from pathlib import Path


def _shell_lines(text: str) -> list[str]:
    """Every line inside the README's ```bash blocks."""
    return [line.strip() for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S) for line in block.splitlines()]


def _setup_commands(readme: str) -> tuple[str, str]:
    """(main job, tests): the README's two commands that install the package."""
    installs = [line for line in _shell_lines(readme) if "pip install" in line and line.startswith("python3 -m venv")]
    main = [line for line in installs if "harness run configs/rock_pile.yaml" in line]
    tests = [line for line in installs if "pytest" in line]
    assert len(main) == 1 and len(tests) == 1, installs
    return main[0], tests[0]


def test_ci_runs_the_readmes_test_command_exactly(repo_root: Path) -> None:
    main, tests = _setup_commands((repo_root / "README.md").read_text(encoding="utf-8"))
    ci = (repo_root / ".ci" / "run").read_text(encoding="utf-8")
    assert tests in [line.strip() for line in ci.splitlines() if not line.lstrip().startswith("#")]
    assert "'.[test]'" in tests and main.startswith("python3 -m venv .venv && .venv/bin/pip install")


def test_the_readme_says_which_pythons_install_from_wheels(repo_root: Path) -> None:
    """requires-python and the README name the same versions."""
    pyproject = (repo_root / "pyproject.toml").read_text(encoding="utf-8")
    required = re.search(r'^requires-python = "(.*)"$', pyproject, flags=re.M).group(1)
    assert required == ">=3.10,<3.12"
    assert "Python 3.10 or 3.11" in (repo_root / "README.md").read_text(encoding="utf-8")
