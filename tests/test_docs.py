"""Every reference from the code to the documentation points at a page and section that exist."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [
    p
    for d in ("pcsg_bench", "envs", "agents", "expert", "benchmarks", "scripts")
    for p in (ROOT / d).rglob("*.py")
]
REFERENCE = re.compile(r"docs/([\w-]+\.md)``?(?:\s*§(\w+))?")


def _headings(page: Path) -> list[str]:
    return [
        line.lstrip("#").strip().lower()
        for line in page.read_text().splitlines()
        if line.startswith("#")
    ]


def test_code_references_to_docs_resolve():
    seen = 0
    for path in SOURCES:
        for match in REFERENCE.finditer(path.read_text()):
            page, section = ROOT / "docs" / match.group(1), match.group(2)
            where = f"{path.relative_to(ROOT)}: {match.group(0)}"
            assert page.is_file(), f"{where}: no such page"
            if section is not None:
                headings = _headings(page)
                assert any(section.lower() in h.split() for h in headings), (
                    f"{where}: no section {section!r} in {headings}"
                )
            seen += 1
    assert seen >= 10


def test_code_refers_to_no_document_outside_the_repository():
    for path in SOURCES:
        text = path.read_text()
        for name in ("DESIGN.md", "REFERENCE.md", "design card"):
            assert name not in text, f"{path.relative_to(ROOT)} refers to {name!r}"


def test_readme_links_resolve():
    readme = (ROOT / "README.md").read_text()
    for target in re.findall(r"\]\(([^)#]+)\)", readme):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), f"README links to missing {target}"
