"""Fuzz of the hpam.muscle engine plugin with malformed models and states (issue 26).

Three models: a one-muscle worm with wall pads (curves with nf = 2), a two-muscle worm on the
gas model (curves + gas field), and that worm with the implicit stiffness (issue 22: actdim 2,
an affine gain, the "implicit" attribute, implicitfast). Cases, by kind:

  truncated      the curves or gas field cut to 0..size-1 values, or one value too long
  huge sizes     n_p, n_e, nf (and the gas n_p, n_e) that wrap a 32-bit product or are absurd,
                 with the issue's 10-value field 1 65535 65535 1 100 0 0 65535 100 40
  nan/inf        every header value, and random node values, NaN, +inf or -inf
  out of range   every header value beyond its rule (x_hi > n_e, inv_dp <= 0, the gas grid
                 values a0, a1, x_hi, inv_dp, y_hi tampered, mode 2, b >= 1, ...), the config
                 naming a missing field or the other block, numeric_adr/size out of range
  after init     the model's numeric_data (header values, all values x1.1, a Batch world's
                 expanded copy) or numeric_adr/size written after the data was made
  bad state      NaN, inf or 1e300 controls for some steps, NaN or inf activations (mj_setState
                 writes them), NaN positions; then valid steps: the muscles must recover

Each case compiles (or makes the data of) the model and steps it with valid random controls.
Outcomes: refused (a ValueError naming the reason), flagged (ran; MuJoCo's warnings counted
bad values and reset), ran (nothing to flag), and, for bad states, recovered (finite
pressures and forces 200 steps later). A case that kills the process is a crash; a sanitizer
message (AddressSanitizer, UndefinedBehaviorSanitizer "runtime error") is a report. The cases run
in a child process, restarted after a crash. Target: crashes = 0, reports = 0, and every bad
state recovered (exit status 1 otherwise).

--sanitize builds the plugin with -fsanitize=address,undefined (the package's compile flags
from setup.py, -O1 -g) into a temporary copy of hpam_robot and runs the cases there
(LD_PRELOAD of libasan; needs gcc). The slow test tests/robot/actuation/test_plugin_safety.py
runs it.

    python benchmarks/bench_plugin_fuzz.py [--seed 1] [--sanitize]
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("truncated", "huge sizes", "nan/inf", "out of range", "after init", "bad state")
SANITIZER_MARKS = ("ERROR: AddressSanitizer", "runtime error:", "ERROR: LeakSanitizer",
                   "UndefinedBehaviorSanitizer")


# ---- the cases (plain JSON-able dicts, drawn in the parent) -----------------------------------
def make_cases(seed: int) -> list[dict]:
    import numpy as np

    from hpam_robot.actuation import layout

    rng = np.random.default_rng(seed)
    cases: list[dict] = []

    def add(kind, model, op, **kw):
        cases.append({"kind": kind, "model": model, "op": op, **kw})

    for model, block in (("pads", "curves"), ("gas", "curves"), ("gas", "gas"),
                         ("implicit", "curves"), ("implicit", "gas")):
        hn = layout.CURVES.size if block == "curves" else layout.GAS.size
        for n in (0, 1, hn // 2, hn - 1, hn, hn + 1, -1, -2, "half", "plus1"):
            add("truncated", model, "resize", block=block, n=n)
    field = [1, 65535, 65535, 1, 100, 0, 0, 65535, 100, 40]  # the wrapping header
    add("huge sizes", "pads", "replace", block="curves", data=field)
    add("huge sizes", "pads", "replace", block="curves", data=[1, 32767, 65535, 2, 100, 0, 0,
                                                                65535, 100, 40])
    for sizes in ((65535, 65535, 1), (32767, 65535, 2), (2**31 - 1, 1, 1), (1, 2**31 - 1, 2),
                  (2**32 + 1, 2**32 + 1, 1), (1e300, 1, 1), (-1, 5, 1), (2.5, 5, 1), (5, 5, 3),
                  (0, 0, 1), (1e6, 1e7, 2), (4294967295, 1, 1)):
        add("huge sizes", "pads", "header", block="curves", values=dict(zip(
            ("n_p", "n_e", "nf"), sizes)))
    for sizes in ((65535, 65535), (2**31 - 1, 2), (1e300, 1), (-1, 3)):
        add("huge sizes", "gas", "header", block="gas", values=dict(zip(("n_p", "n_e"), sizes)))
    nan, inf = float("nan"), float("inf")
    for model, block, lay in (("pads", "curves", layout.CURVES), ("gas", "gas", layout.GAS)):
        for f in lay.fields:
            for v in (nan, inf, -inf):
                add("nan/inf", model, "header", block=block, values={f.name: v})
    for model, block in (("pads", "curves"), ("gas", "curves"), ("gas", "gas")):
        for v in (nan, inf, -inf):
            add("nan/inf", model, "node", block=block, value=v, at=float(rng.uniform()))
    rng_vals = lambda: [float(x) for x in rng.choice([-1e9, -1.0, -1e-300, 0.0, 0.5, 1e9, 1e300],
                                                     3, replace=False)]
    for model, block, lay in (("pads", "curves", layout.CURVES), ("gas", "gas", layout.GAS)):
        for f in lay.fields:
            for v in rng_vals():
                add("out of range", model, "header", block=block, values={f.name: v})
    for f in ("a0", "a1", "x_hi", "inv_dp", "y_hi"):  # the gas-grid tampers, x2 and x0.5
        for s in (2.0, 0.5, -1.0):
            add("out of range", "gas", "scale", block="gas", field=f, factor=s)
    add("out of range", "pads", "header", block="curves", values={"x_lo": "x_hi+1"})
    add("out of range", "pads", "header", block="curves", values={"x_hi": "n_e+1"})
    add("out of range", "gas", "header", block="gas", values={"r_lin": "b"})
    add("out of range", "gas", "config", curves="hpam_curves_gas")
    add("out of range", "gas", "config", gas="hpam_curves")
    add("out of range", "pads", "config", curves="nope")
    for model in ("pads", "gas"):
        for what, v in (("adr", 10**8), ("adr", -5), ("size", 10**8), ("size", -1),
                        ("adr", 1)):
            add("out of range", model, "address", what=what, value=v)
    for model, block, lay in (("pads", "curves", layout.CURVES), ("gas", "gas", layout.GAS),
                              ("gas", "curves", layout.CURVES)):
        for f in lay.fields:
            for v in (nan, 1e9, -1.0, "x1.1"):
                add("after init", model, "after", block=block, values={f.name: v})
        add("after init", model, "after_all", block=block, factor=1.1)
        add("after init", model, "after_nodes", block=block, factor=1.1)
    for model in ("pads", "gas"):
        for what, v in (("adr", 10**8), ("size", 10**8), ("size", 3), ("adr", -3)):
            add("after init", model, "after_address", what=what, value=v)
        add("after init", model, "batch", factor=1.1)
        add("after init", model, "batch_nodes", factor=1.1)
    for model in ("pads", "gas", "implicit"):
        for v in (nan, inf, -inf, 1e300):
            add("bad state", model, "ctrl", value=v)
            add("bad state", model, "act", value=v)
        add("bad state", model, "qpos", value=nan)
    for v in (nan, inf, -inf, 1e300, -1e300):  # the implicit stiffness' damping activation
        add("bad state", "implicit", "act", value=v, slot=1)
    for v in ("0", "-1", "nan", "inf", "5", "4.0000001", "1e-300x", ""):
        add("out of range", "implicit", "config", implicit=v)
    add("out of range", "gas", "config", implicit="1")  # actdim 1: refused
    for what in ("gaintype", "gainprm", "biastype", "actdim", "actlimited"):
        add("out of range", "implicit", "actuator", what=what)
    for model, block, lay in (("implicit", "curves", layout.CURVES),
                              ("implicit", "gas", layout.GAS)):
        for f in lay.fields:
            add("after init", model, "after", block=block, values={f.name: nan})
    return cases


# ---- the child: runs cases, one result line each ---------------------------------------------
class _Models:
    def __init__(self):
        import mujoco

        from hpam_robot.actuation.pneumatics import GasConfig
        from hpam_robot.robots.worm import Worm, WormConfig

        self.mujoco = mujoco
        self.specs = {
            "pads": Worm(WormConfig(n_muscles=1), stability="off").spec,
            "gas": Worm(WormConfig(n_muscles=2), gas=GasConfig(), stability="off").spec,
            "implicit": Worm(WormConfig(n_muscles=2, gas=GasConfig(), implicit_stiffness=1.0),
                             stability="off").spec,
        }

    def spec(self, model):
        return self.specs[model].copy()


def _field(c):
    return "hpam_curves" if c.get("block", "curves") == "curves" else "hpam_curves_gas"


def _set_header(lay, data, values):
    for name, v in values.items():
        k = lay.offset(name)
        if isinstance(v, str):
            if v.startswith("x"):
                v = data[k] * float(v[1:])
            else:  # "other+1" or "other"
                other, _, plus = v.partition("+")
                v = data[lay.offset(other)] + (float(plus) if plus else 0.0)
        data[k] = v


def run_case(models: _Models, c: dict) -> str:
    import numpy as np

    from hpam_robot.actuation import layout

    mujoco = models.mujoco
    spec = models.spec(c["model"])
    lay = layout.CURVES if c.get("block", "curves") == "curves" else layout.GAS
    op = c["op"]
    try:
        if op in ("resize", "replace", "header", "node", "scale"):
            num = spec.numeric(_field(c))
            data = list(num.data)
            if op == "resize":
                n = c["n"]
                n = {"half": len(data) // 2, "plus1": len(data) + 1}.get(n, n)
                n = len(data) + n if isinstance(n, int) and n < 0 else n
                data = (data + [0.0])[:n] if n > len(data) else data[:n]
            elif op == "replace":
                data = list(c["data"])
            elif op == "header":
                _set_header(lay, data, c["values"])
            elif op == "node":
                k = lay.size + int(c["at"] * (len(data) - lay.size - 1))
                data[k] = c["value"]
            elif op == "scale":
                data[lay.offset(c["field"])] *= c["factor"]
            num.data = data or [1.0]  # an empty numeric is MuJoCo's own error
        elif op == "config":
            cfg = dict(spec.plugins[0].config)
            cfg.update({k: c[k] for k in ("curves", "gas", "implicit") if k in c})
            spec.plugins[0].config = cfg
        elif op == "actuator":
            a = spec.actuator("muscle0")
            w = c["what"]
            if w == "gaintype":
                a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            elif w == "gainprm":
                a.gainprm = [0.0, 0.0, -2.0] + [0.0] * (len(a.gainprm) - 3)
            elif w == "biastype":
                a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            elif w == "actdim":
                a.actdim = 1
            else:
                a.actlimited = True
                a.actrange = [0.0, 100.0]
        m = spec.compile()
    except ValueError:
        return "refused"
    field_id = {b: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, n)
                for b, n in (("curves", "hpam_curves"), ("gas", "hpam_curves_gas"))}
    if op == "address":
        fid = field_id["curves"]
        getattr(m, "numeric_" + c["what"])[fid] = c["value"]
    try:
        d = mujoco.MjData(m)
    except (ValueError, mujoco.FatalError):  # the plugin's init refused the data
        return "refused"
    rng = np.random.default_rng(0)
    mus = [i for i in range(m.nu) if m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_TENDON]
    lo, hi = m.actuator_ctrlrange[mus, 0], m.actuator_ctrlrange[mus, 1]

    def steps(n):
        for _ in range(n // 10):
            d.ctrl[mus] = rng.uniform(lo, hi)
            mujoco.mj_step(m, d, 10)

    def warned():
        return sum(w.number for w in d.warning) > 0

    if op.startswith(("after", "batch")):
        steps(20)
        fid = field_id[c.get("block", "curves")]
        adr, size = m.numeric_adr[fid], m.numeric_size[fid]
        hn = lay.size
        if op == "after":
            h = m.numeric_data[adr:adr + hn].copy()
            _set_header(lay, h, c["values"])
            m.numeric_data[adr:adr + hn] = h
        elif op == "after_all":
            m.numeric_data[adr:adr + size] *= c["factor"]
        elif op == "after_nodes":
            m.numeric_data[adr + hn:adr + size] *= c["factor"]
        elif op == "after_address":
            getattr(m, "numeric_" + c["what"])[fid] = c["value"]
        else:
            import mujoco.batch

            batch = mujoco.batch.Batch(m, 2, 1)
            batch.reset()
            num = batch.expand("numeric_data")
            cadr, csize = m.numeric_adr[field_id["curves"]], m.numeric_size[field_id["curves"]]
            first = cadr + (layout.CURVES.size if op == "batch_nodes" else 0)
            num[1, first:cadr + csize] *= c["factor"]
            ctrl = batch.bind("ctrl")
            for _ in range(3):
                ctrl[:, mus] = rng.uniform(lo, hi, (2, len(mus)))
                batch.step(nstep=10)
            return "flagged" if not np.all(np.isfinite(batch.state)) else "ran"
        steps(40)
        return "flagged" if warned() else "ran"
    if op in ("ctrl", "act", "qpos"):
        steps(20)
        if op == "ctrl":
            d.ctrl[mus[0]] = c["value"]
            mujoco.mj_step(m, d, 20)
        elif op == "act":
            d.act[m.actuator_actadr[mus[0]] + c.get("slot", 0)] = c["value"]
            mujoco.mj_step(m, d, 20)
        else:
            d.qpos[:] = c["value"]
            mujoco.mj_step(m, d, 20)
        steps(200)
        p = d.act[m.actuator_actadr[mus]]
        f = d.actuator_force[mus]
        ok = np.all(np.isfinite(p)) and np.all(np.isfinite(f)) and np.any(np.abs(f) > 0)
        return "recovered" if ok else "not recovered"
    steps(40)
    return "flagged" if warned() else "ran"


def child() -> int:
    cases = json.loads(sys.stdin.read())
    models = _Models()
    print("READY", flush=True)
    for k, c in cases:
        out = run_case(models, c)
        print(f"RESULT {k} {out}", flush=True)
    return 0


# ---- the parent: runs the child, restarts it after a crash, prints the table -----------------
def sanitized_env(tmp: Path) -> dict:
    """Build the plugin with ASan + UBSan into a copy of hpam_robot under tmp; the child's env."""
    from hpam_robot.actuation import plugin

    tree = ast.parse((ROOT / "setup.py").read_text())
    flags = next(ast.literal_eval(n.value) for n in tree.body if isinstance(n, ast.Assign)
                 and getattr(n.targets[0], "id", "") == "COMPILE_ARGS")
    flags = [f for f in flags if not f.startswith("-O")]
    pkg = tmp / "hpam_robot"
    shutil.copytree(ROOT / "hpam_robot", pkg,
                    ignore=shutil.ignore_patterns("*.so", "__pycache__"))
    if (ROOT / "models").is_dir():  # the shipped MJCF files, next to the package as in a checkout
        shutil.copytree(ROOT / "models", tmp / "models")
    import mujoco

    mj = Path(mujoco.__file__).parent
    lib = pkg / "actuation" / plugin.library_path().name
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-g", "-fno-omit-frame-pointer",
                    "-fsanitize=address,undefined", "-fno-sanitize-recover=all", *flags,
                    "-I", str(mj / "include"), str(pkg / "actuation" / "hpam_muscle.c"),
                    "-o", str(lib), "-L", str(mj), f"-l:libmujoco.so.{mujoco.__version__}",
                    "-lm", f"-Wl,-rpath,{mj}"], check=True)
    asan = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True,
                          text=True, check=True).stdout.strip()
    return dict(os.environ, PYTHONPATH=str(tmp), LD_PRELOAD=asan,
                ASAN_OPTIONS="detect_leaks=0:halt_on_error=1:abort_on_error=0",
                UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")


def run_all(cases: list[dict], env: dict, timeout_s: float = 600.0):
    """(outcomes by case index, sanitizer report texts)"""
    outcomes: dict[int, str] = {}
    reports: list[str] = []
    todo = list(enumerate(cases))
    while todo:
        proc = subprocess.run([sys.executable, __file__, "--child"], input=json.dumps(todo),
                              capture_output=True, text=True, env=env, timeout=timeout_s,
                              check=False)
        done = {}
        for line in proc.stdout.splitlines():
            if line.startswith("RESULT "):
                _, k, out = line.split(" ", 2)
                done[int(k)] = out
        outcomes.update(done)
        rest = [(k, c) for k, c in todo if k not in done]
        if proc.returncode != 0 or any(m in proc.stderr for m in SANITIZER_MARKS):
            if any(m in proc.stderr for m in SANITIZER_MARKS):
                reports.append(proc.stderr[-3000:])
            if not rest or "READY" not in proc.stdout:  # it died before any case
                raise RuntimeError(f"the fuzz child failed (rc {proc.returncode}):\n"
                                   f"{proc.stderr[-3000:]}")
            k = rest[0][0]
            outcomes[k] = "crash"
            rest = rest[1:]
        todo = rest
    return outcomes, reports


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sanitize", action="store_true")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child()
    cases = make_cases(args.seed)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hpam_fuzz_") as tmp:
        env = sanitized_env(Path(tmp)) if args.sanitize else dict(os.environ)
        outcomes, reports = run_all(cases, env)
    table = {kind: Counter() for kind in KINDS}
    for k, c in enumerate(cases):
        table[c["kind"]][outcomes[k]] += 1
    cols = ("refused", "flagged", "ran", "recovered", "not recovered", "crash")
    build = "ASan+UBSan build" if args.sanitize else "package build"
    print(f"hpam.muscle fuzz ({build}, seed {args.seed}, {time.perf_counter() - t0:.1f} s)")
    print(f"| kind | cases | {' | '.join(cols)} |")
    print("|---" * (len(cols) + 2) + "|")
    for kind in KINDS:
        row = table[kind]
        print(f"| {kind} | {sum(row.values())} | " + " | ".join(str(row[c]) for c in cols) + " |")
    crashes = sum(r["crash"] for r in table.values())
    bad = sum(r["not recovered"] for r in table.values())
    print(f"cases = {len(cases)}, crashes = {crashes}, sanitizer reports = {len(reports)}, "
          f"bad states not recovered = {bad}")
    for r in reports:
        print(r)
    return 1 if crashes or reports or bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
