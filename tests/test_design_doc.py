"""docs/design.md ships with the repository and every reference to it names a section that exists."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _shipped_text_files() -> list[Path]:
    names = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.split()
    suffixes = {".py", ".md", ".json", ".yaml", ".toml", ".html", ".j2", ".sh", ".txt"}
    return [ROOT / n for n in names if Path(n).suffix in suffixes and (ROOT / n).is_file()]


def test_design_doc_sections_are_numbered_from_one_without_gaps():
    text = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    numbers = [int(n) for n in re.findall(r"^## (\d+)\. ", text, flags=re.M)]
    assert numbers == list(range(1, len(numbers) + 1)) and len(numbers) >= 14  # 13: release 3.0, 14: the board


def test_no_file_cites_a_design_file_outside_the_repository():
    outside = "DESIGN" + ".md"  # spelled in two parts so this file does not match itself
    offenders = [str(p.relative_to(ROOT)) for p in _shipped_text_files()
                 if outside in p.read_text(encoding="utf-8", errors="replace")]
    assert offenders == [], f"cite docs/design.md instead of {outside} in: {offenders}"


def test_every_cited_section_exists():
    text = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    sections = {int(n) for n in re.findall(r"^## (\d+)\. ", text, flags=re.M)}
    cited = set()
    for path in _shipped_text_files():
        for group in re.findall(r"docs/design\.md sections? ([\d ,and]+)", path.read_text(encoding="utf-8",
                                                                                            errors="replace")):
            cited |= {int(n) for n in re.findall(r"\d+", group)}
    assert cited and cited <= sections, sorted(cited - sections)
