"""The README's examples run as written, and the documentation speaks of the present."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)


def test_readme_has_python_examples() -> None:
    blocks = _python_blocks(README.read_text())
    assert len(blocks) >= 2, "the README's quick start should hold the step and the PPO example"


@pytest.mark.parametrize("index", range(len(_python_blocks(README.read_text()))))
def test_readme_python_example_runs(index: int, tmp_path: Path) -> None:
    """Each ```python block of the README runs, as written, in its own interpreter started
    outside the repository."""
    script = tmp_path / f"readme_block_{index}.py"
    script.write_text(_python_blocks(README.read_text())[index])
    done = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, f"README python block {index} failed:\n{done.stderr[-3000:]}"


def test_readme_commands_exist() -> None:
    """Every `cricket-gym SUBCOMMAND` the README names is a real subcommand."""
    from cricket_gym.cli import build_parser

    named = set(re.findall(r"`cricket-gym (\w+)", README.read_text()))
    assert named >= {"climb", "train", "evaluate", "bench", "demo"}
    parser = build_parser()
    for sub in sorted(named):
        with pytest.raises(SystemExit) as exit_:
            parser.parse_args([sub, "--help"])
        assert exit_.value.code == 0, sub


def test_no_history_in_the_product() -> None:
    """No tracked file tells the project's history (work periods, tracker numbers): that is
    what git log is for."""
    paths = [
        "README.md",
        "Makefile",
        "pyproject.toml",
        "docs",
        "configs",
        "rust_env",
        "cricket_gym",
        "tests",
        "tools",
        "training",
    ]
    files = subprocess.run(
        ["git", "ls-files", "--", *paths], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    # The words are assembled so that this file does not match its own pattern.
    words = "|".join(["sess" + "ions?", "iss" + "ues? #?[0-9]+", "iss" + "ue notes"])
    pattern = re.compile(rf"\b({words})\b", re.IGNORECASE)
    found = []
    for name in files:
        path = ROOT / name
        if path.suffix in {".zip", ".png", ".pkl"}:
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if pattern.search(line):
                found.append(f"{name}:{n}: {line.strip()[:100]}")
    assert not found, "history in the product:\n" + "\n".join(found)


def test_one_environment_variable_names_the_config_folder() -> None:
    """``CRICKET_GYM_CONFIG_DIR`` is the only name: the package, the examples and the tools
    read the same variable."""
    files = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    other = re.compile(r"\bCRICKET_(?!GYM_)CONFIG_DIR\b")
    found = [
        name
        for name in files
        if Path(name).suffix in {".py", ".rs", ".md", ".yaml", ".yml", ".toml"}
        and other.search((ROOT / name).read_text(errors="replace"))
    ]
    assert not found, found
    assert "CRICKET_GYM_CONFIG_DIR" in (ROOT / "cricket_gym" / "__init__.py").read_text()
    assert "CRICKET_GYM_CONFIG_DIR" in (ROOT / "rust_env" / "examples" / "climb.rs").read_text()
