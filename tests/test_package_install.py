"""`pip install <checkout>` into a fresh venv outside the checkout gives a working package: the
entry points, `python -m stewartpneumatic.linearize --help`, and a short simulation with the FMU
the wheel ships as package data.

Offline apart from PyPI, and here not even that: the fresh venv sees the project's pinned
dependencies (fmpy, numpy, scipy, flit_core) through a .pth file pointing at the test's own
site-packages, and pip runs with --no-index --no-build-isolation, so it downloads nothing and
builds the wheel with flit_core (pyproject.toml)."""
import json
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SIM = r"""
import json, sys
import numpy as np
import stewartpneumatic as sp
from stewartpneumatic import CSPlant
p = CSPlant(rtol=1e-6)
d0 = float(p.get(["leg[1].d"])[0])
p.set({"u[1]": 2.0})
for k in range(1, 51):
    p.advance(k * 1e-3)
d1 = float(p.get(["leg[1].d"])[0])
p.close()
print(json.dumps({"module": sp.__file__, "fmu": str(sp.FMU_PATH), "d0": d0, "d1": d1}))
"""


@pytest.fixture(scope="module")
def fresh_venv(fmu_path, tmp_path_factory):
    packaged = ROOT / "stewartpneumatic" / "StewartPneumatic.fmu"
    assert packaged.exists(), "build_fmu.py copies the FMU into the package; run it"
    d = tmp_path_factory.mktemp("venv")
    venv = d / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "_project_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-index",
                        "--no-build-isolation", str(ROOT)], capture_output=True, text=True, cwd=d)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "STEWARTPNEUMATIC_FMU")}
    return {"dir": d, "py": py, "venv": venv, "site": site, "env": env}


def test_linearize_help_runs_from_the_installed_package(fresh_venv):
    v = fresh_venv
    for cmd in ([str(v["py"]), "-m", "stewartpneumatic.linearize", "--help"],
                [str(v["venv"] / "bin" / "stewartpneumatic-linearize"), "--help"]):
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=v["dir"], env=v["env"])
        assert r.returncode == 0, r.stderr
        assert "operating point" in r.stdout and "--fmu" in r.stdout


def test_short_simulation_uses_the_packaged_fmu(fresh_venv, fmu_path):
    v = fresh_venv
    r = subprocess.run([str(v["py"]), "-c", SIM], capture_output=True, text=True, cwd=v["dir"], env=v["env"])
    assert r.returncode == 0, r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    # the package and its FMU come from the fresh venv, not from the checkout
    assert Path(got["module"]).resolve().is_relative_to(v["site"].resolve())
    assert Path(got["fmu"]).resolve().is_relative_to(v["site"].resolve())
    assert Path(got["fmu"]).read_bytes() == (ROOT / "stewartpneumatic" / "StewartPneumatic.fmu").read_bytes()
    # 50 ms at +2 V on valve 1: leg 1 extends (a physical, not a bit-level, check)
    assert got["d1"] > got["d0"] + 1e-5, got
