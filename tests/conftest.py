"""Shared fixtures: the paper's case files, and variants of them with a few values changed."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

import coopdyn

# CI runs the property tests on a fixed, reproducible set of examples (a red CI must be reproducible); local runs
# explore new random examples every time.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "models" / "cases"


@pytest.fixture
def case_variant(tmp_path):
    """``case_variant(case, {old: new})`` loads ``models/cases/<case>.toml`` with textual replacements."""

    def load(case: str, replacements: dict[str, str]) -> coopdyn.CooperativeSystem:
        text = (CASES / f"{case}.toml").read_text().replace('"../planar_3r/', f'"{ROOT / "models" / "planar_3r"}/')
        for old, new in replacements.items():
            assert old in text, f"{old!r} is not in {case}.toml"
            text = text.replace(old, new)
        path = tmp_path / f"{case}.toml"
        path.write_text(text)
        return coopdyn.load(path)

    return load
