#!/usr/bin/env python3
"""Build dist/StewartPneumatic.fmu.

Configures and builds fmu_src/ with CMake and gcc (Release, -Wall -Wextra -Werror, hidden
visibility), then zips the FMU:

    modelDescription.xml
    binaries/linux64/StewartPneumatic.so
    sources/        the C sources and the generated model_vars.h (fmpy.build.build_platform_binary
                    compiles the FMU from these alone on another platform)
    documentation/  index.html and the docs/ pages

Usage: python3 build_fmu.py [--build-dir build/release] [--out dist/StewartPneumatic.fmu]
                            [--sanitize]   (ASan+UBSan build of the C unit tests; no FMU zipped)
"""
import argparse
import html
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT / "tools"))
from build_sundials import build_sundials  # noqa: E402  (SUNDIALS 6.4.1 from Debian's source package)
MODEL_IDENTIFIER = "StewartPneumatic"
SOURCES = ["fmi2_glue.c", "physics.c", "physics.h", "linalg.c", "linalg.h", "integrator.c", "integrator.h"]
DOCS = ["model.md", "errata.md", "validation.md", "reference.md"]


def fmi_headers_dir() -> Path:
    import fmpy

    d = Path(fmpy.__file__).parent / "c-code"
    if not (d / "fmi2Functions.h").exists():
        sys.exit(f"build_fmu.py: FMI 2.0 headers not found in {d}")
    return d


def cmake_exe() -> str:
    # Debian's CMake is the project's build tool; fall back to whatever is on PATH.
    return "/usr/bin/cmake" if Path("/usr/bin/cmake").exists() else (shutil.which("cmake") or "cmake")


def run(cmd):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True)


def build(build_dir: Path, sanitize: bool) -> None:
    cmake = cmake_exe()
    sundials = build_sundials("linux64")
    run([cmake, "-S", ROOT / "fmu_src", "-B", build_dir,
         f"-DSUNDIALS_ROOT={sundials}",
         "-DCMAKE_BUILD_TYPE=" + ("Debug" if sanitize else "Release"),
         "-DCMAKE_C_COMPILER=gcc",
         f"-DFMI_HEADERS_DIR={fmi_headers_dir()}",
         f"-DPython3_EXECUTABLE={sys.executable}",
         "-DSP_SANITIZE=" + ("ON" if sanitize else "OFF")])
    run([cmake, "--build", build_dir, "--parallel", str(os.cpu_count() or 2)])


def documentation_index() -> str:
    items = "\n".join(f'<li><a href="{d}">{d}</a></li>' for d in DOCS if (ROOT / "docs" / d).exists())
    readme = html.escape((ROOT / "README.md").read_text()) if (ROOT / "README.md").exists() else ""
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{MODEL_IDENTIFIER}</title></head>\n"
            f"<body><h1>{MODEL_IDENTIFIER}</h1>\n<ul>\n{items}\n</ul>\n<pre>{readme}</pre></body></html>\n")


def package(build_dir: Path, out: Path) -> None:
    so = build_dir / f"{MODEL_IDENTIFIER}.so"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(ROOT / "modelDescription" / "modelDescription.xml", "modelDescription.xml")
        z.write(so, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
        for s in SOURCES:
            z.write(ROOT / "fmu_src" / s, f"sources/{s}")
        z.write(build_dir / "generated" / "model_vars.h", "sources/model_vars.h")
        z.writestr("documentation/index.html", documentation_index())
        for d in DOCS:
            if (ROOT / "docs" / d).exists():
                z.write(ROOT / "docs" / d, f"documentation/{d}")
    tmp.replace(out)
    print(f"wrote {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=ROOT / "dist" / f"{MODEL_IDENTIFIER}.fmu")
    ap.add_argument("--sanitize", action="store_true", help="ASan+UBSan build of the C tests only")
    a = ap.parse_args()
    build_dir = a.build_dir or ROOT / "build" / ("asan" if a.sanitize else "release")
    build(build_dir.resolve(), a.sanitize)
    if not a.sanitize:
        package(build_dir.resolve(), a.out.resolve())


if __name__ == "__main__":
    main()
