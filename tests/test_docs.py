"""README and docs stay in step with the code."""
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import variables_table  # noqa: E402


def test_variables_table_is_the_model_description():
    s = variables_table.DOC.read_text()
    i = s.index(variables_table.BEGIN) + len(variables_table.BEGIN)
    j = s.index(variables_table.END)
    assert s[i:j].strip() == variables_table.table().strip(), \
        "docs/variables.md is stale: run python3 tools/variables_table.py --update"


def test_every_variable_is_in_the_table():
    import xml.etree.ElementTree as ET
    table = variables_table.table()
    root = ET.parse(ROOT / "modelDescription" / "modelDescription.xml").getroot()
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        name = sv.get("name")
        if name.startswith("der("):
            continue
        base = name.split("[")[0] if "[" in name else name
        assert base in table, name


def test_quick_start_commands_are_the_ones_ci_runs():
    readme = (ROOT / "README.md").read_text()
    assert "./run.sh demo" in readme and "./run.sh test" in readme
    assert "./run.sh test" in (ROOT / ".ci" / "run").read_text()


def test_docs_linked_from_readme_exist():
    readme = (ROOT / "README.md").read_text()
    for d in ["docs/model.md", "docs/errata.md", "docs/reference.md", "docs/validation.md"]:
        assert d in readme and (ROOT / d).exists(), d


def _groups_table():
    s = (ROOT / "README.md").read_text()
    i, j = s.index("<!-- groups:begin -->"), s.index("<!-- groups:end -->")
    rows = [r.split("|")[1:-1] for r in s[i:j].splitlines() if r.startswith("| ") and not r.startswith("| group")]
    return {r[0].strip(): (int(r[1]), r[2]) for r in rows}


def _expand(name):
    """`u[1..6]` -> u[1]..u[6]; `leg[i].F` -> leg[1].F..leg[6].F."""
    m = re.search(r"\[(\d)\.\.(\d)\]", name)
    if m:
        return [name[:m.start()] + f"[{k}]" + name[m.end():] for k in range(int(m[1]), int(m[2]) + 1)]
    if "[i]" in name:
        return [name.replace("[i]", f"[{k}]") for k in range(1, 7)]
    return [name]


def test_readme_variable_groups_are_the_model_description():
    """The README's short table of groups: each group's count is the modelDescription's, every name
    it shows exists, and every variable (but the derivatives) is shown in its group."""
    import xml.etree.ElementTree as ET
    root = ET.parse(ROOT / "modelDescription" / "modelDescription.xml").getroot()
    by = {"Inputs": set(), "Continuous states": set(), "Outputs": set(), "Parameters": set()}
    states = {sv.get("name") for sv in root.find("ModelVariables").findall("ScalarVariable")
              if sv.get("causality", "local") in ("local", "output") and
              re.fullmatch(r"leg\[\d\]\.(p_d|x_pos|x_pos_dot|d|d_dot)", sv.get("name"))}
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        n, c = sv.get("name"), sv.get("causality", "local")
        if n.startswith("der("):
            continue
        if n in states:
            by["Continuous states"].add(n)
        if c != "local":
            by[{"input": "Inputs", "output": "Outputs", "parameter": "Parameters"}[c]].add(n)
    table = _groups_table()
    assert set(table) == set(by)
    for group, (count, text) in table.items():
        shown = {x for name in re.findall(r"`([^`]+)`", text) for x in _expand(name)}
        assert count == len(by[group]), (group, count, len(by[group]))
        assert shown == by[group], (group, sorted(shown - by[group]), sorted(by[group] - shown))


def _readme_python_blocks():
    s = (ROOT / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", s, re.S)


def test_readme_python_examples_run(fmu_path, tmp_path):
    """The README's Python snippets run as printed, from the checkout (the FMU in dist/)."""
    blocks = _readme_python_blocks()
    assert len(blocks) >= 2
    for k, code in enumerate(blocks):
        r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300,
                           env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert r.returncode == 0, f"README python block {k}:\n{code}\n{r.stderr[-3000:]}"
        assert r.stdout.strip(), f"README python block {k} printed nothing"


def test_docs_pages_are_linked_and_exist():
    readme = (ROOT / "README.md").read_text()
    for d in ["docs/performance.md", "docs/variables.md", "docs/errors.md", "docs/platforms.md",
              "docs/development.md", "docs/system.md", "docs/state_space.md"]:
        assert d in readme and (ROOT / d).exists(), d
    # every relative link of every docs page points at a file that exists
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([\w./-]+\.(?:md|py|png|toml|c|h|txt|gif)|[\w./-]+/)(?:#[^)]*)?\)", page.read_text()):
            assert (page.parent / target).exists(), f"{page.name}: broken link {target}"


def test_readme_is_short():
    """Issue 18: the README is for a newcomer, on a few screens; tables live in docs/."""
    n = len((ROOT / "README.md").read_text().splitlines())
    assert n <= 250, n
