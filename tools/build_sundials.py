#!/usr/bin/env python3
"""Build SUNDIALS 6.4.1 from Debian's source package, static and optimised, for one target.

The FMU links CVODE (and, for the Co-Simulation layer, ARKODE) statically. Windows has no SUNDIALS
package, and the FMU must carry the same SUNDIALS on every platform, so we build it ourselves from
the one source we can get from the package registries: Debian bookworm's source package
``sundials 6.4.1+dfsg1-3`` (the same version as the libsundials-dev the machine runs).

    source   apt-get source --download-only sundials=6.4.1+dfsg1-3   (needs a deb-src line;
             run.sh adds it), checked against the SHA-256 below, unpacked with dpkg-source -x
             (Debian's patches applied)
    build    CMake, static libraries only, -O3 (CMake's Release level: the serial N_Vector's
             loops vectorised, 6 % fewer instructions per Co-Simulation step than Debian's -O2;
             no -ffast-math, so the arithmetic is IEEE's, element by element, at either level),
             position-independent code,
             double precision, 64-bit index; packages: CVODE and ARKODE (each archive also carries
             the core, the serial N_Vector, the dense/band/sparse SUNMatrix, the direct and
             iterative SUNLinearSolvers and the SUNNonlinearSolvers, as upstream builds them)
    targets  linux64 (gcc) and win64 (x86_64-w64-mingw32-gcc, CMAKE_SYSTEM_NAME=Windows)
    cache    $SP_CACHE_DIR or ~/.cache/stewartpneumatic/  (never in git):
               debian-src/                        the downloaded source package
               sundials-6.4.1-src/                the unpacked, patched tree (shared by targets)
               sundials-6.4.1-<target>/build/     the CMake build tree (compile_commands.json)
               sundials-6.4.1-<target>/install/   the prefix: include/, lib/libsundials_*.a
               sundials-6.4.1-<target>/stamp.json the configuration; a matching stamp skips the build
             A file lock serialises concurrent builds of the same cache.

Python:  from tools.build_sundials import build_sundials; prefix = build_sundials("win64")
CLI:     python3 tools/build_sundials.py [--target linux64|win64 ...] [--cache-dir DIR] [--force]
         prints the install prefix of each target; --fetch-only downloads and checks the source
         package alone (run.sh does it before the build, so that a missing deb-src line fails first).
"""
from __future__ import annotations

import argparse
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

VERSION = "6.4.1"
DEBIAN_VERSION = "6.4.1+dfsg1-3"
ORIG_TARBALL = "sundials_6.4.1+dfsg1.orig.tar.xz"
# SHA-256 of Debian's orig tarball as apt fetched it (bookworm main); a changed archive is refused.
ORIG_SHA256 = "c61157f1d4be06c704bea40cb131eb63ba2dada161989071604d0a0959cdf04a"
DSC = f"sundials_{DEBIAN_VERSION}.dsc"

# Debian builds SUNDIALS with dpkg-buildflags' -O2 (debian/rules, CMake build type "None"). -O3
# vectorises the serial N_Vector's loops (the fused linear combinations of the Runge-Kutta stages)
# without changing any result: GCC keeps IEEE semantics without -ffast-math, and no target here
# contracts a*b+c into an FMA (baseline x86-64 has none).
C_FLAGS = "-O3"

TARGETS = {
    "linux64": {"cc": "gcc", "cmake": []},
    "win64": {"cc": "x86_64-w64-mingw32-gcc",
              "cmake": ["-DCMAKE_SYSTEM_NAME=Windows",
                        "-DCMAKE_SYSTEM_PROCESSOR=x86_64",
                        "-DCMAKE_FIND_ROOT_PATH=/usr/x86_64-w64-mingw32",
                        "-DCMAKE_FIND_ROOT_PATH_MODE_PROGRAM=NEVER",
                        "-DCMAKE_FIND_ROOT_PATH_MODE_LIBRARY=ONLY",
                        "-DCMAKE_FIND_ROOT_PATH_MODE_INCLUDE=ONLY"]},
}

CMAKE_OPTIONS = [
    "-DCMAKE_BUILD_TYPE=Release",
    f"-DCMAKE_C_FLAGS_RELEASE={C_FLAGS}",
    "-DCMAKE_POSITION_INDEPENDENT_CODE=ON",
    "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON",
    "-DCMAKE_INSTALL_LIBDIR=lib",
    "-DBUILD_STATIC_LIBS=ON",
    "-DBUILD_SHARED_LIBS=OFF",
    "-DBUILD_CVODE=ON",
    "-DBUILD_ARKODE=ON",
    "-DBUILD_CVODES=OFF",
    "-DBUILD_IDA=OFF",
    "-DBUILD_IDAS=OFF",
    "-DBUILD_KINSOL=OFF",
    "-DBUILD_FORTRAN_MODULE_INTERFACE=OFF",
    "-DEXAMPLES_ENABLE_C=OFF",
    "-DEXAMPLES_ENABLE_CXX=OFF",
    "-DEXAMPLES_INSTALL=OFF",
    "-DSUNDIALS_PRECISION=DOUBLE",
    "-DSUNDIALS_INDEX_SIZE=64",
    "-DENABLE_MPI=OFF",
    "-DENABLE_OPENMP=OFF",
    "-DENABLE_PTHREAD=OFF",
    "-DENABLE_LAPACK=OFF",
    "-DENABLE_KLU=OFF",
]

# The libraries the FMU links (all of them carry the core objects, see above).
LIBRARIES = ["sundials_cvode", "sundials_arkode", "sundials_nvecserial",
             "sundials_sunmatrixdense", "sundials_sunlinsoldense"]


def cache_root(cache_dir: Path | None = None) -> Path:
    if cache_dir:
        return Path(cache_dir)
    if os.environ.get("SP_CACHE_DIR"):
        return Path(os.environ["SP_CACHE_DIR"])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "stewartpneumatic"


def _run(cmd, cwd=None, quiet=False):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, text=True,
                       stdout=subprocess.PIPE if quiet else None, stderr=subprocess.STDOUT if quiet else None)
    if r.returncode != 0:
        if quiet and r.stdout:
            print(r.stdout[-4000:], file=sys.stderr)
        raise RuntimeError(f"command failed ({r.returncode}): {' '.join(str(c) for c in cmd)}")
    return r


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class _Lock:
    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.f = open(path, "w")

    def __enter__(self):
        fcntl.flock(self.f, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        fcntl.flock(self.f, fcntl.LOCK_UN)
        self.f.close()


def fetch_debian_source(root: Path, tool: str, package: str, version: str, tarball: str, dsc: str,
                        sha256: str, what: str, hint: str = "run.sh adds one") -> Path:
    """Debian's source package package=version in root/debian-src (downloaded once with
    apt-get source), its orig tarball checked by SHA-256; tool names the caller in messages."""
    d = root / "debian-src"
    orig = d / tarball
    if not (orig.exists() and (d / dsc).exists()):
        d.mkdir(parents=True, exist_ok=True)
        if not shutil.which("apt-get"):
            raise RuntimeError(f"{tool}: apt-get not found; {what} comes from "
                               f"Debian's source package (apt-get source {package})")
        try:
            _run(["apt-get", "source", "--download-only", f"{package}={version}"], cwd=d, quiet=True)
        except RuntimeError as e:
            raise RuntimeError(
                f"{e}\n{tool}: could not download Debian's source package {package}={version}. "
                f"It needs a deb-src line for bookworm ({hint}) and 'apt-get update'.") from None
    got = _sha256(orig)
    if got != sha256:
        raise RuntimeError(f"{tool}: {orig} has SHA-256 {got}, expected {sha256}")
    return d


def _safe_members(t: tarfile.TarFile, dest: Path) -> list:
    """The tarball's members if each is a plain file, directory or link that stays inside dest
    (no absolute or '..' path, no link out of dest, no device); else RuntimeError naming it."""
    dest = dest.resolve()
    members = t.getmembers()
    for m in members:
        target = (dest / m.name).resolve()
        bad = (m.name.startswith("/") or not target.is_relative_to(dest)
               or not (m.isfile() or m.isdir() or m.issym() or m.islnk()))
        if m.issym() or m.islnk():
            link = (target.parent / m.linkname) if m.issym() else (dest / m.linkname)
            bad = bad or m.linkname.startswith("/") or not link.resolve().is_relative_to(dest)
        if bad:
            raise RuntimeError(f"{t.name}: member {m.name!r} would leave {dest} or is not a plain file")
    return members


def extract_orig(tarball: Path, src: Path) -> None:
    """The orig tarball's one top-level directory unpacked as src (through src.tmp)."""
    tmp = src.with_name(src.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    with tarfile.open(tarball) as t:
        if hasattr(tarfile, "data_filter"):  # Python >= 3.11.4 / 3.12 (PEP 706)
            t.extractall(tmp, filter="data")
        else:  # Debian 12's Python 3.11.2: the same refusals as the "data" filter, checked by hand
            t.extractall(tmp, members=_safe_members(t, tmp))
    top = list(tmp.iterdir())
    if len(top) != 1 or not top[0].is_dir():
        raise RuntimeError(f"{tarball}: expected one top-level folder, found {[p.name for p in top]}")
    (inner,) = top
    inner.rename(src)
    tmp.rmdir()


def fetch_source(root: Path) -> Path:
    """The Debian source package in root/debian-src (downloaded once), checked by SHA-256."""
    return fetch_debian_source(root, "build_sundials", "sundials", DEBIAN_VERSION, ORIG_TARBALL, DSC, ORIG_SHA256,
                               "the SUNDIALS source", "run.sh adds /etc/apt/sources.list.d/stewartpneumatic-deb-src.sources")


def unpack_source(root: Path) -> Path:
    """The patched source tree root/sundials-6.4.1-src (dpkg-source -x applies Debian's patches)."""
    src = root / f"sundials-{VERSION}-src"
    if (src / ".unpacked").exists():
        return src
    d = fetch_source(root)
    if src.exists():
        shutil.rmtree(src)
    if shutil.which("dpkg-source"):
        _run(["dpkg-source", "--no-check", "-x", d / DSC, src], quiet=True)
    else:  # no dpkg-dev: the orig tarball alone (Debian's patches touch only tests and CMake paths)
        extract_orig(d / ORIG_TARBALL, src)
    (src / ".unpacked").write_text(DEBIAN_VERSION + "\n")
    return src


def target_dir(target: str, cache_dir: Path | None = None) -> Path:
    return cache_root(cache_dir) / f"sundials-{VERSION}-{target}"


def _config(target: str) -> dict:
    t = TARGETS[target]
    cc = shutil.which(t["cc"])
    if not cc:
        raise RuntimeError(f"build_sundials: compiler {t['cc']} for target {target} not found")
    ver = subprocess.run([cc, "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    return {"version": DEBIAN_VERSION, "sha256": ORIG_SHA256, "target": target, "cc": cc,
            "cc_version": ver, "cmake": CMAKE_OPTIONS + t["cmake"]}


def build_sundials(target: str = "linux64", cache_dir: Path | None = None, force: bool = False,
                   jobs: int | None = None) -> Path:
    """Build (or reuse) SUNDIALS for target; returns the install prefix (include/, lib/)."""
    if target not in TARGETS:
        raise ValueError(f"unknown target {target!r}; known: {', '.join(TARGETS)}")
    root = cache_root(cache_dir)
    tdir = target_dir(target, cache_dir)
    prefix, build = tdir / "install", tdir / "build"
    stamp = tdir / "stamp.json"
    config = _config(target)
    with _Lock(root / ".lock"):
        if not force and stamp.exists() and json.loads(stamp.read_text()) == config and \
                all((prefix / "lib" / lib_name(target, l)).exists() for l in LIBRARIES):
            return prefix
        src = unpack_source(root)
        shutil.rmtree(tdir, ignore_errors=True)
        cmake = "/usr/bin/cmake" if Path("/usr/bin/cmake").exists() else (shutil.which("cmake") or "cmake")
        _run([cmake, "-S", src, "-B", build, f"-DCMAKE_C_COMPILER={config['cc']}",
              f"-DCMAKE_INSTALL_PREFIX={prefix}", *config["cmake"]], quiet=True)
        _run([cmake, "--build", build, "--parallel", str(jobs or os.cpu_count() or 2)], quiet=True)
        _run([cmake, "--install", build], quiet=True)
        missing = [l for l in LIBRARIES if not (prefix / "lib" / lib_name(target, l)).exists()]
        if missing:
            raise RuntimeError(f"build_sundials: {target} build did not produce {missing}")
        stamp.write_text(json.dumps(config, indent=1) + "\n")
    return prefix


def lib_name(target: str, lib: str) -> str:
    # CMake names static libraries lib<name>.a for gcc and for MinGW alike.
    return f"lib{lib}.a"


def source_tree(cache_dir: Path | None = None) -> Path:
    """The unpacked source tree (for the FMU's sources/ and the licence)."""
    with _Lock(cache_root(cache_dir) / ".lock"):
        return unpack_source(cache_root(cache_dir))


def cli(build, doc: str, targets, fetch=None) -> None:
    """The command line of a cached build: build(target, cache_dir, force, jobs) per --target;
    --fetch-only: fetch(cache_root) alone (the source package downloaded and checked)."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", action="append", choices=sorted(targets),
                    help="target platform (repeatable; default linux64)")
    ap.add_argument("--cache-dir", type=Path, default=None)
    ap.add_argument("--force", action="store_true", help="rebuild even if the cache matches")
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--fetch-only", action="store_true",
                    help="only download (once) and check the source package, then print its folder")
    a = ap.parse_args()
    try:
        if a.fetch_only:
            with _Lock(cache_root(a.cache_dir) / ".lock"):
                print(fetch(cache_root(a.cache_dir)))
            return
        for t in a.target or ["linux64"]:
            print(build(t, a.cache_dir, a.force, a.jobs))
    except RuntimeError as e:
        sys.exit(str(e))


def main() -> None:
    cli(build_sundials, __doc__, TARGETS, fetch_source)


if __name__ == "__main__":
    main()
