"""The build tools' own checks (issue 18): the source tarballs unpack on Debian 12's Python 3.11.2,
which lacks tarfile's extraction filters (PEP 706, from 3.11.4 / 3.12), with the same refusals."""
import io
import os
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import build_sundials  # noqa: E402


def _tarball(path: Path, members):
    """members: (name, kind, payload) with kind 'file', 'dir', 'sym' (payload: the link target)."""
    with tarfile.open(path, "w:xz") as t:
        for name, kind, payload in members:
            info = tarfile.TarInfo(name)
            if kind == "file":
                data = payload.encode()
                info.size = len(data)
                t.addfile(info, io.BytesIO(data))
            elif kind == "dir":
                info.type = tarfile.DIRTYPE
                t.addfile(info)
            else:
                info.type, info.linkname = tarfile.SYMTYPE, payload
                t.addfile(info)
    return path


GOOD = [("pkg-1.0", "dir", ""), ("pkg-1.0/src", "dir", ""), ("pkg-1.0/src/a.c", "file", "int a;\n"),
        ("pkg-1.0/src/b.c", "sym", "a.c")]


@pytest.fixture(params=["python's filter", "by hand (Python < 3.11.4)"])
def extraction(request, monkeypatch):
    if request.param.startswith("by hand"):
        monkeypatch.delattr(tarfile, "data_filter", raising=False)
    return request.param


# by hand, Python >= 3.12 warns that 3.14 will filter by default: the warning is for the path we
# take only where the filter is missing
@pytest.mark.filterwarnings("ignore:Python 3.14 will, by default, filter:DeprecationWarning")
def test_orig_tarball_unpacks_with_either_extraction(tmp_path, extraction):
    tb = _tarball(tmp_path / "good.tar.xz", GOOD)
    src = tmp_path / "src"
    build_sundials.extract_orig(tb, src)
    assert (src / "src" / "a.c").read_text() == "int a;\n"
    assert (src / "src" / "b.c").is_symlink() and (src / "src" / "b.c").read_text() == "int a;\n"


@pytest.mark.parametrize("bad", [("pkg-1.0/../../evil.c", "file", "x"), ("/evil.c", "file", "x"),
                                 ("pkg-1.0/link", "sym", "/etc/passwd"),
                                 ("pkg-1.0/link", "sym", "../../outside")])
@pytest.mark.filterwarnings("ignore:Python 3.14 will, by default, filter:DeprecationWarning")
def test_orig_tarball_leaving_its_folder_is_refused(tmp_path, extraction, bad):
    tb = _tarball(tmp_path / "bad.tar.xz", GOOD[:1] + [bad])
    with pytest.raises((RuntimeError, tarfile.TarError)):
        build_sundials.extract_orig(tb, tmp_path / "src")
    # nothing written outside the unpacking folder (Python's filter strips a leading '/' and the
    # one-folder check then refuses the tarball; by hand it is refused at once)
    assert not (tmp_path / "evil.c").exists() and not (tmp_path / "outside").exists()
    assert not Path("/evil.c").exists()


def _fake_clang(tmp_path, major, with_runtimes):
    """A `clang` on PATH whose version is major and whose resource dir has (or lacks) the
    sanitizer and libFuzzer archives."""
    res = tmp_path / "resource"
    (res / "lib" / "linux").mkdir(parents=True)
    if with_runtimes:
        for f in ("libclang_rt.fuzzer-x86_64.a", "libclang_rt.asan-x86_64.a", "libclang_rt.asan_static-x86_64.a"):
            (res / "lib" / "linux" / f).write_bytes(b"!<arch>\n")
    bindir = tmp_path / "bin"
    bindir.mkdir()
    clang = bindir / "clang"
    clang.write_text(f"#!/bin/sh\ncase \"$1\" in -print-resource-dir) echo {res} ;; -dumpversion) echo {major}.0.1 ;; "
                     f"*) exec /usr/bin/clang \"$@\" ;; esac\n")
    clang.chmod(0o755)
    return bindir


def test_run_sh_names_compiler_rt_of_the_installed_clang(tmp_path):
    """run.sh derives compiler-rt's Debian package from the clang it finds (libclang-rt-<major>-dev)
    and, when it cannot install (SP_NO_INSTALL=1, as for a user who is not root), stops at once
    naming the missing archives and the package, before any build."""
    bindir = _fake_clang(tmp_path, 99, with_runtimes=False)
    env = dict(os.environ, PATH=f"{bindir}:{os.environ['PATH']}", SP_NO_INSTALL="1")
    r = subprocess.run(["bash", str(ROOT / "run.sh"), "check"], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "libclang-rt-99-dev" in r.stderr and "libclang_rt.fuzzer-x86_64.a" in r.stderr, r.stderr
    assert "apt-get install --no-install-recommends" in r.stderr and "libclang-rt-99-dev" in r.stderr.splitlines()[-1]


def test_run_sh_check_passes_where_everything_is_installed(tmp_path):
    """On a machine run.sh has set up (CI's), its check finds every package; with a clang whose
    runtimes are there, compiler-rt is not asked for."""
    bindir = _fake_clang(tmp_path, 99, with_runtimes=True)
    env = dict(os.environ, PATH=f"{bindir}:{os.environ['PATH']}", SP_NO_INSTALL="1")
    r = subprocess.run(["bash", str(ROOT / "run.sh"), "check"], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0 and "every system package is there" in r.stdout, r.stdout + r.stderr
