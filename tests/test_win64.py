"""The win64 DLL under Wine against the linux64 binary, driven by one C host program
(tests/c/fmu_host.c) compiled twice: with x86_64-w64-mingw32-gcc (LoadLibrary/GetProcAddress, run
by Debian's wine64, headless) and with gcc (dlopen/dlsym). Both run the same case file: ME
derivatives, event indicators, outputs and Jacobian at a set of states; the default 5 s scenario's
input sequence replayed through fmi2DoStep (with the stick-slip events it causes); FMU state
get/set, serialization, damaged buffers; the glue's bad-input answers. A serialized FMU state
crosses platforms both ways and the replay continues from it.

Skips (with the reason) only where MinGW-w64 or Wine is not installed; ./run.sh installs both.

Agreement. Both binaries are the same C code compiled by the same GCC 12.2 for x86-64 (SSE2
doubles, no x87, no FMA contraction), so every +, -, *, /, sqrt is the same IEEE-754 operation;
and every math function (sin, cos, sincos, acos, exp, expm1, tanh, pow, ... of the model and of
SUNDIALS' step-size control) is the same C code too: musl 1.2.3's libm, linked statically into
both binaries ahead of the system's libm (tools/build_libm.py; test_libm.py checks that neither
binary imports a math function from libm.so.6 or msvcrt.dll). Before that, glibc and
MinGW/msvcrt rounded sin/cos/acos/exp/tanh/pow differently in the last bit, and the adaptive
integrators took different steps after ~126 steps of the replay (6e-7 m apart).
- The issue's bound is 1e-9 relative to each quantity's scale (1e7 times a last-bit difference,
  far below anything physical); each comparison checks it first, so a failure shows its size.
- What is asserted beyond it: the results are bit for bit the same (ME evaluations, the 5000-step
  CS replay with its stick-slip events, the continuation after a cross-platform resume). With one
  math library there is nothing left that may round differently, so any difference at all means
  a call escaped to a platform's own libm (or a compiler flag differs) and is a regression.
- FMU state transfer: exact. The states a binary reads back from the other platform's serialized
  state equal, bit for bit, those the writer had (the format is explicit little-endian).
"""
import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

ROOT = Path(__file__).resolve().parents[1]
HOST_SRC = ROOT / "tests" / "c" / "fmu_host.c"
MINGW_CC = "x86_64-w64-mingw32-gcc"
RTOL = 1e-9
N_STEPS, H, MID = 5000, 1e-3, 2500
FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR = 0, 1, 2, 3


def wine_exe():
    for c in ("/usr/lib/wine/wine64", shutil.which("wine64"), shutil.which("wine")):
        if c and Path(c).exists():
            return c
    return None


def _hex(x: float) -> str:
    return struct.pack("<d", float(x))[::-1].hex()


def _unhex(h: str) -> float:
    return struct.unpack("<d", bytes.fromhex(h)[::-1])[0]


def fmi_headers():
    import fmpy
    return Path(fmpy.__file__).parent / "c-code"


@pytest.fixture(scope="module")
def tools():
    missing = []
    if not shutil.which(MINGW_CC):
        missing.append(f"{MINGW_CC} (Debian package gcc-mingw-w64-x86-64)")
    if not wine_exe():
        missing.append("wine64 (Debian package wine64)")
    if missing:
        reason = "win64 test needs " + " and ".join(missing) + "; ./run.sh installs them when run as root"
        print("SKIP:", reason)
        pytest.skip(reason)
    return wine_exe()


@pytest.fixture(scope="module")
def hosts(tools, tmp_path_factory):
    d = tmp_path_factory.mktemp("fmu_host")
    flags = ["-O2", "-Wall", "-Wextra", "-Werror", "-std=c99", f"-I{fmi_headers()}"]
    subprocess.run(["gcc", *flags, str(HOST_SRC), "-o", str(d / "fmu_host"), "-ldl"], check=True)
    subprocess.run([MINGW_CC, *flags, str(HOST_SRC), "-o", str(d / "fmu_host.exe"), "-static"], check=True)
    return d


def default_scenario_inputs(fmu_path):
    """The voltages u[1..6] the default scenario's controller applies at every 1 ms step (linux64
    closed loop), replayed open loop by the hosts."""
    import sys
    sys.path.insert(0, str(ROOT / "examples"))
    from default_scenario import simulate_closed_loop
    rec, _, _ = simulate_closed_loop(N_STEPS * H, fmu_path=fmu_path, interface="cs")
    return np.column_stack([rec[f"u[{i}]"] for i in range(1, 7)])[:N_STEPS]


@pytest.fixture(scope="module")
def case(fmu_path, unzipped, tmp_path_factory):
    md = read_model_description(str(unzipped))
    byname = {v.name: v for v in md.modelVariables}
    states = [d.variable.derivative.valueReference for d in md.derivatives]
    ders = [d.variable.valueReference for d in md.derivatives]
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    bools = [v for v in md.modelVariables if v.causality == "output" and v.type == "Boolean"]
    nx, nz, n_in = len(states), md.numberOfEventIndicators, len(inputs)
    lines = [f"guid {md.guid}", "resource RESOURCE", f"nx {nx} nz {nz}",
             "states", str(nx), *map(str, states), "derivatives", str(nx), *map(str, ders),
             "inputs", str(n_in), *(str(v.valueReference) for v in inputs),
             "outputs", str(len(outputs)), *(str(v.valueReference) for v in outputs),
             "booleans", str(len(bools)), *(str(v.valueReference) for v in bools),
             "start 2", f"{byname['cs.rtol'].valueReference} {_hex(1e-6)}",
             f"{byname['cs.atol'].valueReference} {_hex(1e-6)}"]
    # ME points: inputs and state offsets (in units of each state's nominal) from a fixed-seed
    # generator, small enough to stay inside the physical domain
    rng = np.random.default_rng(10)
    k_me = 12
    lines.append(f"me {k_me}")
    scale_in = np.array([2.0 if v.name.startswith("u[") else 20.0 if v.name.startswith("F_ext") else 2.0
                         for v in inputs])
    for _ in range(k_me):
        lines.append(" ".join(_hex(x) for x in rng.uniform(-1, 1, n_in) * scale_in))
        lines.append(" ".join(_hex(x) for x in rng.uniform(-1, 1, nx) * 2e-3))
    u = default_scenario_inputs(fmu_path)
    lines.append(f"cs {N_STEPS} h {_hex(H)} mid {MID}")
    u_vr = [byname[f"u[{i}]"].valueReference for i in range(1, 7)]
    col = {v.valueReference: j for j, v in enumerate(inputs)}
    full = np.zeros((N_STEPS, n_in))
    for i, vr in enumerate(u_vr):
        full[:, col[vr]] = u[:, i]
    lines += [" ".join(_hex(x) for x in row) for row in full]
    # bad input: a state VR is not a calculated output; states outside the domain
    names = [d.variable.derivative.name for d in md.derivatives]
    bad_x = [(names.index("leg[4].p_d"), 1e9),     # chamber pressure far beyond any supply
             (names.index("leg[2].d"), 1.0)]       # leg longer than d_max + margin
    lines.append(f"bad {byname['pose.z'].valueReference} 99999 {len(bad_x)}")
    lines += [f"{i} {_hex(v)}" for i, v in bad_x]
    text = "\n".join(lines) + "\n"
    d = tmp_path_factory.mktemp("case")
    (d / "case_linux.txt").write_text(text.replace("RESOURCE", (unzipped / "resources").as_uri()))
    win_res = "file:///Z:" + str(unzipped / "resources").replace(os.sep, "/")
    (d / "case_win.txt").write_text(text.replace("RESOURCE", win_res))
    return {"dir": d, "outputs": [v.name for v in outputs], "booleans": [v.name for v in bools],
            "units": [v.unit for v in outputs],
            "nx": nx, "nz": nz, "k_me": k_me}


def winpath(p: Path) -> str:
    return "Z:" + str(p).replace("/", "\\")


def run_linux(hosts, unzipped, case, mode, state, case_file="case_linux.txt"):
    so = unzipped / "binaries" / "linux64" / "StewartPneumatic.so"
    r = subprocess.run([str(hosts / "fmu_host"), str(so), str(case["dir"] / case_file), mode, str(state)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return parse(r.stdout)


def run_wine(tools, hosts, unzipped, case, mode, state):
    dll = unzipped / "binaries" / "win64" / "StewartPneumatic.dll"
    assert dll.exists(), "the FMU has no binaries/win64 although MinGW-w64 is installed: rebuild it"
    import sys
    sys.path.insert(0, str(ROOT / "tools"))
    from build_sundials import cache_root
    prefix = cache_root() / "wineprefix"
    prefix.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, WINEPREFIX=str(prefix), WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    env.pop("DISPLAY", None)
    r = subprocess.run([tools, str(hosts / "fmu_host.exe"), winpath(dll), winpath(case["dir"] / "case_win.txt"),
                        mode, winpath(state)], capture_output=True, text=True, timeout=900, env=env)
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-3000:])
    return parse(r.stdout)


def parse(out: str):
    nums, statuses, misc = {}, [], {}
    for line in out.splitlines():
        p = line.split()
        if not p:
            continue
        if p[0] == "status":
            statuses.append((p[1], int(p[2])))
        elif len(p) >= 2 and p[1].lstrip("-").isdigit() and all(len(x) == 16 for x in p[2:]) and len(p) > 2:
            nums[(p[0], int(p[1]))] = np.array([_unhex(x) for x in p[2:]])
        else:
            misc[p[0]] = p[1] if len(p) > 1 else ""
    assert "end" in misc, out[-2000:]
    return {"nums": nums, "status": statuses, "misc": misc}


def series(res, tag):
    keys = sorted(k for k in res["nums"] if k[0] == tag)
    return np.array([k[1] for k in keys]), np.stack([res["nums"][k] for k in keys])


def max_rel(a, b):
    """Largest |a - b| over each column's range max|a| (columns: variables over records)."""
    scale = np.maximum(np.max(np.abs(a), axis=0), np.max(np.abs(b), axis=0))
    scale[scale == 0] = 1.0
    return float(np.max(np.abs(a - b) / scale))


@pytest.fixture(scope="module")
def runs(tools, hosts, unzipped, case):
    d = case["dir"]
    lin = run_linux(hosts, unzipped, case, "run", d / "state_linux.bin")
    win = run_wine(tools, hosts, unzipped, case, "run", d / "state_win.bin")
    return {"linux": lin, "win": win,
            "linux_from_win": run_linux(hosts, unzipped, case, "resume", d / "state_win.bin"),
            "win_from_linux": run_wine(tools, hosts, unzipped, case, "resume", d / "state_linux.bin"),
            "linux_from_linux": run_linux(hosts, unzipped, case, "resume", d / "state_linux.bin")}


def test_both_platforms_return_the_same_statuses(runs):
    lin, win = runs["linux"]["status"], runs["win"]["status"]
    assert lin == win
    st = dict(lin)  # last value of each label
    assert st["me_instantiate_init"] == FMI_OK and st["cs_instantiate_init"] == FMI_OK
    assert st["me_fmustate_restored"] == 1 and st["me_free_fmustate_nulls"] == 1
    assert st["cs_damaged_buffers_accepted"] == 0
    assert st["cs_serialize_short_buffer"] == FMI_ERROR
    assert st["bad_wrong_guid_refused"] == 1 and st["bad_input_not_applied"] == 1
    for label in ("bad_nan_input", "bad_inf_input", "bad_unknown_vr_get", "bad_unknown_vr_set",
                  "bad_set_calculated_output", "bad_negative_step", "bad_wrong_communication_point",
                  "bad_get_derivatives_on_cs", "bad_null_fmustate_out", "bad_deserialize_null",
                  "bad_exit_init_never_entered", "bad_me_nan_state", "bad_me_foreign_fmustate",
                  "bad_me_dostep_on_me", "bad_me_second_exit_init"):
        assert st[label] in (FMI_DISCARD, FMI_ERROR), (label, st[label])
    bad_der = [v for k, v in lin if k == "bad_me_state_derivatives"]
    assert bad_der and all(v == FMI_DISCARD for v in bad_der)
    assert all(v == FMI_OK for k, v in lin if k == "bad_me_state_recovered")
    assert runs["linux"]["misc"]["damaged_buffers_tried"] == runs["win"]["misc"]["damaged_buffers_tried"]
    assert int(runs["linux"]["misc"]["damaged_buffers_tried"]) > 50
    assert runs["linux"]["misc"]["serialized_size"] == runs["win"]["misc"]["serialized_size"]
    assert runs["linux"]["misc"]["logged"] == runs["win"]["misc"]["logged"]


def test_model_exchange_agrees(runs, case):
    lin, win = runs["linux"]["nums"], runs["win"]["nums"]
    worst = {}
    for tag in ("me_x0", "me_nominal", "me_der", "me_ei", "me_y", "me_jac"):
        ka, a = series(runs["linux"], tag)
        kb, b = series(runs["win"], tag)
        assert list(ka) == list(kb) and len(ka) > 0
        assert np.all(np.isfinite(a))
        worst[tag] = max_rel(a, b)
        assert worst[tag] <= RTOL, (tag, worst[tag])
        assert np.array_equal(a, b), (tag, "within 1e-9 but not bit-identical: a math call escaped musl?")
    assert len([k for k in lin if k[0] == "me_der"]) == case["k_me"]
    assert len(lin) == len(win)
    print("ME max relative difference win64 vs linux64:", {k: f"{v:.1e}" for k, v in worst.items()})


def per_unit(case, a, b):
    """max |a - b| over each unit's scale (the largest |value| of any output with that unit)."""
    units = np.array(case["units"])
    out = {}
    for u in sorted(set(units)):
        c = units == u
        out[u] = float(np.max(np.abs(a[:, c] - b[:, c])) / max(np.max(np.abs(a[:, c])), 1e-300))
    return out


def test_cosimulation_agrees_over_the_default_scenario(runs, case):
    ka, a = series(runs["linux"], "cs")
    kb, b = series(runs["win"], "cs")
    assert list(ka) == list(range(N_STEPS + 1)) and list(kb) == list(ka)
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    names = case["outputs"]
    assert np.ptp(a[:, names.index("pose.z")]) > 1e-3       # the replay moves the platform
    diff = per_unit(case, a, b)
    same = np.all(a == b, axis=1)
    first = int(np.argmin(same)) if not same.all() else N_STEPS + 1
    print(f"CS win64 vs linux64 over {N_STEPS} steps: bit-identical up to step {first - 1}; "
          "max difference per unit: " + ", ".join(f"{u} {v:.1e}" for u, v in diff.items()))
    for u in diff:
        assert diff[u] <= RTOL, (u, diff[u], f"first differing step {first}")
    assert same.all(), f"within 1e-9 but not bit-identical from step {first}: a math call escaped musl?"


def test_stick_slip_events_happen_in_the_replay_identically(runs, case):
    """The replay passes stick-slip transitions (leg[i].stuck changes inside the run), and both
    platforms see the same stuck flag at every communication point."""
    stuck = [i for i, n in enumerate(case["booleans"]) if n.endswith(".stuck")]
    assert len(stuck) == 6
    _, a = series(runs["linux"], "cs_bool")
    _, b = series(runs["win"], "cs_bool")
    assert np.array_equal(a, b)
    transitions = int(np.sum(np.abs(np.diff(a[:, stuck], axis=0))))
    print(f"stick-slip transitions seen at the 1 ms communication points: {transitions}")
    assert transitions >= 6


def test_rollback_and_deserialized_state_repeat_the_run_bit_for_bit(runs):
    for plat in ("linux", "win"):
        _, a = series(runs[plat], "cs")
        for tag in ("cs_rollback", "cs_deserialized"):
            k, b = series(runs[plat], tag)
            assert list(k) == list(range(MID + 1, N_STEPS + 1))
            assert np.array_equal(a[MID + 1:], b), (plat, tag)


def test_serialized_state_crosses_platforms_both_ways(runs, case):
    """The state serialized by one binary, deserialized by the other: the same state bits, and the
    continuation bit for bit the writer's own run (one math library: see the docstring)."""
    _, lin = series(runs["linux"], "cs")
    k, own = series(runs["linux_from_linux"], "resume")
    assert list(k) == list(range(MID + 1, N_STEPS + 1))
    assert np.array_equal(own, lin[MID + 1:])   # same platform: bit for bit
    for reader, writer in (("linux_from_win", "win"), ("win_from_linux", "linux")):
        st = dict(runs[reader]["status"])
        assert st["resume_deserialize"] == FMI_OK and st["resume_set_fmustate"] == FMI_OK
        x_read = runs[reader]["nums"][("resume_x", MID)]
        x_written = runs[writer]["nums"][("cs_x_mid", MID)]
        assert np.array_equal(x_read, x_written), reader
        _, ref = series(runs[writer], "cs")
        k, r = series(runs[reader], "resume")
        assert list(k) == list(range(MID + 1, N_STEPS + 1))
        cont = per_unit(case, ref[MID + 1:], r)
        same = bool(np.array_equal(ref[MID + 1:], r))
        print(f"{reader}: state bits equal; continuation ({N_STEPS - MID} steps) vs the writer's own run: "
              f"bit-identical {same}; per unit: " + ", ".join(f"{u} {v:.1e}" for u, v in cont.items()))
        for u in cont:
            assert cont[u] <= RTOL, (reader, u, cont[u])
        assert same, (reader, "within 1e-9 but not bit-identical: a math call escaped musl?")


def test_dll_exports_only_fmi2_and_imports_only_system_dlls(tools, unzipped):
    """x86_64-w64-mingw32-objdump -p: the export table holds the fmi2* functions alone (SUNDIALS
    and our helpers stay internal), the import table names Windows system DLLs only (no MinGW
    runtime DLL such as libgcc_s_seh-1.dll or libwinpthread-1.dll)."""
    dll = unzipped / "binaries" / "win64" / "StewartPneumatic.dll"
    out = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True,
                         check=True).stdout
    table = out.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
    exports = [line.split("]", 1)[1].strip() for line in table.splitlines() if "]" in line]
    assert len(exports) >= 40 and "fmi2DoStep" in exports and "fmi2GetDerivatives" in exports
    assert [e for e in exports if not e.startswith("fmi2")] == []
    imports = sorted({line.split(":", 1)[1].strip() for line in out.splitlines() if "DLL Name:" in line})
    assert imports and set(imports) <= {"KERNEL32.dll", "msvcrt.dll", "ucrtbase.dll"}, imports


def test_sources_cross_compile_with_one_plain_mingw_command(tools, unzipped, tmp_path):
    """The <SourceFiles> of modelDescription.xml, compiled and linked by one plain
    x86_64-w64-mingw32-gcc command (sources/ and the FMI headers on the include path, nothing
    else), give a DLL exporting the fmi2* functions alone and importing system DLLs only."""
    md = read_model_description(str(unzipped))
    files = [str(unzipped / "sources" / f) for s in md.buildConfigurations[0].sourceFileSets for f in s.sourceFiles]
    dll = tmp_path / "StewartPneumatic.dll"
    cmd = [MINGW_CC, "-shared", "-O2", f"-I{unzipped / 'sources'}", f"-I{fmi_headers()}", *files,
           "-o", str(dll), "-static-libgcc"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    out = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True, text=True,
                         check=True).stdout
    table = out.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
    exports = [line.split("]", 1)[1].strip() for line in table.splitlines() if "]" in line]
    assert "fmi2DoStep" in exports and [e for e in exports if not e.startswith("fmi2")] == []
    imports = {line.split(":", 1)[1].strip() for line in out.splitlines() if "DLL Name:" in line}
    assert imports <= {"KERNEL32.dll", "msvcrt.dll", "ucrtbase.dll"}, imports
    # musl's libm from sources/ took the place of msvcrt's math functions (test_libm.py checks
    # the shipped DLL against the whole list of C math names)
    functions = set()
    for block in out.split("DLL Name:")[1:]:
        for line in block.splitlines()[2:]:
            if len(line.split()) < 3:
                break                      # the end of this DLL's entries
            functions.add(line.split()[2])
    assert "malloc" in functions
    assert not functions & {"sin", "cos", "sincos", "acos", "exp", "expm1", "tanh", "pow", "sqrt",
                            "fmin", "fmax", "ceil", "scalbn"}, sorted(functions)
