#!/usr/bin/env python3
"""Build one deterministic C math library, musl 1.2.3's libm, static, for one target.

Why: the same C code must give the same bits on linux64 and win64. glibc's libm (which picks FMA or
non-FMA variants of sin/cos/exp/pow at run time) and MinGW-w64's libmingwex/msvcrt round sin, cos,
acos, exp, tanh and pow differently in the last bit, and the adaptive integrators then take
different steps (issue 10). Linking musl's portable C implementations into both binaries, ahead of
the system's libm, makes every math call of the model AND of SUNDIALS run the same instructions
on both platforms (x86-64, SSE2 doubles, no FMA contraction: plain IEEE-754 arithmetic).

Why musl and not openlibm: openlibm, the first choice, is packaged by no Debian release we can reach
(bookworm, trixie, sid: no source package `openlibm`, no `libopenlibm-dev`). musl's libm comes from
the same FreeBSD msun / ARM optimized-routines lineage, is MIT-licensed, plain C for every double
function we use, and Debian bookworm ships its source (`musl 1.2.3-1`, no Debian patches).

    source   apt-get source --download-only musl=1.2.3-1 (needs the deb-src line run.sh adds),
             the orig tarball checked against the SHA-256 below, unpacked (Debian has no patches)
    subset   src/math/*.c, the generic C files only (no src/math/x86_64/ assembly or inline asm):
             the same set on every target. Each is compiled through a two-line wrapper
             sp_hidden/<name>.c ("#include "sp_libm_prelude.h"" + "#include "../src/math/<name>.c""):
             the prelude includes the C library's own headers first and then makes every
             definition that follows hidden (#pragma GCC visibility), so inside a shared object
             built from the FMU's sources/ with no extra flags (fmpy's build_platform_binary) the
             calls bind to musl's sin/cos/... and not, by ELF symbol interposition, to the host's
             libm.so that the importing process has loaded. One line of musl's private libm.h is
             rewritten (<endian.h>, which MinGW and macOS lack, becomes the compiler's byte order).
    build    -O2 -fPIC, nothing else (no -frounding-math, no -ffast-math: results in the default
             rounding mode equal those of any -O level, which is what lets the sources/ build
             reproduce the shipped binary bit for bit); a static archive libsp_musl_m.a whose
             members the linker pulls on demand; compile_commands.json for tools/fmu_sources.py.
    targets  linux64 (gcc), win64 (x86_64-w64-mingw32-gcc)
    cache    $SP_CACHE_DIR or ~/.cache/stewartpneumatic/ (the same root as SUNDIALS'; never in git):
               debian-src/                  the downloaded source package
               musl-1.2.3-src/              the unpacked tree
               musl-1.2.3-libm/             the prepared tree that is compiled and that sources/
                                            carries: src/math/*.c *.h (verbatim), src/math/libm.h
                                            and fp_arch.h (musl's private headers, libm.h with the
                                            one rewrite), sp_hidden/*.c and sp_libm_prelude.h
               musl-1.2.3-<target>/         obj/, lib/libsp_musl_m.a, compile_commands.json, stamp.json

Python:  from tools.build_libm import build_libm; prefix = build_libm("win64")
CLI:     python3 tools/build_libm.py [--target linux64|win64 ...] [--force]
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from build_sundials import _Lock, cache_root, cli, extract_orig, fetch_debian_source  # noqa: E402

VERSION = "1.2.3"
DEBIAN_VERSION = "1.2.3-1"
ORIG_TARBALL = "musl_1.2.3.orig.tar.gz"
# SHA-256 of Debian's orig tarball as apt fetched it (bookworm main); a changed archive is refused.
ORIG_SHA256 = "7d5b0b6062521e4627e099e4c9dc8248d32a30285e959b7eecaa780cf8cfd4a4"
DSC = f"musl_{DEBIAN_VERSION}.dsc"
LIBRARY = "libsp_musl_m.a"
PREPARED = f"musl-{VERSION}-libm"        # also the directory name inside the FMU's sources/
C_FLAGS = ["-O2", "-fPIC"]
PREPARE_VERSION = 2   # bump when prepare() changes: the stamp then differs and the tree is redone

TARGETS = {"linux64": {"cc": "gcc", "ar": "ar"},
           "win64": {"cc": "x86_64-w64-mingw32-gcc", "ar": "x86_64-w64-mingw32-ar"}}

PRELUDE = """\
/* StewartPneumatic (tools/build_libm.py): compiles one of musl 1.2.3's src/math files with hidden
   visibility. The C library's headers come first, with their default visibility, so that the
   declarations of sin, cos, ... there stay as they are; every definition after the pragma is
   hidden: the FMU's calls bind to these functions inside the binary, never to the host's libm. */
#include <stdint.h>
#include <float.h>
#include <limits.h>
#include <fenv.h>
#include <math.h>
#if (defined(__GNUC__) || defined(__clang__)) && !defined(_WIN32) && !defined(__CYGWIN__)
#pragma GCC visibility push(hidden)
#define hidden __attribute__((__visibility__("hidden")))
#else
#define hidden
#endif
/* musl's own <features.h> macro (src/include/features.h), for the few files that alias */
#define SP_MUSL_STR(x) #x   /* one level more than musl's #old: the alias names the renamed kernel */
#define weak_alias(old, new) extern __typeof(old) new __attribute__((__weak__, __alias__(SP_MUSL_STR(old))))
"""

# musl's generic fma.c needs musl's internal atomic.h (a_clz_64) and the architecture layer behind
# it; nothing in the FMU calls fma (x86-64 without -mfma, no contraction), so it stays out.
EXCLUDED = {"fma.c": "needs musl's internal atomic.h; fma is not called"}
FEATURES_FROM = "#include <features.h>\n"
FEATURES_TO = "/* <features.h> (musl's 'hidden'): sp_hidden/sp_libm_prelude.h defines it */\n"

ENDIAN_FROM = "#include <endian.h>\n"
ENDIAN_TO = """\
/* StewartPneumatic (tools/build_libm.py): the byte order from the compiler (MinGW and macOS have
   no <endian.h>); musl uses it only for the long double layout */
#define __LITTLE_ENDIAN 1234
#define __BIG_ENDIAN 4321
#if defined(__BYTE_ORDER__) && defined(__ORDER_BIG_ENDIAN__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
#define __BYTE_ORDER __BIG_ENDIAN
#else
#define __BYTE_ORDER __LITTLE_ENDIAN
#endif
"""


def fetch_source(root: Path) -> Path:
    return fetch_debian_source(root, "build_libm", "musl", DEBIAN_VERSION, ORIG_TARBALL, DSC, ORIG_SHA256,
                               "musl's source")


def unpack_source(root: Path) -> Path:
    src = root / f"musl-{VERSION}-src"
    if (src / ".unpacked").exists():
        return src
    d = fetch_source(root)
    shutil.rmtree(src, ignore_errors=True)
    extract_orig(d / ORIG_TARBALL, src)
    (src / ".unpacked").write_text(DEBIAN_VERSION + "\n")
    return src


def kernel_renames(libm_h: str) -> str:
    """musl's internal kernels (__sin, __cos, __tan, ... declared hidden in libm.h) share names with
    glibc's <math.h> declarations of its own aliases (double __sin(double)) but not their types.
    After the host headers, the prelude renames every one of them (the list is read from libm.h)
    to sp_musl_<name>: hidden symbols, so no other code can see the new names either."""
    names = sorted(set(re.findall(r"^hidden [^(;]*?\b(__\w+)\(", libm_h, re.M)))
    if not {"__sin", "__cos", "__rem_pio2"} <= set(names):
        raise RuntimeError("build_libm: libm.h no longer declares the kernels __sin, __cos, __rem_pio2")
    return ("/* musl's kernels renamed after the host headers (tools/build_libm.py kernel_renames) */\n"
            + "".join(f"#define {n} sp_musl_{n[2:]}\n" for n in names))


def math_files(src: Path) -> list:
    """The generic C files of src/math (not the per-architecture subdirectories)."""
    return sorted(p.name for p in (src / "src" / "math").glob("*.c") if p.name not in EXCLUDED)


def prepare(root: Path) -> Path:
    """The prepared tree root/musl-1.2.3-libm (see the module docstring); rebuilt when absent."""
    p = root / PREPARED
    if (p / ".prepared").exists() and (p / ".prepared").read_text() == f"{DEBIAN_VERSION} {PREPARE_VERSION}\n":
        return p
    src = unpack_source(root)
    shutil.rmtree(p, ignore_errors=True)
    (p / "src" / "math").mkdir(parents=True)
    (p / "sp_hidden").mkdir()
    for f in sorted((src / "src" / "math").glob("*.[ch]")):
        if f.name in EXCLUDED:
            continue
        text = f.read_bytes()
        if f.suffix == ".h" and FEATURES_FROM.encode() in text:
            # the data headers' <features.h> (only for 'hidden'): MinGW and macOS have none
            if text.count(FEATURES_FROM.encode()) != 1:
                raise RuntimeError(f"build_libm: {f}: more than one <features.h>")
            text = text.replace(FEATURES_FROM.encode(), FEATURES_TO.encode())
        (p / "src" / "math" / f.name).write_bytes(text)
    libm_h = (src / "src" / "internal" / "libm.h").read_text()
    if libm_h.count(ENDIAN_FROM) != 1:
        raise RuntimeError("build_libm: src/internal/libm.h: expected one '#include <endian.h>'")
    (p / "src" / "math" / "libm.h").write_text(libm_h.replace(ENDIAN_FROM, ENDIAN_TO))
    shutil.copyfile(src / "arch" / "generic" / "fp_arch.h", p / "src" / "math" / "fp_arch.h")
    shutil.copyfile(src / "COPYRIGHT", p / "COPYRIGHT")
    (p / "sp_hidden" / "sp_libm_prelude.h").write_text(PRELUDE + kernel_renames(libm_h))
    for name in math_files(src):
        (p / "sp_hidden" / name).write_text(
            f'/* musl {VERSION} src/math/{name}, hidden (tools/build_libm.py) */\n'
            f'#include "sp_libm_prelude.h"\n#include "../src/math/{name}"\n')
    (p / ".prepared").write_text(f"{DEBIAN_VERSION} {PREPARE_VERSION}\n")
    return p


def target_dir(target: str, cache_dir: Path | None = None) -> Path:
    return cache_root(cache_dir) / f"musl-{VERSION}-{target}"


def prepared_tree(cache_dir: Path | None = None) -> Path:
    root = cache_root(cache_dir)
    with _Lock(root / ".lock"):
        return prepare(root)


def _config(target: str) -> dict:
    t = TARGETS[target]
    cc, ar = shutil.which(t["cc"]), shutil.which(t["ar"])
    if not (cc and ar):
        raise RuntimeError(f"build_libm: {t['cc']} / {t['ar']} for target {target} not found")
    ver = subprocess.run([cc, "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    return {"version": DEBIAN_VERSION, "sha256": ORIG_SHA256, "target": target, "cc": cc, "ar": ar,
            "cc_version": ver, "cflags": C_FLAGS, "prelude": PRELUDE, "endian": ENDIAN_TO,
            "prepare": PREPARE_VERSION}


def build_libm(target: str = "linux64", cache_dir: Path | None = None, force: bool = False,
               jobs: int | None = None) -> Path:
    """Build (or reuse) the static musl libm for target; returns its directory (lib/, obj/,
    compile_commands.json)."""
    if target not in TARGETS:
        raise ValueError(f"unknown target {target!r}; known: {', '.join(TARGETS)}")
    root = cache_root(cache_dir)
    tdir = target_dir(target, cache_dir)
    lib, stamp = tdir / "lib" / LIBRARY, tdir / "stamp.json"
    config = _config(target)
    with _Lock(root / ".lock"):
        if not force and stamp.exists() and json.loads(stamp.read_text()) == config and lib.exists():
            return tdir
        p = prepare(root)
        shutil.rmtree(tdir, ignore_errors=True)
        (tdir / "obj").mkdir(parents=True)
        (tdir / "lib").mkdir()
        wrappers = sorted((p / "sp_hidden").glob("*.c"))
        commands = []
        for w in wrappers:
            obj = tdir / "obj" / (w.stem + ".o")
            args = [config["cc"], *C_FLAGS, "-c", str(w), "-o", str(obj)]
            commands.append({"directory": str(tdir), "file": str(w), "output": str(obj), "arguments": args})

        def compile_one(c):
            r = subprocess.run(c["arguments"], cwd=c["directory"], capture_output=True, text=True)
            return c, r

        print(f"+ build_libm {target}: {len(commands)} files of musl {VERSION} src/math with "
              f"{Path(config['cc']).name} {' '.join(C_FLAGS)}", flush=True)
        with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 2) as ex:
            for c, r in ex.map(compile_one, commands):
                if r.returncode != 0:
                    raise RuntimeError(f"build_libm: {' '.join(c['arguments'])} failed:\n{r.stderr[-3000:]}")
        r = subprocess.run([config["ar"], "rcs", str(lib), *(c["output"] for c in commands)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"build_libm: {config['ar']} failed: {r.stderr[-2000:]}")
        (tdir / "compile_commands.json").write_text(json.dumps(commands, indent=1) + "\n")
        stamp.write_text(json.dumps(config, indent=1) + "\n")
    return tdir


def main() -> None:
    cli(build_libm, __doc__, TARGETS, fetch_source)


if __name__ == "__main__":
    main()
