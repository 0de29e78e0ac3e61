"""The documents a newcomer reads: the problem-file reference (generated from the schema
and committed), the citation, the licence and the changelog."""

from __future__ import annotations

from pathlib import Path

import yaml

import cranectl
from cranectl.problem.reference import RECALIBRATE, key_rows, reference_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_problem_file_reference_is_up_to_date():
    committed = (ROOT / "docs" / "problem-file.md").read_text(encoding="utf-8")
    assert committed == reference_markdown(), (
        "docs/problem-file.md is stale: python -m cranectl.problem.reference > docs/problem-file.md"
    )


def test_the_reference_names_every_key_with_its_unit_and_what_to_recalibrate():
    text = reference_markdown()
    rows = key_rows()
    keys = {r.key for r in rows}
    assert {"crane.z", "initial.u0", "crane.M0", "optimal.collocation.intervals"} <= keys
    for r in rows:
        assert f"`{r.key}`" in text
    assert next(r for r in rows if r.key == "crane.m").unit == "kg"
    assert next(r for r in rows if r.key == "optimal.collocation.intervals").type == "integer"
    assert set(RECALIBRATE) <= keys and "calibrated" in RECALIBRATE["crane.M0"]


def test_citation_license_and_changelog():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0" and cff["license"] == "MIT"
    assert cff["version"] == cranectl.__version__
    (paper,) = cff["references"]
    assert paper["title"].startswith("Dynamic analysis of the joint movement of the hoisting")
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "## [Unreleased]" in changelog and f"## [{cranectl.__version__}]" in changelog


def test_ci_runs_the_readmes_test_command_verbatim():
    """`.ci/run` ends with the README's "Test suite" command, character for character."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("**Test suite**", 1)[1].split("```bash\n", 1)[1].split("\n```", 1)[0]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").rstrip("\n").splitlines()
    assert block.strip() == ci[-1].strip()
    assert "--runslow" in block and "-n 2" in block
