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
TWO_CHAMBER_FMU = ROOT / "dist" / "StewartPneumaticTwoChamber.fmu"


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


@pytest.fixture(scope="session")
def two_chamber_fmu(fmu_path) -> Path:
    """dist/StewartPneumaticTwoChamber.fmu (docs/model.md 8.5), which build_fmu.py makes next to
    the default FMU (built here if missing, like fmu_path)."""
    if not TWO_CHAMBER_FMU.exists():
        subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True)
    return TWO_CHAMBER_FMU


@pytest.fixture(scope="module")
def unzipped(fmu_path, tmp_path_factory):
    """The built FMU unzipped (a fresh directory per test module)."""
    import zipfile
    d = tmp_path_factory.mktemp("fmu_unzipped")
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(d)
    return d


@pytest.fixture(scope="module")
def smooth_me(fmu_path):
    """A Model Exchange instance with the smooth friction law (frictionModel = 1), initialised."""
    from harness import Instance
    i = Instance(fmu_path)
    i.fmu.setInteger([i.vr["frictionModel"]], [1])
    i.initialize()
    yield i
    i.free()
