#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz harness (tests/fuzz/corpus/): a few programs, in the byte
language of fuzz_fmi.c, that reach the deep paths: a successful initialisation of a CS and of an
ME instance, then many steps with valve commands and wrenches in range, FMU states taken,
serialized, read back and set, directional derivatives, and both instances at once. The fuzzer
mutates from there. Run it again when the byte language of fuzz_fmi.c changes:

    .venv/bin/python tests/fuzz/make_seeds.py
"""
import random
import struct
from pathlib import Path

OUT = Path(__file__).resolve().parent / "corpus"

# op codes of fuzz_fmi.c's run() (code % 40)
SETUP, ENTER_INIT, EXIT_INIT, TERMINATE, RESET = 2, 3, 4, 5, 6
SET_REAL, SET_INTEGER, GET_ALL, NEW_DISCRETE, ENTER_CONT = 7, 10, 11, 14, 15
DO_STEP, DDX, GET_STATE, SET_STATE, SERIALIZE, DESERIALIZE, ROUND_TRIP, STATUS = 19, 22, 23, 25, 28, 29, 31, 32
BURST = 36


def raw(x):
    """the 8 bytes of a double (value() case 9)"""
    return list(struct.pack("<d", x))


def burst(rng, inst, n_steps, h_byte, volts=3.0, newtons=200.0):
    """n_steps steps (1..8) with two inputs set before each: valve commands within +-volts,
    wrench components within +-newtons (fuzz_fmi.c: u = 10 (b - 128) / 100, F = 200 (b - 128))."""
    out = [BURST, inst, n_steps - 1, h_byte]
    for _ in range(n_steps):
        vr = [rng.randrange(12), rng.randrange(12)]
        out += vr
        for v in vr:
            if v < 6:  # u[1..6]
                out.append(128 + rng.randint(-int(volts * 10), int(volts * 10)))
            else:      # F_ext, M_ext
                out.append(128 + rng.randint(-int(newtons / 200), int(newtons / 200)))
    return out


def cs_program(rng, inst=0):
    p = [ENTER_INIT, inst]               # odd code: the instance is created as Co-Simulation
    p += [EXIT_INIT, inst]
    for _ in range(2):
        p += burst(rng, inst, 8, 0)                   # 8 steps of 1 ms
    p += [GET_STATE, inst, 0, SERIALIZE, inst, 0, 1, DESERIALIZE, inst, 5, 1, SET_STATE, inst, 1]
    p += [ROUND_TRIP, inst, GET_ALL, inst, STATUS, inst, 3]
    p += burst(rng, inst, 8, 0, volts=10.0)           # saturating valves, 1 ms
    p += [DDX, inst, 4, 2, 0, 40, 60, 80, 200, 0, 13, 1, 13]
    return p


def me_program(rng, inst=0):
    p = [SETUP, inst, 0, 0, 0, 0, 0]     # even code: Model Exchange; t0 = 0, no tolerance/stop
    p += [ENTER_INIT, inst, EXIT_INIT, inst, NEW_DISCRETE, inst, 1, ENTER_CONT, inst]
    for _ in range(6):
        p += burst(rng, inst, 8, rng.randrange(50))   # explicit Euler, 1..50 us
    p += [GET_ALL, inst, DDX, inst, 7, 3, 30, 31, 32, 33, 34, 35, 36, 30, 14, 31, 15, 2, 13]
    p += [GET_STATE, inst, 2, SERIALIZE, inst, 2, 1, DESERIALIZE, inst, 0, 0, SET_STATE, inst, 0, ROUND_TRIP, inst]
    return p


def main():
    OUT.mkdir(exist_ok=True)
    # the harness picks variables by index in SP_VARS, which is sorted by value reference
    import xml.etree.ElementTree as ET
    md = ET.parse(Path(__file__).resolve().parents[2] / "modelDescription" / "modelDescription.xml")
    svs = sorted(md.getroot().iter("ScalarVariable"), key=lambda v: int(v.get("valueReference")))
    index = {v.get("name"): k for k, v in enumerate(svs)}
    rng = random.Random(13)
    seeds = {
        "cs_steps": cs_program(rng),
        "me_steps": me_program(rng),
        # CS in instance 0, ME in instance 1; CS state offered to the ME instance (refused), the
        # ME state serialized and read back by the CS instance (refused), then both go on
        "two_instances": (cs_program(rng, 0) + me_program(rng, 1)
                          + [GET_STATE, 0, 0, SET_STATE, 1, 0, SERIALIZE, 1, 2, 1, DESERIALIZE, 0, 5, 1]
                          + burst(rng, 0, 4, 0) + burst(rng, 1, 8, 9)),
        # the paper valve (valveModel = 1), 10 times faster (k_v = 5e-3), held fully open (u[1] = 10 V): the paper valve
        # empties a chamber within the harness's 30 ms allowance (the edge of the domain)
        "fast_valve": ([SET_REAL, 0, 1] + [index["k_v"], 0, 9, *raw(5e-3)] + [index["u[1]"], 0, 9, *raw(10.0)]
                       + [SET_INTEGER, 0] + ([index["valveModel"], 1, 1] if "valveModel" in index else [0, 0, 0])
                       + [ENTER_INIT | 0, 0, EXIT_INIT, 0]
                       + [DO_STEP, 0, 1, 149] * 2 + [STATUS, 0, 3, GET_ALL, 0]),
        # reset and initialise again with the state of before
        "reset_reinit": (cs_program(rng) + [RESET, 0, ENTER_INIT | 0, 0, EXIT_INIT, 0, SET_STATE, 0, 0]
                         + burst(rng, 0, 4, 0)),
    }
    for name, prog in seeds.items():
        data = bytes(b & 0xFF for b in prog)
        (OUT / name).write_bytes(data)
        print(f"{name}: {len(data)} bytes")


if __name__ == "__main__":
    main()
