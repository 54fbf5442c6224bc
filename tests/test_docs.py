"""The project's own docs: every scenario file is described as it is, and every link resolves."""

import re
from pathlib import Path

import pytest
import yaml

from sim.scenario import SCENARIO_DIR

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SCENARIOS = sorted(SCENARIO_DIR.glob("*.yaml"))


def point(p: list[float]) -> str:
    return f"({p[0]:g}, {p[1]:g})"


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenarios_md_describes_the_scenario_file(path):
    spec = yaml.safe_load(path.read_text())
    text = (DOCS / "scenarios.md").read_text()
    name, arena = spec["name"], spec["arena"]
    static, moving = spec.get("static") or [], spec.get("moving") or []
    section = text.split(f"\n## {name}\n")[1].split("\n## ")[0]
    assert f"![{name}](img/{name}.png)" in section
    assert (
        f"Arena {arena['width']:g} x {arena['height']:g} m; start {point(spec['start'])}, "
        f"goal {point(spec['goal'])}; obstacles: {len(static)} static, {len(moving)} moving."
    ) in section
    for rect in static:
        assert f"| rect | {point(rect['min'])} – {point(rect['max'])} |" in section
    for disc in moving:
        where = (
            "patrol " + " → ".join(point(p) for p in disc["waypoints"])
            if disc["type"] == "patrol"
            else f"bounce in {point(disc['region']['min'])} – {point(disc['region']['max'])}"
        )
        assert f"| {where} | {disc['radius']:g} |" in section
    overview = f"| [{name}](#{name.lower()}) |"
    row = next(line for line in text.splitlines() if line.startswith(overview))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[3:] == [
        f"{point(spec['start'])} → {point(spec['goal'])}",
        str(len(static)),
        str(len(moving)),
    ]


def test_scenarios_md_has_a_section_for_each_file_and_no_other():
    sections = re.findall(r"^## (\S+)$", (DOCS / "scenarios.md").read_text(), re.M)
    assert sorted(sections) == sorted(yaml.safe_load(p.read_text())["name"] for p in SCENARIOS)


@pytest.mark.parametrize("doc", ["README.md", *sorted(p.name for p in DOCS.glob("*.md"))])
def test_relative_links_resolve(doc):
    path = ROOT / doc if doc == "README.md" else DOCS / doc
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", path.read_text())
    local = [link for link in links if not re.match(r"[a-z]+:", link)]
    assert local
    for link in local:
        assert (path.parent / link).exists(), link
