"""The API reference builds from the docstrings without a warning (`make docs`)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings") is None,
    reason="mkdocs and mkdocstrings[python] are not installed (pip install -e '.[dev]')",
)
@pytest.mark.skipif(not (ROOT / "mkdocs.yml").exists(), reason="not run from a source checkout")
def test_api_reference_builds_strict_without_warnings(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "WARNING" not in out, out
    page = (tmp_path / "site" / "api-outputs" / "index.html").read_text()
    assert "run_to_folder" in page and "OutputError" in page
    assert "run_sweep" in page and "load_results" in page


def test_the_validation_messages_shown_in_the_docs_are_what_mesc_prints(
    tmp_path, monkeypatch, capsys
):
    """docs/robustness.md's example errors of `mesc validate`, remade from the example game
    with the bad value, line for line."""
    import re

    from mesc import cli

    shown = [
        line
        for line in (ROOT / "docs" / "robustness.md").read_text().splitlines()
        if line.startswith("mesc: error: my_game.toml: `sensing.")
    ]
    assert len(shown) == 2
    base = (ROOT / "examples" / "my_game.toml").read_text()
    assert "[sensing]" not in base
    monkeypatch.chdir(tmp_path)
    for line in shown:
        m = re.match(r"mesc: error: my_game.toml: `sensing\.(\w+)` .*, got ([^ ]+)", line)
        assert m, line
        (tmp_path / "my_game.toml").write_text(f"{base}\n[sensing]\n{m[1]} = {m[2]}\n")
        assert cli.main(["validate", "my_game.toml"]) == 2
        assert capsys.readouterr().err.strip() == line
