"""SPH speed and time to solution side by side: mesosteel on 1, 2 and 4 MPI ranks (and 1 rank
with all threads), PySPH 1.0b2 and DualSPHysics 5.4 CPU, at the same spacing, in one run.

    PYTHONPATH=src python3 benchmarks/sph_peers.py --case dambreak2d [--dx 0.01] [--steps 100]
    PYTHONPATH=src python3 benchmarks/sph_peers.py --case test2 --dx 0.0092 --steps 3
        [--pysph /tmp/pysph-venv/bin/python] [--dsph DIR] [--ranks 1,2,4] [--only mesosteel,pysph,dsph]

Cases: ``dambreak2d`` is the 1 x 2 m column in a 4 m tank of PySPH's ``dam_break_2d`` and
DualSPHysics' ``CaseDambreakVal2D`` (20,000 fluid particles at dx = 0.01 m; mesosteel:
``sph_dambreak.pysph_geometry_case``); ``test2`` is SPHERIC Test 2
(``cases/sph_spheric_test2.toml`` at the spacing ``--dx``; PySPH's ``dam_break_3d``, the same
test; a DualSPHysics definition of the same tank, column and box written here). Every code
runs Wendland C2 with h = 1.3 dx and the same sound speed (10 sqrt(2 g H)).

What is timed: ``--steps`` time steps after a warm-up (mesosteel: ``benchmarks/sph_mpi.py``'s
worker, one Numba thread per rank, ranks oversubscribed beyond the cores; PySPH: the
difference of two runs of its example with ``--max-steps`` 5 and 5 + steps, so its start-up
and code generation drop out; DualSPHysics: its own "Simulation Runtime" and step count for
a run to a time that takes about ``--steps`` steps). Printed per code: particles (fluid +
boundary), force evaluations per step, mean dt, steps/s, fluid particle-steps/s and physical
seconds simulated per wall second (= mean dt x steps/s), the figure of merit for time to
solution: a code with a larger stable dt needs fewer steps for the same physical time.

PySPH and DualSPHysics are not dependencies: build them apart (docs/performance.md says how);
a code that is missing is reported and skipped.

``--front TSTAR`` (dambreak2d): instead of timing, run each code to T* = t√(2g/a), a = 1 m the
column's width, and print its surge front x/a (largest fluid x): the accuracy beside the speed.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

G = 9.81


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


# ----------------------------------------------------------------------------------------
# mesosteel


def mesosteel_case(case: str, dx: float, tmp: Path) -> tuple[str, list[str]]:
    """(case path or name, overrides) of mesosteel's version of ``case`` at spacing dx."""
    if case == "dambreak2d":
        import tomli_w
        from sph_dambreak import pysph_geometry_case

        path = tmp / "dambreak2d.toml"
        d = pysph_geometry_case(dx, "verlet", 1)
        d["run"] = {"steps": 10**7, "previews": "none"}
        path.write_text(tomli_w.dumps(d))
        return str(path), []
    return "sph_spheric_test2", [f"block.0.spacing_m={dx}", f"walls.spacing_m={dx}", f"sph.h_m={1.3 * dx}"]


def run_mesosteel(case: str, dx: float, steps: int, ranks: int, threads: int, tmp: Path) -> dict:
    path, sets = mesosteel_case(case, dx, tmp)
    local = Path(sys.executable).parent / "mpiexec"
    mpiexec = str(local) if local.exists() else shutil.which("mpiexec")
    src = str(HERE.parent / "src")
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads),
               PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    cmd = [sys.executable, str(HERE / "sph_mpi.py"), "--worker", "--steps", str(steps), "--warm", "2",
           "--case", path, *[a for kv in sets for a in ("--set", kv)]]
    if ranks > 1 or mpiexec:
        cmd = [mpiexec, "-n", str(ranks), "--oversubscribe", "--allow-run-as-root"] + cmd
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    return {"code": f"mesosteel {ranks} rank{'s' if ranks > 1 else ''} x {threads} thread{'s' if threads > 1 else ''}",
            "particles": r["particles"], "fluid": r.get("fluid_particles"), "evaluations": 1,
            "mean_dt": r["mean_dt_s"], "steps": steps, "wall": r["wall_s"],
            "note": f"halo/rank {r.get('halo_particles_per_rank')}"}


def front_mesosteel(dx: float, t_end: float, threads: int, tmp: Path) -> float:
    """Surge front [m] (largest fluid x) of mesosteel's dambreak2d at t_end [s]."""
    path, _ = mesosteel_case("dambreak2d", dx, tmp)
    code = ("import sys, json; from mesosteel import driver; "
            "s = driver.run(sys.argv[1], sys.argv[2], ['sph.end_time_s=' + sys.argv[3], 'run.output_every=10000000'], "
            "force=True, progress=False); print('FRONT', json.dumps([s['diagnostics']['front_m'], s['time']]))")
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads),
               PYTHONPATH=os.pathsep.join([str(HERE.parent / "src"), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", code, path, str(tmp / "front_mesosteel"), str(t_end)], env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.split("FRONT", 1)[1].strip().splitlines()[0])[0]


def front_pysph(python: str, dx: float, t_end: float, threads: int) -> float:
    mod, setup = _PYSPH["dambreak2d"]
    code = ("import sys, json; import importlib; m = importlib.import_module(sys.argv[1]); dx = float(sys.argv[2]); "
            f"{setup}; app.run(sys.argv[3:]); "
            "f = [pa for pa in app.particles if pa.name == 'fluid'][0]; print('FRONT', float(f.x.max()))")
    env = dict(os.environ, OMP_WAIT_POLICY="PASSIVE", OMP_NUM_THREADS=str(threads))
    p = subprocess.run([python, "-c", code, mod, str(dx), "--dx", str(dx), "--openmp", "--disable-output", "--pfreq",
                        "10000000", "--tf", str(t_end), "-d", str(Path(tempfile.gettempdir()) / "pysph_peers_front")],
                       env=env, check=True, capture_output=True, text=True)
    return float(p.stdout.split("FRONT", 1)[1].split()[0])


def front_dsph(bindir: Path, dx: float, t_end: float, threads: int, tmp: Path) -> float:
    work = tmp / "dsph_front"
    work.mkdir(exist_ok=True)
    (work / "case_Def.xml").write_text(dsph_xml("dambreak2d", dx, t_end))
    shutil.copy(bindir / "DsphConfig.xml", work) if (bindir / "DsphConfig.xml").exists() else None
    env = dict(os.environ, LD_LIBRARY_PATH=str(bindir))
    subprocess.run([str(next(iter(sorted(bindir.glob("GenCase*linux64"))))), "case_Def", "case", "-save:all"],
                   cwd=work, env=env, check=True, capture_output=True)
    out = work / "out"
    subprocess.run([str(next(iter(sorted(bindir.glob("DualSPHysics*CPU_linux64"))))), "case", str(out),
                    f"-ompthreads:{threads}", "-sv:csv", f"-tmax:{t_end}", f"-tout:{t_end}"], cwd=work, env=env,
                   check=True, capture_output=True)
    last = sorted((out / "data").glob("PartCsv_*.csv"))[-1]
    data = np.genfromtxt(last, delimiter=";", skip_header=1, usecols=(0, 8))
    return float(data[data[:, 1] == 3, 0].max())  # Type 3: fluid


# ----------------------------------------------------------------------------------------
# PySPH

_PYSPH = {
    # module, the lines that set the example's module-level spacing before it builds particles
    "dambreak2d": ("pysph.examples.dam_break_2d", "m.dx = dx; m.h = m.hdx * dx; m.m = dx * dx * m.ro; app = m.DamBreak2D()"),
    "test2": ("pysph.examples.dam_break_3d", "m.dx = dx; m.h0 = m.hdx * dx; app = m.DamBreak3D()"),
}


def run_pysph(python: str, case: str, dx: float, steps: int, threads: int) -> dict:
    mod, setup = _PYSPH[case]
    code = ("import sys, json; import importlib; m = importlib.import_module(sys.argv[1]); dx = float(sys.argv[2]); "
            f"{setup}; app.run(sys.argv[3:]); s = app.solver; "
            "print('PEERS', json.dumps({'t': s.t, 'count': s.count, 'dt': s.dt}))")
    env = dict(os.environ, OMP_WAIT_POLICY="PASSIVE", OMP_NUM_THREADS=str(threads))
    base = [python, "-c", code, mod, str(dx), "--dx", str(dx), "--openmp", "--disable-output", "--pfreq", "10000000",
            "-d", str(Path(tempfile.gettempdir()) / f"pysph_peers_{case}")]
    runs = []
    for k in (5, 5, 5 + steps):  # the first run generates and compiles its code (cached afterwards)
        t0 = time.perf_counter()
        p = subprocess.run(base + ["--max-steps", str(k)], env=env, check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        info = json.loads(p.stdout.split("PEERS", 1)[1].strip().splitlines()[0])
        # its summary: "No of particles:" then "  fluid: N", "  boundary: N", ...
        counts = [int(x) for x in re.findall(r"^\s*(?:fluid|boundary|obstacle): (\d+)", p.stdout, re.M)]
        found = re.search(r"^\s*fluid: (\d+)", p.stdout, re.M)
        fluid = int(found.group(1)) if found else None
        runs.append((wall, info, sum(counts) if counts else None, fluid))
    (w1, i1, n, fluid), (w2, i2, _, _) = runs[1], runs[2]
    nsteps = i2["count"] - i1["count"]
    return {"code": f"PySPH 1.0b2 ({threads} OpenMP threads)", "particles": n, "fluid": fluid, "evaluations": 2,
            "mean_dt": (i2["t"] - i1["t"]) / nsteps, "steps": nsteps, "wall": w2 - w1,
            "note": "WCSPH, PEC/EPEC integrator, adaptive dt"}


# ----------------------------------------------------------------------------------------
# DualSPHysics

# Verlet, Wendland, artificial viscosity 0.02, Fourtakas density diffusion 0.1, no shifting
_DSPH_PARAMS = {"StepAlgorithm": 1, "VerletSteps": 40, "Kernel": 2, "ViscoTreatment": 1, "Visco": 0.02,
                "ViscoBoundFactor": 1, "DensityDT": 2, "DensityDTvalue": 0.1, "Shifting": 0, "RigidAlgorithm": 1,
                "CoefDtMin": 0.05, "DtIni": 0, "DtMin": 0, "DtFixed": 0, "DtAllParticles": 0, "PartsOutMax": 1,
                "RhopOutMin": 700, "RhopOutMax": 1300}


def dsph_xml(case: str, dx: float, tmax: float) -> str:
    """A DualSPHysics case definition of ``case`` at spacing dx (Wendland, h = 1.3 dx,
    c0 = 10 sqrt(2 g H), Verlet, CFL 0.2, artificial viscosity 0.02, Fourtakas density
    diffusion, one layer of boundary particles: its defaults for the dam break)."""
    if case == "dambreak2d":
        H = 2.0
        fluid = '<point x="0" y="-1" z="0" /><size x="1" y="2" z="2" />'
        tank = '<point x="0" y="-1" z="0" /><size x="4" y="2" z="4" />'
        extra, lo, hi = "", 'x="-0.1" y="0" z="-0.1"', 'x="4.1" y="0" z="4.1"'
    else:
        H = 0.55
        fluid = '<point x="1.992" y="0" z="0" /><size x="1.228" y="1" z="0.55" />'
        tank = '<point x="0" y="0" z="0" /><size x="3.22" y="1" z="1" />'
        extra = ('<drawbox><boxfill>solid</boxfill><point x="0.6635" y="0.295" z="0" />'
                 '<size x="0.161" y="0.403" z="0.161" /></drawbox>')
        lo, hi = 'x="-0.1" y="-0.1" z="-0.1"', 'x="3.32" y="1.1" z="1.1"'
    c0 = 10.0 * np.sqrt(2 * G * H)
    params = "".join(f'\n      <parameter key="{k}" value="{v}" />'
                     for k, v in {**_DSPH_PARAMS, "TimeMax": tmax, "TimeOut": tmax}.items())
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<case>
  <casedef>
    <constantsdef>
      <gravity x="0" y="0" z="-9.81" />
      <rhop0 value="1000" />
      <rhopgradient value="2" />
      <hswl value="0" auto="true" />
      <gamma value="7" />
      <speedsystem value="0" auto="true" />
      <coefsound value="20" />
      <speedsound value="{c0:.4f}" auto="false" />
      <hdp value="1.3" />
      <cflnumber value="0.2" />
    </constantsdef>
    <mkconfig boundcount="240" fluidcount="9" />
    <geometry>
      <definition dp="{dx}"><pointref x="0" y="0" z="0" /><pointmin {lo} /><pointmax {hi} /></definition>
      <commands><mainlist>
        <setdrawmode mode="full" />
        <setmkfluid mk="0" /><drawbox><boxfill>solid</boxfill>{fluid}</drawbox>
        <setmkbound mk="0" /><drawbox><boxfill>bottom | left | right | front | back</boxfill>{tank}</drawbox>
        {extra}
      </mainlist></commands>
    </geometry>
  </casedef>
  <execution>
    <parameters>{params}
      <simulationdomain><posmin x="default" y="default" z="default" /><posmax x="default" y="default" z="default + 50%" /></simulationdomain>
    </parameters>
  </execution>
</case>
"""


def run_dsph(bindir: Path, case: str, dx: float, steps: int, threads: int, tmp: Path) -> dict:
    gencase = next(iter(sorted(bindir.glob("GenCase*linux64"))), None)
    solver = next(iter(sorted(bindir.glob("DualSPHysics*CPU_linux64"))), None)
    if gencase is None or solver is None:
        raise FileNotFoundError(f"no GenCase_linux64 / DualSPHysics*CPU_linux64 in {bindir}")
    H = 2.0 if case == "dambreak2d" else 0.55
    dt_guess = 0.2 * 1.3 * dx / (10 * np.sqrt(2 * G * H))
    tmax = steps * dt_guess
    work = tmp / f"dsph_{case}"
    work.mkdir(exist_ok=True)
    (work / "case_Def.xml").write_text(dsph_xml(case, dx, tmax))
    shutil.copy(bindir / "DsphConfig.xml", work) if (bindir / "DsphConfig.xml").exists() else None
    env = dict(os.environ, LD_LIBRARY_PATH=str(bindir))
    g = subprocess.run([str(gencase), "case_Def", "case", "-save:all"], cwd=work, env=env, capture_output=True,
                       text=True)
    if g.returncode != 0:
        raise RuntimeError(g.stdout[-1500:] + g.stderr[-500:])
    nf = re.search(r"Total particles[^\n]*fluid=(\d+)", g.stdout)
    nt = re.search(r"Total particles?[^0-9]*([\d.,]+)", g.stdout) or re.search(r"Particles[^0-9]*([\d.,]+)", g.stdout)
    out = work / "out"
    s = subprocess.run([str(solver), "case", str(out), f"-ompthreads:{threads}", "-sv:csv", f"-tmax:{tmax}",
                        f"-tout:{tmax}"], cwd=work, env=env, capture_output=True, text=True)
    log = (out / "Run.out").read_text() if (out / "Run.out").exists() else s.stdout
    runtime = float(re.search(r"Simulation Runtime[^0-9]*([\d.]+)", log).group(1))
    nsteps = int(re.search(r"Steps of simulation[^0-9]*(\d+)", log).group(1))
    num = lambda m: int(m.group(1).replace(",", "").replace(".", "")) if m else None  # noqa: E731
    return {"code": f"DualSPHysics 5.4 CPU ({threads} OpenMP threads)", "particles": num(nt), "fluid": num(nf),
            "evaluations": 1, "mean_dt": tmax / nsteps, "steps": nsteps, "wall": runtime,
            "note": "Verlet, CFL 0.2, DBC one layer, Fourtakas density diffusion"}


# ----------------------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", choices=("dambreak2d", "test2"), default="dambreak2d")
    ap.add_argument("--dx", type=float, default=None, help="particle spacing [m] (default 0.01 / 0.0092)")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--ranks", default="1,2,4")
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="threads of the peers and of the threaded run")
    ap.add_argument("--pysph", help="python of a venv with PySPH")
    ap.add_argument("--dsph", help="folder with GenCase_linux64 and DualSPHysics5.4CPU_linux64")
    ap.add_argument("--only", default="mesosteel,pysph,dsph")
    ap.add_argument("--front", type=float, default=None, metavar="TSTAR",
                    help="dambreak2d only: run each code to T* = t sqrt(2g/a) (a = 1 m) and print its surge front "
                         "x/a instead of timing")
    args = ap.parse_args()
    dx = args.dx or (0.01 if args.case == "dambreak2d" else 0.0092)
    only = args.only.split(",")
    tmp = Path(tempfile.mkdtemp(prefix="sph_peers_"))
    print(f"sph_peers: {args.case}, dx = {dx} m, {args.steps} steps; {os.cpu_count()} cores, {load()} "
          f"at {time.strftime('%H:%M:%S UTC', time.gmtime())}", flush=True)
    if args.front is not None:
        t_end = args.front / np.sqrt(2 * G / 1.0)
        fronts = {"mesosteel": lambda: front_mesosteel(dx, t_end, args.threads, tmp),
                  "pysph": lambda: front_pysph(args.pysph, dx, t_end, args.threads) if args.pysph else None,
                  "dsph": lambda: front_dsph(Path(args.dsph), dx, t_end, args.threads, tmp) if args.dsph else None}
        for name in only:
            try:
                x = fronts[name]()
            except Exception as exc:  # noqa: BLE001 - a peer that fails is reported
                print(f"{name}: did not run ({type(exc).__name__}: {str(exc)[-300:]})", flush=True)
                continue
            if x is not None:
                print(f"{name}: surge front x/a = {x:.3f} at T* = {args.front:g} (t = {t_end:.4f} s), {load()}",
                      flush=True)
        shutil.rmtree(tmp, ignore_errors=True)
        return
    rows = []
    jobs = []
    if "mesosteel" in only:
        jobs += [(f"mesosteel {r}", lambda r=r: run_mesosteel(args.case, dx, args.steps, r, 1, tmp))
                 for r in (int(x) for x in args.ranks.split(","))]
        jobs.append(("mesosteel threads", lambda: run_mesosteel(args.case, dx, args.steps, 1, args.threads, tmp)))
    if "pysph" in only and args.pysph:
        jobs.append(("PySPH", lambda: run_pysph(args.pysph, args.case, dx, args.steps, args.threads)))
    if "dsph" in only and args.dsph:
        jobs.append(("DualSPHysics", lambda: run_dsph(Path(args.dsph), args.case, dx, args.steps, args.threads, tmp)))
    for name, job in jobs:
        before = load()
        try:
            r = job()
        except Exception as exc:  # a peer that is not built or fails is reported, not fatal
            print(f"{name}: did not run ({type(exc).__name__}: {str(exc)[-300:]})", flush=True)
            continue
        r["load"] = f"{before} -> {load()}"
        rows.append(r)
        print(json.dumps(r), flush=True)
    print(f"\n| code | particles (fluid) | evaluations/step | mean dt [s] | steps/s | fluid particle-steps/s | "
          f"physical s per wall s | load |")
    print("|---|---|---|---|---|---|---|---|")
    serial_fluid = next((r["fluid"] for r in rows if r["fluid"]), None)
    for r in rows:
        if r["fluid"] is None and r["code"].startswith("mesosteel"):
            r["fluid"] = serial_fluid  # the same case on every rank count
        sps = r["steps"] / r["wall"]
        fluid = r["fluid"] or r["particles"]
        print(f"| {r['code']} | {r['particles']} ({r['fluid']}) | {r['evaluations']} | {r['mean_dt']:.3e} | {sps:.2f} | "
              f"{fluid * sps:.3e} | {r['mean_dt'] * sps:.2e} | {r['load']} |")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
