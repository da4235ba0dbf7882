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


@pytest.fixture(scope="module")
def core_venv(fmu_path, tmp_path_factory):
    """`pip install .` with the core dependencies only (fmpy, numpy, scipy): a venv that sees just
    those (and flit_core, to build the wheel offline) through a folder of links, no extra."""
    purelib = Path(sysconfig.get_paths()["purelib"])
    d = tmp_path_factory.mktemp("core")
    deps = d / "deps"
    deps.mkdir()
    for p in purelib.iterdir():
        if p.name.split("-")[0].split(".")[0].lower() in ("numpy", "scipy", "fmpy", "flit_core"):
            (deps / p.name).symlink_to(p)
    venv = d / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "_core_deps.pth").write_text(str(deps) + "\n")
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-index",
                        "--no-deps", "--no-build-isolation", str(ROOT)], capture_output=True, text=True, cwd=d)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "STEWARTPNEUMATIC_FMU")}
    return {"dir": d, "py": py, "env": env}


@pytest.mark.parametrize("module, extra, names", [
    ("stewartpneumatic.sweep", "sweep", ["dask", "pandas", "pyarrow", "PyYAML"]),
    ("stewartpneumatic.animate", "animate", ["matplotlib", "pandas"]),
])
def test_a_module_missing_its_extra_says_which_in_one_line(core_venv, module, extra, names):
    v = core_venv
    probe = subprocess.run([str(v["py"]), "-c", "import importlib.util as u; print(u.find_spec('pandas'))"],
                           capture_output=True, text=True, env=v["env"], cwd=v["dir"])
    assert probe.stdout.strip() == "None", "the core venv must not see pandas: " + probe.stdout + probe.stderr
    r = subprocess.run([str(v["py"]), "-m", module, "--help"], capture_output=True, text=True, cwd=v["dir"],
                       env=v["env"], timeout=120)
    assert r.returncode == 1, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert f"pip install 'stewartpneumatic[{extra}]'" in lines[0], lines[0]
    for n in names:
        assert n in lines[0], lines[0]
    # the library call says the same, as an ImportError a caller can catch
    call = ("from stewartpneumatic.sweep import run_study, Study\nfrom stewartpneumatic.extras import MissingExtra\n"
            "try:\n    run_study(Study(parameters={}), serial=True)\nexcept MissingExtra as e:\n    print('MISSING', e)\n")
    r = subprocess.run([str(v["py"]), "-c", call], capture_output=True, text=True, cwd=v["dir"], env=v["env"],
                       timeout=120)
    assert r.returncode == 0 and "MISSING" in r.stdout and "[sweep]" in r.stdout, r.stdout + r.stderr
