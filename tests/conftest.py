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


@pytest.fixture(autouse=True)
def _fmpy_logger_proxy_reset():
    """After every test: fmpy's native logger proxy must not point at a freed callback (a
    simulate_fmu(logger=...) in a test would crash every later FMU that logs through fmpy's
    default callbacks; stewartpneumatic/fmpy_compat.py)."""
    yield
    from stewartpneumatic.fmpy_compat import reset_fmpy_logger_proxy
    reset_fmpy_logger_proxy()


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    """The FMU as build_fmu.py makes it (./run.sh test builds it first; built here if missing)."""
    if not FMU.exists():
        subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True)
    return FMU
