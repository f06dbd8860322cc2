"""The documentation's links lead somewhere: every relative link names an existing
file, and every ``#anchor`` a heading of the page it points to (GitHub's rule)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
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


def layout_rows() -> dict[str, str]:
    """README's layout table: each folder (or top-level module) its row names, as a path
    from the repository's root, and the row's text."""
    section = README.read_text().split("## Layout", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = line.split("|")
        if len(cells) < 4 or not cells[1].strip().startswith("`"):
            continue
        names = re.findall(r"`([^`]+)`", cells[1])
        base = names[0].rstrip("/").rpartition("/")[0]
        for name in names:
            name = name.rstrip("/")
            rows[name if "/" in name or not base else f"{base}/{name}"] = cells[2]
    return rows


def test_the_readme_s_layout_names_every_module():
    """Each module of the toolbox is named (its file's stem, in backquotes) in the row of
    the folder that holds it; a subpackage by its name, its modules in the same row."""
    rows, missing = layout_rows(), []
    for package in ("choirbot", "sim_bridge"):
        for path in sorted((ROOT / package).rglob("*.py")):
            relative = path.relative_to(ROOT)
            if relative == Path(package, "__init__.py"):
                continue  # the package itself
            holders = [f for f in map(Path, rows) if f in relative.parents or f == relative]
            if not holders:
                missing.append(f"{relative}: no row of README's layout holds it")
                continue
            folder = max(holders, key=lambda f: len(f.parts))
            if folder == relative:
                continue  # a top-level module with a row of its own
            inner = relative.relative_to(folder)
            names = [*inner.parent.parts, *([] if path.stem == "__init__" else [path.stem])]
            if path.stem == "__main__" or inner == Path("__init__.py"):
                continue  # the row's own package
            text = rows[str(folder)]
            missing += [f"{relative}: `{n}` not named in the {folder}/ row" for n in names if f"`{n}`" not in text]
    assert not missing, "\n".join(missing)
