"""The studies' index (studies/README.md) lists every study folder, and each study says what it is."""

from __future__ import annotations

import re
from pathlib import Path

STUDIES = Path(__file__).resolve().parents[2] / "studies"


def test_the_index_lists_every_study_and_each_has_a_readme() -> None:
    listed = re.findall(r"^\| \[(\w+)\]\((\w+)/\) \|", (STUDIES / "README.md").read_text(), re.MULTILINE)
    assert all(name == link for name, link in listed)
    folders = {path.name for path in STUDIES.iterdir() if path.is_dir() and path.name != "__pycache__"}
    assert sorted(name for name, _ in listed) == sorted(folders)
    for name in folders:
        readme = (STUDIES / name / "README.md").read_text()
        assert readme.startswith("# ") and "**Question.**" in readme and "**Files.**" in readme, name
        scripts = [p for p in (STUDIES / name).glob("*.py") if p.name != "__init__.py"]
        assert not scripts or (STUDIES / name / "__init__.py").is_file(), f"{name} runs as a package"
