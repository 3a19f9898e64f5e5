"""ctest Python.ModuleMatchesTheCli: the module imported from the build tree gives the numbers
the fjtune executable writes, for simulate (metrics.json, trajectory.csv), tune (gains.json),
identify (identified.json), robustness (summary.json) and analyze (margins.json, with a loop model
that reproduces the margins through a frequency response computed here); and Ctrl-C stops tune
and robustness within a second, keeping what finished.

    PYTHONPATH=<build>/python python3 test_python.py <fjtune executable> <work folder>
"""
import json
import math
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np

import fjtune

exe, work = str(pathlib.Path(sys.argv[1]).resolve()), pathlib.Path(sys.argv[2])
shutil.rmtree(work, ignore_errors=True)
work.mkdir(parents=True)
failures = []


def check(condition, what):
    if not condition:
        failures.append(what)
        print("FAIL:", what)


def cli(*args):
    subprocess.run([exe, *args], cwd=work, check=True, stdout=subprocess.DEVNULL)


def read(path):
    return json.loads((work / path).read_text())


def same(a, b, what, rtol=0.0):
    """Equal numbers (both None where JSON has null), dict by dict and list by list; to `rtol` where given."""
    if isinstance(a, dict):
        check(set(a) <= set(b), f"{what}: keys {sorted(set(a) - set(b))} missing from the CLI's file")
        for k in a:
            if k in b:
                same(a[k], b[k], f"{what}.{k}", rtol)
    elif isinstance(a, list) and isinstance(b, list) and rtol > 0:
        check(len(a) == len(b), f"{what}: {len(a)} entries, CLI {len(b)}")
        for n, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{what}[{n}]", rtol)
    elif isinstance(a, float) and isinstance(b, float):
        check(a == b or (math.isnan(a) and math.isnan(b)) or abs(a - b) <= rtol * abs(b), f"{what}: module {a!r}, CLI {b!r}")
    else:
        check(a == b, f"{what}: module {a!r}, CLI {b!r}")


# simulate: the metrics of metrics.json to the bit, and the trajectory of trajectory.csv.
cli("simulate", "--controller", "smc", "--set", "plant.K=40", "--out", "sim")
r = fjtune.simulate(controller="smc", set={"plant.K": 40})
cli_metrics = read("sim/metrics.json")
check(r.status == "ok" and r.status == cli_metrics["status"], f"simulate status {r.status}")
check(r.controller == "smc", f"controller {r.controller}")
same(r.metrics, cli_metrics["metrics"], "simulate.metrics")
csv = np.genfromtxt(work / "sim/trajectory.csv", delimiter=",", names=True)
check(len(r.trajectory["t"]) == len(csv) == r.samples, f"{len(r.trajectory['t'])} rows, CSV {len(csv)}")
for column in ("t", "q", "theta", "I", "V", "S"):
    check(np.allclose(r.trajectory[column], csv[column], rtol=1e-12, atol=0),
          f"trajectory {column} differs from trajectory.csv")
# The linearised loop at the hold, as metrics.json's "margins".
same(r.margins, cli_metrics["margins"], "simulate.margins")
# Paths as pathlib.Path, NumPy scalars and arrays in set (issue 25): the same run as str and Python numbers.
p = fjtune.simulate(config=pathlib.Path(__file__).resolve().parents[1] / "configs" / "paper.toml", controller="smc",
                    set={"plant.K": np.float64(40.0), "simulation.n_sub": np.int64(1)})
same(p.metrics, cli_metrics["metrics"], "simulate(config=pathlib.Path, set=NumPy scalars).metrics")
for bad_key in ({"plant.K=40": 1}, {3: 40}):
    try:
        fjtune.simulate(set=bad_key)
        check(False, f"set={bad_key} was accepted")
    except ValueError as e:
        check("set" in str(e), f"set={bad_key}: {e}")
try:
    fjtune.simulate(config=42)
    check(False, "config=42 was accepted")
except ValueError as e:
    check("config: expected a path" in str(e), f"config=42: {e}")
# An arm: per-joint metrics as metrics.json's "joints"; a per-joint value given as a NumPy array.
arm_config = pathlib.Path(__file__).resolve().parents[1] / "configs" / "arm2.toml"
cli("simulate", "--config", str(arm_config), "--set", "plant.K=[40.0, 60.0]", "--set", "simulation.t_end=1.0", "--out", "arm")
arm = fjtune.simulate(config=arm_config, set={"plant.K": np.array([40.0, 60.0]), "simulation.t_end": 1.0})
arm_metrics = read("arm/metrics.json")
check(isinstance(arm.joints, list) and len(arm.joints) == 2, f"the arm's joints: {arm.joints!r}")
if isinstance(arm.joints, list):
    for n, joint in enumerate(arm_metrics["joints"]):
        same(arm.joints[n], joint, f"simulate(arm).joints[{n}]")
check(r.joints is None, "a single joint has no per-joint metrics")
# The override took effect: plant.K = 40 is not the default run.
check(fjtune.simulate(controller="smc").metrics != r.metrics, "set={'plant.K': 40} changed nothing")

# The three-phase drive (docs/model.md section 11): its metrics and phase columns, as the CLI's.
cli("simulate", "--set", "plant.bldc.enabled=true", "--out", "bldc")
b = fjtune.simulate(set={"plant.bldc.enabled": True})
check(r.drive is None, f"a section 1 run has drive metrics: {r.drive}")
check(isinstance(b.drive, dict), f"the three-phase run's drive: {b.drive!r}")
if isinstance(b.drive, dict):
    same(b.drive, read("bldc/metrics.json")["drive"], "simulate.drive")
bcsv = np.genfromtxt(work / "bldc/trajectory.csv", delimiter=",", names=True)
for column in ("ia", "ib", "ic", "Te", "sector"):
    check(column in b.trajectory and np.allclose(b.trajectory[column], bcsv[column], rtol=1e-12, atol=0),
          f"three-phase trajectory {column} differs from trajectory.csv")

# Bad input is a ValueError naming the key.
try:
    fjtune.simulate(set={"plant.Jm": -1})
    check(False, "a negative plant.Jm was accepted")
except ValueError as e:
    check("plant.Jm" in str(e), f"the message names the key: {e}")

# A folder given as config is refused in the CLI's words (issue 26: it ran the defaults and said ok).
(work / "a_folder").mkdir()
refused = subprocess.run([exe, "simulate", "--config", "a_folder", "--out", "never"], cwd=work,
                         capture_output=True, text=True)
check(refused.returncode == 2, f"the CLI accepted a folder as --config: exit {refused.returncode}")
check("File is actually a directory: a_folder" in refused.stderr + refused.stdout, f"the CLI's words: {refused.stderr}")
for call in (lambda: fjtune.simulate(config=str(work / "a_folder")),
             lambda: fjtune.tune(config=str(work / "a_folder")),
             lambda: fjtune.robustness(config=str(work / "a_folder"), samples=1),
             lambda: fjtune.simulate(config=str(work / "no_such.toml"))):
    try:
        call()
        check(False, "a folder or a missing file as config was run")
    except ValueError as e:
        check("config: File is actually a directory: " in str(e) or "config: File does not exist: " in str(e),
              f"the message is the CLI's: {e}")

# Runs that cannot fit in memory are refused up front, in the CLI's words (issue 26 item 8: t_end = 1e5
# ended in bad_alloc, samples = 10**7 ran on).
os.environ["FJTUNE_MEMORY_LIMIT"] = "16G"
for call, key in ((lambda: fjtune.simulate(set={"simulation.t_end": 1e5}), "simulation.t_end"),
                  (lambda: fjtune.robustness(samples=10**7), "robustness.samples"),
                  (lambda: fjtune.tune(robust=True, set={"uncertainty.samples": 2 * 10**6}), "uncertainty.samples")):
    started = time.time()
    try:
        call()
        check(False, f"a run too large for memory ({key}) was started")
    except ValueError as e:
        check(key in str(e) and "GB of memory" in str(e), f"the message names {key} and the memory: {e}")
    check(time.time() - started < 5, f"{key}: refused only after {time.time() - started:.1f} s")
del os.environ["FJTUNE_MEMORY_LIMIT"]

# The GIL is released during a run: another Python thread runs meanwhile.
ticks = []
stop = threading.Event()


def tick():
    while not stop.is_set():
        ticks.append(1)
        stop.wait(0.001)


t = threading.Thread(target=tick)
t.start()
before = len(ticks)
fjtune.simulate(set={"simulation.t_end": 10.0})
during = len(ticks) - before
stop.set()
t.join()
check(during > 5, f"only {during} ticks of another thread during a run: the GIL was held")

# tune: the gains and cost of gains.json.
small = {"tuning.starts": 2, "tuning.global_evaluations": 40, "tuning.local_evaluations": 20,
         "simulation.t_end": 1.0}
sets = [a for k, v in small.items() for a in ("--set", f"{k}={v}")]
cli("tune", "--controller", "pi", "--seed", "5", *sets, "--out", "tune")
t = fjtune.tune(controller="pi", seed=5, set=small)
g = read("tune/gains.json")
# All of gains.json but its provenance and file name (issue 25: the module returned a part), and the
# initial gains' cost as before.
same({k: v for k, v in g.items() if k not in ("provenance", "config")}, t, "gains.json against tune()")
same(t["initial"]["cost"], g["initial"]["assessment"]["cost"], "tune.initial.cost")
# The tuned gains replayed, the file given as a pathlib.Path.
cli("simulate", "--gains", "tune/gains.json", "--out", "sim_tuned")
same(fjtune.simulate(gains=work / "tune" / "gains.json").metrics, read("sim_tuned/metrics.json")["metrics"],
     "simulate(gains=pathlib.Path).metrics")
# tune's cost=: the CLI's --cost, the same numbers.
cli("tune", "--controller", "composite", "--cost", "link", "--seed", "5", *sets, "--out", "tune_link")
tl = fjtune.tune(controller="composite", cost="link", seed=5, set=small)
gl = read("tune_link/gains.json")
for key in ("gains", "cost", "metrics", "evaluations"):
    same(tl[key], gl[key], f"tune(cost='link').{key}")
# The three-phase drive searched on its DC-equivalent (tuning.bldc): the module searches as the CLI.
bsmall = {**small, "plant.bldc.enabled": True, "tuning.bldc": "dc_equivalent"}
bsets = [a for k, v in bsmall.items() for a in ("--set", f"{k}={str(v).lower() if isinstance(v, bool) else v}")]
cli("tune", "--controller", "pi", "--seed", "5", *bsets, "--out", "tune_bldc")
tb = fjtune.tune(controller="pi", seed=5, set=bsmall)
gb = read("tune_bldc/gains.json")
for key in ("gains", "cost", "evaluations"):
    same(tb[key], gb[key], f"tune(tuning.bldc=dc_equivalent).{key}")
check(read("tune_bldc/three_phase.json")["dc_equivalent"]["cost"] == gb["cost"], "three_phase.json's DC-equivalent cost is the search's")
same(read("tune_bldc/three_phase.json"), tb.get("three_phase"), "three_phase.json against tune()['three_phase']")

# identify: the parameters of identified.json from the same experiment log.
experiment = str(pathlib.Path(__file__).resolve().parents[1] / "configs" / "experiment.toml")
cli("simulate", "--experiment", "--config", experiment, "--out", "exp")
cli("identify", "--log", "exp/experiment.csv", "--free", "R,L,KE,Jm,f", "--out", "id")
i = fjtune.identify(str(work / "exp/experiment.csv"), free="R,L,KE,Jm,f")
written = read("id/identified.json")
check(set(i) == set(written) - {"provenance"}, f"identify's keys {sorted(i)}")
# The estimates to the bit; what derives from the covariance to 1e-10: ceres::Covariance factorises
# JᵀJ by SuiteSparseQR on the system BLAS, whose kernels' summation order follows the alignment of
# their workspace, so its last digits depend on what the process allocated before (here: the
# three-phase run above moved them by 3e-15).
for key in written:
    if key in ("provenance", "log"):  # the log's file name is as each was given it
        continue
    if key == "parameters":
        for name, p in written[key].items():
            for field, v in p.items():
                same(i[key].get(name, {}).get(field), v, f"identify.{key}.{name}.{field}", 1e-10 if field == "std_error" else 0.0)
    else:
        same(i[key], written[key], f"identify.{key}", 1e-10 if key in ("correlation", "covariance") else 0.0)
check(i["solver"]["converged"], "identification converged")

# robustness: summary.json's Monte Carlo, worst cases and margins.
rsets = {"robustness.worst_evaluations": 20, "robustness.sweep_points": 3, "simulation.t_end": 1.0}
sets = [a for k, v in rsets.items() for a in ("--set", f"{k}={v}")]
cli("robustness", "--samples", "12", "--seed", "3", *sets, "--out", "rob")
b = fjtune.robustness(samples=12, seed=3, set=rsets)
s = read("rob/summary.json")
check(b["candidates"] == s["candidates"], f"candidates {b['candidates']}")
# All of summary.json but its provenance and the replay commands (which name the folder).
for c in s["controllers"]:
    for w in s["controllers"][c].get("worst_case", {}).values():
        w.pop("replay", None)
same({k: v for k, v in s.items() if k != "provenance"}, b, "summary.json against robustness()")
# controllers as a list, gains files as pathlib.Path: the same numbers.
bl = fjtune.robustness(samples=12, seed=3, set=rsets, controllers=["pi", "smc"])
same(b, bl, "robustness(controllers=[...]) against controllers='pi,smc'")

# analyze: margins.json's numbers, and a loop model that reproduces them through a frequency
# response computed here, independently (numpy's dense solve of C (zI - A)^-1 B + D).
cli("analyze", "--controller", "smc", "--set", "plant.K=40", "--out", "ana")
a = fjtune.analyze(controller="smc", set={"plant.K": 40})
m = read("ana/margins.json")
same({k: v for k, v in a.items() if k not in ("loop", "plant", "compensator")},
     {k: v for k, v in m.items() if k != "provenance"}, "analyze")
L = a["loop"]
check(set(L) == {"A", "B", "C", "D", "dt"} and L["A"].shape[0] == L["A"].shape[1] == L["B"].shape[0],
      f"loop state space: {sorted(L)}")


def response(ss, f):
    """C (zI - A)^-1 B + D at f Hz (a matrix; D alone for a system without states)."""
    z = np.exp(2j * np.pi * f * ss["dt"])
    n = ss["A"].shape[0]
    if n == 0:
        return ss["D"].astype(complex)
    return ss["C"] @ np.linalg.solve(z * np.eye(n) - ss["A"], ss["B"]) + ss["D"]


def loop(f):
    return response(L, f)[0, 0]


lc = loop(a["crossover_hz"])
check(abs(abs(lc) - 1) < 1e-6, f"|L| at the crossover {abs(lc)}")
check(abs((180 - abs(np.degrees(np.angle(lc)))) - a["phase_margin_deg"]) < 1e-6,
      f"phase margin {180 - abs(np.degrees(np.angle(lc)))} against {a['phase_margin_deg']}")
if a["gain_margin"] is not None:
    lp = loop(a["phase_crossover_hz"])
    check(abs(1 / abs(lp) - a["gain_margin"]) < 1e-6 * a["gain_margin"], f"gain margin {1 / abs(lp)}")
check(abs(abs(1 / (1 + loop(a["Ms_hz"]))) - a["Ms"]) < 1e-9 * a["Ms"], f"|S| at Ms_hz against Ms {a['Ms']}")
peak = max(abs(1 / (1 + loop(f))) for f in np.linspace(0.999 * a["Ms_hz"], 1.001 * a["Ms_hz"], 401))
check(peak <= a["Ms"] * (1 + 1e-9), f"a sample of |S| near the peak {peak} above Ms {a['Ms']}")
closed = L["A"] - L["B"] @ L["C"] / (1 + L["D"][0, 0])
check((max(abs(np.linalg.eigvals(closed))) < 1) == a["stable"], "closed-loop eigenvalues against stable")
# The plant and the controller's linear part in series give the loop: L = -C P.
for f in (1.0, a["crossover_hz"], 300.0):
    series = -(response(a["compensator"], f) @ response(a["plant"], f))[0, 0]
    check(abs(series - loop(f)) < 1e-9 * abs(loop(f)), f"-C P {series} against L {loop(f)} at {f} Hz")
try:
    fjtune.analyze(controller="sta")
    check(False, "analyze(controller='sta') raised nothing")
except ValueError as e:
    check("no linearisation" in str(e), f"sta: {e}")

# Ctrl-C (SIGINT to the process) mid-call: the call stops within a second and raises
# KeyboardInterrupt, whose `result` holds what finished.
def interrupted(call, what):
    sent = {}

    def send():
        sent["at"] = time.monotonic()
        os.kill(os.getpid(), signal.SIGINT)

    threading.Timer(1.0, send).start()
    try:
        call()
        check(False, f"{what} ran to its end through a SIGINT")
    except KeyboardInterrupt as e:
        late = time.monotonic() - sent["at"]
        check(late < 1.0, f"{what} stopped {late:.2f} s after the SIGINT")
        result = getattr(e, "result", None)
        check(isinstance(result, dict), f"{what}: no partial result on the KeyboardInterrupt")
        return result or {}
    return {}


partial = interrupted(lambda: fjtune.robustness(controllers="pi", samples=400000), "robustness")
check(partial.get("status") == "interrupted", f"robustness's partial result says {partial.get('status')}")
partial = interrupted(lambda: fjtune.tune(controller="pi", set={"tuning.time_limit": 900, "tuning.global_evaluations": 1000000}),
                      "tune")
check(partial.get("status") == "interrupted", f"tune's partial result says {partial.get('status')}")
check(set(partial.get("gains", {})) == {"kp_theta", "kp_omega", "ki_omega"}, f"tune's partial gains {partial.get('gains')}")
after = fjtune.simulate(controller="pi")  # the module works on after an interruption
check(after.status == "ok", f"simulate after the interruptions: {after.status}")

# The type stubs (fjtune.pyi beside the module): every function with the module's parameters and
# defaults, in order; every attribute of Simulation; nothing the module lacks.
import ast  # noqa: E402

stub_path = pathlib.Path(fjtune.__file__).with_name("fjtune.pyi")
check(stub_path.is_file(), f"no type stubs at {stub_path}")
if stub_path.is_file():
    stub = ast.parse(stub_path.read_text())
    stub_functions = {n.name: n for n in stub.body if isinstance(n, ast.FunctionDef)}
    stub_classes = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}
    module_functions = [n for n in dir(fjtune) if not n.startswith("_") and callable(getattr(fjtune, n))
                        and not isinstance(getattr(fjtune, n), type)]
    check(sorted(stub_functions) == sorted(module_functions), f"stub functions {sorted(stub_functions)}, module {module_functions}")
    for name in module_functions:
        head = getattr(fjtune, name).__doc__.splitlines()[0]  # pybind11's signature line
        params = ast.parse("def " + head.split(" -> ")[0] + ": pass").body[0].args
        node = stub_functions.get(name)
        if node is None:
            continue
        check([a.arg for a in node.args.args] == [a.arg for a in params.args], f"stub {name}: parameters")
        check([ast.literal_eval(d) for d in node.args.defaults] == [ast.literal_eval(d) for d in params.defaults],
              f"stub {name}: defaults")
    attributes = {n.target.id for n in stub_classes.get("Simulation", ast.ClassDef(body=[])).body if isinstance(n, ast.AnnAssign)}
    check(attributes == {n for n in dir(fjtune.Simulation) if not n.startswith("_")}, f"stub Simulation: {sorted(attributes)}")
    check("InputError" in stub_classes, "stub: InputError")

if failures:
    print(f"{len(failures)} failure(s)")
    sys.exit(1)
shutil.rmtree(work, ignore_errors=True)
print("the module matches the CLI: simulate, tune, identify, robustness, analyze")
