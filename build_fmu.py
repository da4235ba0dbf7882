#!/usr/bin/env python3
"""Build dist/StewartPneumatic.fmu.

For each platform, SUNDIALS 6.4.1 and musl 1.2.3's libm are built (once, cached) from Debian's
source packages by tools/build_sundials.py and tools/build_libm.py, then fmu_src/ is configured and built with CMake (Release,
-Wall -Wextra -Werror, hidden visibility, SUNDIALS linked statically), and the FMU is zipped:

    modelDescription.xml            modelDescription/modelDescription.xml with <SourceFiles> set to
                                    the .c files the linux64 binary was linked from
    binaries/linux64/StewartPneumatic.so    gcc, always
    binaries/win64/StewartPneumatic.dll     x86_64-w64-mingw32-gcc, when MinGW-w64 is installed
    sources/        the model's C sources, the generated model_vars.h and the subset of SUNDIALS
                    and of musl's libm they use (tools/fmu_sources.py derives it from the link
                    map): any C compiler builds the FMU from these alone
                    (fmpy.build.build_platform_binary)
    documentation/  index.html, the docs/ pages, licenses/ (SUNDIALS' BSD-3-Clause licence,
                    musl's MIT licence)

Every platform links musl 1.2.3's libm (tools/build_libm.py) ahead of the system's, so linux64 and
win64 give the same bits (issue 10).

and copies it to stewartpneumatic/StewartPneumatic.fmu, the package data `pip install .` ships.
The same build links the model unit behind the FMI 3.0 layer too, and zips
dist/fmi3/StewartPneumatic.fmu (binaries/x86_64-linux, x86_64-windows; the modelDescription
generated from the FMI 2.0 one by tools/fmi3_description.py; sources/ with buildDescription.xml),
and the two-chamber plant from the same sources with the chamber unit fmu_src/chamber_two/
(docs/model.md 8.5): dist/StewartPneumaticTwoChamber.fmu and dist/fmi3/StewartPneumaticTwoChamber.fmu
(modelDescription generated from the default one by tools/two_chamber_description.py).

Usage: python3 build_fmu.py [--platform linux64|win64 ...]  (default: linux64, and win64 when
                                                             x86_64-w64-mingw32-gcc is found)
                            [--build-dir build/release] [--out dist/StewartPneumatic.fmu]
                            [--sanitize]   (ASan+UBSan build of the C unit tests; no FMU zipped)
                            [--no-system]  (plant only; by default tools/build_system.py then builds
                                            dist/StewartController.fmu, StewartClosedLoop.ssp and .fmu)
"""
import argparse
import html
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT / "tools"))
from build_sundials import build_sundials, source_tree, target_dir  # noqa: E402
import build_libm  # noqa: E402
import fmu_sources  # noqa: E402

MODEL_IDENTIFIER = "StewartPneumatic"
# The second plant FMU from the same sources (docs/model.md 8.5): the chamber unit chamber_two/, its
# modelDescription generated from the default one (tools/two_chamber_description.py)
TWO_CHAMBER = "StewartPneumaticTwoChamber"
DOCS = ["model.md", "errata.md", "validation.md", "reference.md"]
MINGW_CC = "x86_64-w64-mingw32-gcc"

PLATFORMS = {
    # name: (binary file, CMake options, default build dir)
    "linux64": (f"{MODEL_IDENTIFIER}.so", ["-DCMAKE_C_COMPILER=gcc"], "build/release"),
    "win64": (f"{MODEL_IDENTIFIER}.dll",
              ["-DCMAKE_SYSTEM_NAME=Windows", "-DCMAKE_SYSTEM_PROCESSOR=x86_64",
               f"-DCMAKE_C_COMPILER={MINGW_CC}", "-DSP_BUILD_TESTS=OFF"], "build/win64"),
}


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


def default_platforms() -> list:
    return ["linux64"] + (["win64"] if shutil.which(MINGW_CC) else [])


def build(platform: str, build_dir: Path, sanitize: bool = False) -> Path:
    """Configure and build one platform; returns its binary."""
    binary, options, _ = PLATFORMS[platform]
    cmake = cmake_exe()
    sundials = build_sundials(platform)
    libm = build_libm.build_libm(platform) / "lib" / build_libm.LIBRARY
    run([cmake, "-S", ROOT / "fmu_src", "-B", build_dir,
         f"-DSUNDIALS_ROOT={sundials}", f"-DSP_MATH_LIB={libm}",
         "-DCMAKE_BUILD_TYPE=" + ("Debug" if sanitize else "Release"),
         *options,
         "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON",
         f"-DFMI_HEADERS_DIR={fmi_headers_dir()}",
         f"-DPython3_EXECUTABLE={sys.executable}",
         "-DSP_SANITIZE=" + ("ON" if sanitize else "OFF")])
    run([cmake, "--build", build_dir, "--parallel", str(os.cpu_count() or 2)])
    return build_dir / binary


def documentation_index() -> str:
    items = "\n".join(f'<li><a href="{d}">{d}</a></li>' for d in DOCS if (ROOT / "docs" / d).exists())
    items += ('\n<li><a href="licenses/">licenses/</a>: SUNDIALS (BSD-3-Clause) and musl\'s libm (MIT), '
              'built into the binaries and in sources/</li>')
    readme = html.escape((ROOT / "README.md").read_text()) if (ROOT / "README.md").exists() else ""
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{MODEL_IDENTIFIER}</title></head>\n"
            f"<body><h1>{MODEL_IDENTIFIER}</h1>\n<ul>\n{items}\n</ul>\n<pre>{readme}</pre></body></html>\n")


def model_sources(linux_build: Path, map_name: str = f"{MODEL_IDENTIFIER}.map",
                  generated: str = "generated") -> fmu_sources.SourceSet:
    """sources/ as derived from a linux64 binary's link map (tools/fmu_sources.py): map_name is
    the CMake target's (StewartPneumatic.map, StewartPneumatic3.map for FMI 3.0,
    StewartPneumaticTwoChamber.map, ...), generated the folder of its generated tables."""
    sundials_dir = target_dir("linux64")
    return fmu_sources.collect(
        map_file=linux_build / map_name,
        model_commands=linux_build / "compile_commands.json",
        sundials_commands=sundials_dir / "build" / "compile_commands.json",
        sundials_src=source_tree(), sundials_build=sundials_dir / "build",
        sundials_prefix=sundials_dir / "install", fmi_headers=fmi_headers_dir(),
        generated=linux_build / generated, model_src=[ROOT / "fmu_src", ROOT / "fmi"],
        libm_dir=build_libm.target_dir("linux64"), libm_tree=build_libm.prepared_tree())


def model_description_with_sources(c_files, md: Path = ROOT / "modelDescription" / "modelDescription.xml") -> str:
    """The modelDescription.xml md with both <SourceFiles> lists set to c_files (the file in the
    repository lists the model's own files; the shipped one the whole set the build used)."""
    text = md.read_text()
    pattern = re.compile(r"^([ \t]*)<SourceFiles>.*?</SourceFiles>", re.S | re.M)
    if len(pattern.findall(text)) != 2:
        sys.exit("build_fmu.py: expected one <SourceFiles> in ModelExchange and one in CoSimulation")

    def repl(m):
        ind = m.group(1)
        files = "".join(f'{ind}  <File name="{f}"/>\n' for f in c_files)
        return f"{ind}<SourceFiles>\n{files}{ind}</SourceFiles>"

    return pattern.sub(repl, text)


def write_sources_and_documentation(z: zipfile.ZipFile, srcs: fmu_sources.SourceSet) -> None:
    """What both FMUs of the plant hold besides the description and the binaries."""
    sundials_src = source_tree()
    for dest in sorted(srcs.files):
        z.writestr(f"sources/{dest}", srcs.files[dest])
    z.writestr("documentation/index.html", documentation_index())
    for d in DOCS:
        if (ROOT / "docs" / d).exists():
            z.write(ROOT / "docs" / d, f"documentation/{d}")
    z.write(sundials_src / "LICENSE", "documentation/licenses/SUNDIALS-6.4.1-LICENSE.txt")
    z.write(sundials_src / "NOTICE", "documentation/licenses/SUNDIALS-6.4.1-NOTICE.txt")
    z.write(build_libm.prepared_tree() / "COPYRIGHT", f"documentation/licenses/musl-{build_libm.VERSION}-COPYRIGHT.txt")


def generated_dir(identifier: str) -> str:
    """Where a plant FMU's generated modelDescription and tables are, under the linux64 build."""
    return "generated" if identifier == MODEL_IDENTIFIER else "generated/two_chamber"


def package(binaries: dict, linux_build: Path, out: Path, identifier: str = MODEL_IDENTIFIER) -> None:
    """An FMI 2.0 plant FMU: the default one, or with identifier TWO_CHAMBER the two-chamber one
    (its modelDescription and tables in <build>/generated/two_chamber/)."""
    generated = generated_dir(identifier)
    srcs = model_sources(linux_build, f"{identifier}.map", generated)
    md = ROOT / "modelDescription" / "modelDescription.xml" if identifier == MODEL_IDENTIFIER \
        else linux_build / generated / "modelDescription.xml"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", model_description_with_sources(srcs.c_files, md))
        for platform, path in binaries.items():
            z.write(path, f"binaries/{platform}/{path.name}")
        write_sources_and_documentation(z, srcs)
    tmp.replace(out)
    # package data of the Python package (pyproject.toml; not in git): pip install . ships it
    shutil.copyfile(out, ROOT / "stewartpneumatic" / f"{identifier}.fmu")
    print(f"wrote {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out} "
          f"({', '.join(binaries)}; sources/: {len(srcs.c_files)} C files, {len(srcs.files)} files)")


# FMI 3.0 platform tuples of our platforms
FMI3_PLATFORMS = {"linux64": "x86_64-linux", "win64": "x86_64-windows"}


def package_fmi3(binaries: dict, linux_build: Path, out: Path, identifier: str = MODEL_IDENTIFIER) -> None:
    """dist/fmi3/StewartPneumatic.fmu (or, with identifier TWO_CHAMBER, the two-chamber one): the
    model unit behind the FMI 3.0 layer (issue 19), the modelDescription generated from the FMI 2.0
    one (tools/fmi3_description.py, at build time)."""
    generated = generated_dir(identifier)
    srcs = model_sources(linux_build, f"{identifier}3.map", generated)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(linux_build / generated / "fmi3" / "modelDescription.xml", "modelDescription.xml")
        for platform, path in binaries.items():
            z.write(path, f"binaries/{FMI3_PLATFORMS[platform]}/{path.name}")
        z.writestr("sources/buildDescription.xml", fmu_sources.build_description(identifier, srcs.c_files))
        write_sources_and_documentation(z, srcs)
    tmp.replace(out)
    print(f"wrote {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out} "
          f"(FMI 3.0; {', '.join(FMI3_PLATFORMS[p] for p in binaries)}; sources/: {len(srcs.c_files)} C files)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--platform", action="append", choices=sorted(PLATFORMS),
                    help="platform to build (repeatable; default: " + ", ".join(default_platforms()) + ")")
    ap.add_argument("--build-dir", type=Path, default=None, help="linux64 build directory")
    ap.add_argument("--out", type=Path, default=ROOT / "dist" / f"{MODEL_IDENTIFIER}.fmu")
    ap.add_argument("--sanitize", action="store_true", help="ASan+UBSan build of the C tests only")
    ap.add_argument("--no-system", action="store_true",
                    help="plant FMU only (skip dist/StewartController.fmu, StewartClosedLoop.ssp/.fmu)")
    a = ap.parse_args()
    if a.sanitize:
        build("linux64", (a.build_dir or ROOT / "build" / "asan").resolve(), sanitize=True)
        return
    platforms = a.platform or default_platforms()
    if "linux64" not in platforms:
        platforms = ["linux64"] + platforms   # sources/ are derived from the linux64 link
    if "win64" in platforms and not shutil.which(MINGW_CC):
        sys.exit(f"build_fmu.py: --platform win64 needs {MINGW_CC} (Debian: gcc-mingw-w64-x86-64)")
    binaries = {}
    for p in platforms:
        bdir = (a.build_dir if p == "linux64" and a.build_dir else ROOT / PLATFORMS[p][2]).resolve()
        binaries[p] = build(p, bdir)
    linux_build = (a.build_dir or ROOT / PLATFORMS["linux64"][2]).resolve()
    package(binaries, linux_build, a.out.resolve())
    binaries3 = {p: b.parent / "fmi3" / b.name for p, b in binaries.items()}
    package_fmi3(binaries3, linux_build, a.out.resolve().parent / "fmi3" / f"{MODEL_IDENTIFIER}.fmu")
    # the two-chamber plant (docs/model.md 8.5), next to the default one
    two = {p: b.parent / b.name.replace(MODEL_IDENTIFIER, TWO_CHAMBER) for p, b in binaries.items()}
    package(two, linux_build, a.out.resolve().parent / f"{TWO_CHAMBER}.fmu", TWO_CHAMBER)
    two3 = {p: b.parent / "fmi3" / b.name for p, b in two.items()}
    package_fmi3(two3, linux_build, a.out.resolve().parent / "fmi3" / f"{TWO_CHAMBER}.fmu", TWO_CHAMBER)
    if not a.no_system:  # issue 11: controller FMU, SSP and container FMU (tools/build_system.py)
        sys.path.insert(0, str(ROOT / "tools"))
        import build_system
        build_system.build_all(a.out.resolve(), a.out.resolve().parent, (linux_build.parent / "controller").resolve())


if __name__ == "__main__":
    main()
