#!/usr/bin/env python3
"""Build fmu-manipulation-toolbox's container runtime (the shared library inside every container
FMU that fmucontainer makes) from its own sources, with our fixes, for linux64 and win64, for
tools/build_system.py to put into dist/StewartClosedLoop.fmu and dist/StewartStudyLoop.fmu
instead of the prebuilt ones.

    .venv/bin/python tools/build_container_runtime.py [--cache DIR] [--platform linux64|win64]
                                                      prints the library's path

The fixes, each an exact text replacement (FIX below):

- fmi2Discard passed on (issue 21): the runtime turned an embedded FMU's fmi2Discard into
  fmi2Error, and its fmi2GetBooleanStatus(fmi2Terminated) was true only when every embedded FMU
  said so. So when the plant ends a run cleanly (fmi2Discard, fmi2Terminated true: the end of its
  domain, docs/model.md 11) the container answered fmi2Error and a master could not tell a clean
  end from a failure. With the fix the container returns fmi2Discard when an embedded FMU does
  (fmi2Error still for errors) and reports fmi2Terminated when any embedded FMU does;
  fmi2LastSuccessfulTime was already the smallest of the embedded FMUs'.
- Severities (issue 27): the runtime reported its own set-up at instantiation as warnings and
  an error (its version "FMUContainer 'V2.0...'", "Solver configure....", "Container use
  PARALLEL mode with MONO thread." / "SEQUENTIAL mode."), and every message it sends, an embedded
  FMU's warning included, in category "Error". Now the set-up lines are debug messages (status
  OK, category Info, sent when debug logging is on, as the runtime's other set-up lines already
  were), and the category follows the status: Info (OK), Warning (Warning, Discard: an embedded
  FMU's clean end is not an error of the container), Error (Error, Fatal); and the runtime's
  own lines about a step an embedded FMU discarded are warnings (they were errors while the
  container returned fmi2Discard).
  tools/build_system.py declares the Warning category in the container's modelDescription.
- Building for win64 with Debian's MinGW-w64 (the prebuilt win64 runtime had neither fix):
  upstream's config.h defines __attribute__(x) away on _WIN32 (for MSVC), which breaks GCC's own
  headers (the vector types of <mmintrin.h>), so the definition is kept from GCC; its
  <Windows.h> and Imagehlp.lib are spelled for a case-insensitive file system, which the build
  meets with a shim folder in the cache (include/Windows.h -> <windows.h>, lib/libImagehlp.a ->
  MinGW-w64's libimagehlp.a); __USE_MINGW_ANSI_STDIO=1 gives its printf family %zu (which
  msvcrt.dll's does not know); libgcc is linked statically (a DLL that imports Windows' own DLLs
  only).

Where the sources come from: the sdist of the installed fmu-manipulation-toolbox version on PyPI
(`pip download --no-binary :all:`, a package registry), cached in --cache (default
$SP_CACHE or ~/.cache/stewartpneumatic, directory fmutool-<version>), never in the repository.
If the upstream sources differ from what the replacements expect, the build stops with a message
(a new version: check whether it still needs them). Built with the system's CMake and C compiler
(win64: x86_64-w64-mingw32-gcc), Release, as upstream's CMakeLists.txt says.
Upstream report: docs/system.md, "The container FMU".
"""
import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

PACKAGE = "fmu-manipulation-toolbox"
# (file, old text, new text): each old text must occur exactly once
FIX = [
    ("container/fmu.h",
     "    FMU_STATUS_OK = 0,\n    FMU_STATUS_ERROR = 2\n",
     "    FMU_STATUS_OK = 0,\n    FMU_STATUS_DISCARD = 1,  /* StewartPneumatic: fmi2Discard passed on */\n"
     "    FMU_STATUS_ERROR = 2\n"),
    ("container/fmu.c",
     "fmi2True); /* noSetFMUStatePriorToCurrentPoint */\n"
     "        if ((status2 == fmi2OK) || (status2 == fmi2Warning))\n            status = FMU_STATUS_OK;\n",
     "fmi2True); /* noSetFMUStatePriorToCurrentPoint */\n"
     "        if ((status2 == fmi2OK) || (status2 == fmi2Warning))\n            status = FMU_STATUS_OK;\n"
     "        else if (status2 == fmi2Discard) /* StewartPneumatic: e.g. the end of the model's domain */\n"
     "            status = FMU_STATUS_DISCARD;\n"),
    ("container/fmi2.c",
     "    if (container_do_step(container, currentCommunicationPoint, communicationStepSize) != FMU_STATUS_OK)\n"
     "        return fmi2Error;\n",
     "    const fmu_status_t status = container_do_step(container, currentCommunicationPoint, communicationStepSize);\n"
     "    if (status == FMU_STATUS_DISCARD) /* StewartPneumatic: an embedded FMU's Discard, not an error */\n"
     "        return fmi2Discard;\n"
     "    if (status != FMU_STATUS_OK)\n"
     "        return fmi2Error;\n"),
    ("container/fmi2.c",
     "        for(int i = 0; i < container->nb_fmu; i += 1) {\n"
     "            fmuGetBooleanStatus(&container->fmu[i], s, value);\n"
     "            if (*value != fmi2True)\n"
     "                break;\n"
     "        }\n",
     "        /* StewartPneumatic: terminated when any embedded FMU is (was: only when all were) */\n"
     "        *value = fmi2False;\n"
     "        for(int i = 0; i < container->nb_fmu; i += 1) {\n"
     "            fmi2Boolean v = fmi2False;\n"
     "            fmuGetBooleanStatus(&container->fmu[i], s, &v);\n"
     "            if (v == fmi2True) {\n"
     "                *value = fmi2True;\n"
     "                break;\n"
     "            }\n"
     "        }\n"),
    # the version it reports at instantiation (upstream's build asks git, which an sdist is not)
    ("cmake/gen_version.cmake",
     'message("--- Version: ${GIT_TAG}")\n',
     'set(GIT_TAG "V{version}+StewartPneumatic")  # tools/build_container_runtime.py: built from the sdist\n'
     'message("--- Version: ${GIT_TAG}")\n'),
    # issue 27: the set-up lines are debug messages (status OK, category Info), not warnings/errors
    ("container/container.c",
     '    LOGGER_WARNING("FMUContainer \'" VERSION_TAG "\'");\n',
     '    LOGGER_DEBUG("FMUContainer \'" VERSION_TAG "\'");  /* StewartPneumatic: set-up, not a warning */\n'),
    ("container/solver.c",
     '    LOGGER_ERROR("Solver configure....");\n',
     '    LOGGER_DEBUG("Solver configure....");  /* StewartPneumatic: set-up, not an error */\n'),
    ("container/solver.c",
     '            LOGGER_WARNING("Solver configured to use Euler integrator.");\n',
     '            LOGGER_DEBUG("Solver configured to use Euler integrator.");\n'),
    ("container/solver.c",
     '            LOGGER_WARNING("Solver configured to use RK4 integrator.");\n',
     '            LOGGER_DEBUG("Solver configured to use RK4 integrator.");\n'),
    ("container/container.c",
     '        LOGGER_WARNING("Container use SEQUENTIAL mode.");\n',
     '        LOGGER_DEBUG("Container use SEQUENTIAL mode.");  /* StewartPneumatic: set-up, not a warning */\n'),
    ("container/container.c",
     '            LOGGER_WARNING("Container use PARALLEL mode with MULTI thread");\n',
     '            LOGGER_DEBUG("Container use PARALLEL mode with MULTI thread");\n'),
    ("container/container.c",
     '            LOGGER_WARNING("Container use PARALLEL mode with MONO thread.");\n',
     '            LOGGER_DEBUG("Container use PARALLEL mode with MONO thread.");\n'),
    ("container/container.c",
     '        LOGGER_WARNING("Container use PROFILING");\n',
     '        LOGGER_DEBUG("Container use PROFILING");\n'),
    # the category follows the status (was "Error" for every status but OK)
    ("container/logger.c",
     '\tconst char* category = "Error";\n\tif (level == LOGGER_LEVEL_DEBUG)\n\t\tcategory = "Info";\n',
     '\t/* StewartPneumatic: the category follows the status (was "Error" for all but OK) */\n'
     '\tconst char* category = (level == LOGGER_LEVEL_DEBUG) ? "Info" : (level <= 2) ? "Warning" : "Error";\n'),
    # an embedded FMU's fmi2Discard (its clean end) is reported as a warning, not as an error
    ("container/container.c",
     '            LOGGER_ERROR("Container: FMU \'%s\' failed doStep.", fmu->name);\n',
     '            if (status == FMU_STATUS_DISCARD)  /* StewartPneumatic: a clean end, not an error */\n'
     '                LOGGER_WARNING("Container: FMU \'%s\' discarded the step (fmi2Discard).", fmu->name);\n'
     '            else\n'
     '                LOGGER_ERROR("Container: FMU \'%s\' failed doStep.", fmu->name);\n'),
    ("container/container.c",
     '                LOGGER_ERROR("Container cannot Do Step (time=%e)", container->time);\n',
     '                if (status == FMU_STATUS_DISCARD)  /* StewartPneumatic: a clean end, not an error */\n'
     '                    LOGGER_WARNING("Container ends at time=%e: an embedded FMU discarded the step", container->time);\n'
     '                else\n'
     '                    LOGGER_ERROR("Container cannot Do Step (time=%e)", container->time);\n'),
    ("container/fmu.c",
     '            LOGGER_ERROR("Container: FMU \'%s\' failed doing step. %d", fmu->name, fmu->status);\n',
     '        {\n'
     '            if (fmu->status == FMU_STATUS_DISCARD)  /* StewartPneumatic: a clean end, not an error */\n'
     '                LOGGER_WARNING("Container: FMU \'%s\' discarded the step (fmi2Discard).", fmu->name);\n'
     '            else\n'
     '                LOGGER_ERROR("Container: FMU \'%s\' failed doing step. %d", fmu->name, fmu->status);\n'
     '        }\n'),
    # win64 with GCC (MinGW-w64): keep __attribute__ (upstream defines it away for MSVC)
    ("container/config.h",
     "#ifdef _WIN32\n#   define __attribute__(x)\n#endif\n",
     "#if defined(_WIN32) && !defined(__GNUC__)  /* StewartPneumatic: MSVC only; GCC's headers need it */\n"
     "#   define __attribute__(x)\n#endif\n"),
]


def installed_version() -> str:
    from importlib.metadata import version
    return version(PACKAGE)


def cache_root(cache=None) -> Path:
    return Path(cache or os.environ.get("SP_CACHE") or Path.home() / ".cache" / "stewartpneumatic")


def run(cmd, **kw):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, **kw)


def sources(root: Path, ver: str) -> Path:
    """The unpacked sdist (downloaded once into root)."""
    src = root / f"fmu_manipulation_toolbox-{ver}"
    if (src / "container" / "CMakeLists.txt").exists():
        return src
    dl = root / "sdist"
    dl.mkdir(parents=True, exist_ok=True)
    tgz = dl / f"fmu_manipulation_toolbox-{ver}.tar.gz"
    if not tgz.exists():
        run([sys.executable, "-m", "pip", "download", "--no-deps", "--no-binary", ":all:",
             f"{PACKAGE}=={ver}", "-d", dl])
    tmp = root / "unpack.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    with tarfile.open(tgz) as t:
        if hasattr(tarfile, "data_filter"):   # Python >= 3.11.4 (Debian 12's 3.11.2 has none)
            t.extractall(tmp, filter="data")
        else:   # the same guard by hand: regular files and directories inside tmp only
            for m in t.getmembers():
                if not (m.isfile() or m.isdir()) or m.name.startswith("/") or ".." in Path(m.name).parts:
                    sys.exit(f"build_container_runtime.py: {tgz.name} holds an unsafe member {m.name!r}")
            t.extractall(tmp)
    shutil.move(str(tmp / src.name), str(src))
    shutil.rmtree(tmp, ignore_errors=True)
    return src


def apply_fix(src: Path, ver: str) -> None:
    for rel, old, new in FIX:
        new = new.replace("{version}", ver)
        f = src / rel
        text = f.read_text()
        if new in text:
            continue  # applied already (the cached tree)
        if text.count(old) != 1:
            sys.exit(f"build_container_runtime.py: {rel} of this {PACKAGE} version does not hold the text the fix "
                     f"replaces ({text.count(old)} matches): check whether the version still needs it")
        f.write_text(text.replace(old, new))


MINGW_CC = "x86_64-w64-mingw32-gcc"
# the runtime's file per platform, where upstream's CMakeLists.txt writes it
LIBRARY = {"linux64": "container.so", "win64": "container.dll"}


def _win64_shim(root: Path) -> Path:
    """The shim folder of the win64 build (module docstring): include/Windows.h and
    lib/libImagehlp.a, for upstream's spellings on a case-sensitive file system."""
    shim = root / "win64-shim"
    (shim / "include").mkdir(parents=True, exist_ok=True)
    (shim / "lib").mkdir(parents=True, exist_ok=True)
    (shim / "include" / "Windows.h").write_text("#include <windows.h>  /* case-sensitive file systems */\n")
    cc = shutil.which(MINGW_CC)
    if cc is None:
        sys.exit(f"build_container_runtime.py: win64 needs {MINGW_CC} (Debian: gcc-mingw-w64-x86-64)")
    found = subprocess.run([cc, "-print-file-name=libimagehlp.a"], capture_output=True, text=True).stdout.strip()
    if not Path(found).is_file():
        sys.exit(f"build_container_runtime.py: {MINGW_CC} has no libimagehlp.a ({found!r})")
    link = shim / "lib" / "libImagehlp.a"
    if link.is_symlink() or link.exists():
        link.unlink()
    link.symlink_to(found)
    return shim


def build(cache=None, platform: str = "linux64") -> Path:
    """The fixed runtime for platform (linux64, win64): its path."""
    if platform not in LIBRARY:
        raise ValueError(f"build_container_runtime.py: no platform {platform!r} (linux64, win64)")
    ver = installed_version()
    root = cache_root(cache) / f"fmutool-{ver}"
    src = sources(root, ver)
    apply_fix(src, ver)
    bdir = root / ("build" if platform == "linux64" else f"build-{platform}")
    cmake = "/usr/bin/cmake" if Path("/usr/bin/cmake").exists() else "cmake"
    options = []
    if platform == "win64":
        shim = _win64_shim(root)
        options = ["-DCMAKE_SYSTEM_NAME=Windows", "-DCMAKE_SYSTEM_PROCESSOR=x86_64", f"-DCMAKE_C_COMPILER={MINGW_CC}",
                   # upstream's FMI sanity check is a try_run: the cross build runs it under Wine
                   f"-DCMAKE_CROSSCOMPILING_EMULATOR={_wine()}",
                   f"-DCMAKE_C_FLAGS=-I{shim / 'include'} -D__USE_MINGW_ANSI_STDIO=1",
                   f"-DCMAKE_SHARED_LINKER_FLAGS=-L{shim / 'lib'} -static-libgcc -s"]
    lib = src / "fmu_manipulation_toolbox" / "resources" / platform / LIBRARY[platform]
    # upstream's build regenerates its version header at every build, which recompiles and relinks
    # everything: a library built from the same fixes and options is taken as it is
    stamp = bdir / "stewartpneumatic.stamp"
    key = hashlib.sha256(repr((FIX, options, ver)).encode()).hexdigest()
    if lib.exists() and stamp.exists() and stamp.read_text() == key and lib.stat().st_mtime <= stamp.stat().st_mtime:
        return lib
    env = dict(os.environ, WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    if platform == "win64":
        env["WINEPREFIX"] = str(cache_root(cache) / "wineprefix")
        env.pop("DISPLAY", None)
    run([cmake, "-S", src / "container", "-B", bdir, "-DCMAKE_BUILD_TYPE=Release", "-DBUILD_TESTING=OFF", *options],
        stdout=subprocess.DEVNULL, env=env)
    # upstream's own warnings (e.g. MinGW-w64's format checker on %zu, which
    # __USE_MINGW_ANSI_STDIO provides) are its, not ours: the build's output is not shown
    r = subprocess.run([cmake, "--build", bdir, "--target", "container", "--parallel", str(os.cpu_count() or 2)],
                       capture_output=True, text=True, env=env)
    if r.returncode != 0 or not lib.exists():
        sys.exit(f"build_container_runtime.py: the {platform} build failed (exit {r.returncode}):\n"
                 + (r.stdout + r.stderr)[-4000:])
    stamp.write_text(key)
    return lib


def _wine() -> str:
    for w in ("/usr/lib/wine/wine64", shutil.which("wine64"), shutil.which("wine")):
        if w and Path(w).exists():
            return w
    sys.exit("build_container_runtime.py: the win64 build runs upstream's FMI check under Wine (Debian: wine64)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cache", type=Path)
    ap.add_argument("--platform", choices=sorted(LIBRARY), default="linux64")
    a = ap.parse_args(argv)
    print(build(a.cache, a.platform))


if __name__ == "__main__":
    main()
