"""Package files: licence, changelog, citation, one version, typing config."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

import mesc

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(
    not (ROOT / "pyproject.toml").exists(), reason="not run from a source checkout"
)


def test_the_version_is_written_in_one_place():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "mesc.__version__"}
    assert re.fullmatch(r"\d+\.\d+\.\d+", mesc.__version__)
    hits = [
        p.relative_to(ROOT)
        for p in [ROOT / "pyproject.toml", ROOT / "CITATION.cff", *ROOT.glob("src/mesc/*.py")]
        if re.search(r"""(version_*\s*[=:]\s*["']\d+\.\d+\.\d+)""", p.read_text())
    ]
    assert hits == [Path("src/mesc/__init__.py")]


def test_licence_changelog_and_citation():
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"] == "MIT"
    assert "## [Unreleased]" in (ROOT / "CHANGELOG.md").read_text()
    cff = (ROOT / "CITATION.cff").read_text()
    assert "cff-version: 1.2.0" in cff and "preferred-citation:" in cff
    assert "Modified Extremum Seeking Control for Target Tracking and Formation Control" in cff


def test_typecheck_and_docs_targets_exist():
    make = (ROOT / "Makefile").read_text()
    assert "typecheck:" in make and "mypy" in make
    assert "docs:" in make and "mkdocs build --strict" in make
    assert "[tool.mypy]" in (ROOT / "pyproject.toml").read_text()


def test_figures_and_the_envs_package_import_without_the_rl_extra():
    """`make reproduce` installs mesc without `mesc[rl]`: the figures' colours come from
    mesc.envs.render, which must not pull in PettingZoo or Gymnasium."""
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['pettingzoo'] = None; sys.modules['gymnasium'] = None; "
        "import mesc.plotting, mesc.envs; from mesc.envs.render import robot_colors; "
        "from mesc.envs import GameBatch; print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
