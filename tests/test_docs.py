"""README and docs stay in step with the code."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import variables_table  # noqa: E402


def test_readme_variables_table_is_the_model_description():
    s = (ROOT / "README.md").read_text()
    i = s.index(variables_table.BEGIN) + len(variables_table.BEGIN)
    j = s.index(variables_table.END)
    assert s[i:j].strip() == variables_table.table().strip(), \
        "README variables table is stale: run python3 tools/variables_table.py --update"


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
