"""The documentation's links lead somewhere: every relative link names an existing
file, and every ``#anchor`` a heading of the page it points to (GitHub's rule)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def anchors(page: Path) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens."""
    headings = re.findall(r"^#+ (.+)$", page.read_text(), re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in headings}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_link_leads_somewhere(page):
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)  # code is not links
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"\w+://", target):
            continue
        path, _, anchor = target.partition("#")
        linked = (page.parent / path).resolve() if path else page
        assert linked.exists(), f"{page.name}: {target} leads nowhere"
        if anchor:
            assert anchor in anchors(linked), f"{page.name}: {target}: no heading #{anchor} in {linked.name}"


#: Files a user reads: the docs, the examples' scenarios and sweeps, the command's help.
USER_FACING = [*PAGES, *sorted((ROOT / "choirbot_examples").rglob("*.yaml")), ROOT / "run.py"]
NUMBERS = {2: "two", 3: "three", 4: "four"}


@pytest.mark.parametrize("path", USER_FACING, ids=lambda p: p.name)
def test_user_facing_files_name_no_issue_numbers(path):
    assert not re.search(r"\bissues? #?\d+", path.read_text(), re.I), f"{path.name} names an issue by its number"


def test_the_docs_count_the_interface_packages_the_install_builds():
    packages = [ROOT / "choirbot_interfaces", *sorted(p.parent for p in (ROOT / "vendor").glob("*/package.xml"))]
    said = f"{NUMBERS[len(packages)]} rosidl interface packages"
    for page in (ROOT / "README.md", ROOT / "docs" / "running.md"):
        text = " ".join(page.read_text().split())
        assert said in text, f"{page.name} does not say {said!r}"
        assert not set(re.findall(r"(\w+) rosidl interface packages", text)) - {NUMBERS[len(packages)]}, page.name
    run_py = (ROOT / "run.py").read_text()
    assert all(p.relative_to(ROOT).as_posix() in " ".join(run_py.split()) for p in packages), "run.py's docstring"
