import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
if str(ROOT / "tests") not in sys.path:
    sys.path.insert(0, str(ROOT / "tests"))

FMU = ROOT / "dist" / "StewartPneumatic.fmu"


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    """The FMU as build_fmu.py makes it (./run.sh test builds it first; built here if missing)."""
    if not FMU.exists():
        subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True)
    return FMU
