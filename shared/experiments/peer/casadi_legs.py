"""The peer side of `cargo bench -p uavmp-experiments --bench peer` (docs/benchmarks.md
"Peer: CasADi + FATROP / IPOPT").

Reads the legs the bench wrote (JSON: aircraft constants, bounds, boundary states, domes with
the obstacle margin, the straight-line guess) and solves each leg's minimum-time problem of
docs/specification.md "Stage 3" in CasADi by direct multiple shooting:

* N intervals of equal length t_f/N (t_f free), one or more classic RK4 steps per interval;
* states x, y, h, V, gamma, psi, alpha, mu and controls alpha_rate, roll_rate, throttle, the
  controls piecewise constant within their bounds;
* state bounds and the dome constraints r^2/R^2 - 1 >= 0 (R = radius + margin, as
  shared/gpm/src/aircraft_leg.rs writes them) at the N + 1 nodes;
* x, y, h, V, gamma, psi, mu fixed at both ends, alpha free;
* objective t_f, started from the straight-line guess.

Three solvers on the same NLP: FATROP on generated C code, IPOPT on generated C code and IPOPT
on CasADi's own evaluation of the expression graph. The generated code is compiled once per
(aircraft, number of domes, N, RK4 steps) with `cc -O3 -shared -fPIC`; those compile times
are reported apart from the solve times.

One JSON line per leg is appended to the output file as soon as the leg is done, so that the
bench can go on after a crash of this process. With --serve it builds every solver, says
"ready" on stdout, then solves the legs whose indices arrive on stdin, one at a time, and
answers "done <index>" after each (everything else it or the solvers print goes to stderr):
the bench times its own solver right before and after each leg, and starts the process again
after a crash, for the next leg.
"""

import argparse
import hashlib
import json
import math
import os
import subprocess
import sys
import time
import traceback

import casadi as ca

RHO0 = 1.225  # kg/m^3, uavmp_model::aircraft::RHO0_KGPM3
# The scales of shared/gpm/src/aircraft_leg.rs (state_scale, control_scale, time_scale): the
# decision variables are the states, controls and t_f divided by these.
X_SCALE = [1e4, 1e4, 1e4, 100.0, 1.0, 1.0, 1.0, 1.0]
U_SCALE = [0.1, 0.1, 1.0]
T_SCALE = 100.0
NX, NU = 8, 3
SOLVERS = ("fatrop_cg", "ipopt_cg", "ipopt")


def log(msg):
    print(f"[peer] {msg}", file=sys.stderr, flush=True)


def dynamics(ac, x, u):
    """docs/specification.md's point-mass model; the same equations as
    shared/gpm/src/aircraft_leg.rs `aircraft_dynamics`."""
    h, v, gam, psi, alpha, mu = x[2], x[3], x[4], x[5], x[6], x[7]
    rho = (1.0 - h * (0.0065 / 288.15)) ** 4.2559 * RHO0
    q = 0.5 * rho * v * v
    cl = ac["cl0"] + ac["cl_alpha"] * alpha
    cd = ac["cd0"] + ac["k_induced"] * cl * cl
    lift = q * cl * ac["wing_area_m2"]
    drag = q * cd * ac["wing_area_m2"]
    thrust = u[2] * rho * (ac["thrust_max_n"] / RHO0)
    m, g = ac["mass_kg"], ac["gravity_mps2"]
    normal = lift + thrust * ca.sin(alpha)
    return ca.vertcat(
        v * ca.cos(gam) * ca.sin(psi),
        v * ca.cos(gam) * ca.cos(psi),
        v * ca.sin(gam),
        (thrust * ca.cos(alpha) - drag) / m - ca.sin(gam) * g,
        (normal * ca.cos(mu) - ca.cos(gam) * (m * g)) / (v * m),
        normal * ca.sin(mu) / (v * m * ca.cos(gam)),
        u[0],
        u[1],
    )


class Transcription:
    """The multiple-shooting NLP for one aircraft, number of domes, N and RK4 steps; the
    domes' centres and radii (margin included) are its parameters, the boundary states and
    bounds its lbx/ubx, so one NLP (and one compiled library) serves every leg of its kind.

    Variables, stage by stage as FATROP's structure detection needs them:
    [z_0, v_0, z_1, v_1, ..., z_{N-1}, v_{N-1}, z_N], z_k = (scaled state, t_f/T_SCALE),
    v_k = scaled controls. Constraints: for k = 0..N-1 the gap-closing z_{k+1} - F(z_k, v_k)
    (9 equalities) followed by the domes at node k; then the domes at node N."""

    def __init__(self, ac, n_domes, n, rk4_steps):
        self.ac, self.n_domes, self.n, self.rk4_steps = ac, n_domes, n, rk4_steps
        xs = ca.DM(X_SCALE)
        us = ca.DM(U_SCALE)
        z = ca.SX.sym("z", NX + 1)
        v = ca.SX.sym("v", NU)
        x, u, tf = z[:NX] * xs, v * us, z[NX] * T_SCALE
        h = tf / (n * rk4_steps)
        xk = x
        for _ in range(rk4_steps):
            k1 = dynamics(ac, xk, u)
            k2 = dynamics(ac, xk + 0.5 * h * k1, u)
            k3 = dynamics(ac, xk + 0.5 * h * k2, u)
            k4 = dynamics(ac, xk + h * k3, u)
            xk = xk + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        step = ca.Function("step", [z, v], [ca.vertcat(xk / xs, z[NX])])
        p = ca.SX.sym("p", 4 * n_domes)  # per dome: x, y, z, radius + margin

        def domes(zk):
            out = []
            for i in range(n_domes):
                cx, cy, cz, r = p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]
                dx = (zk[0] * X_SCALE[0] - cx) / r
                dy = (zk[1] * X_SCALE[1] - cy) / r
                dz = (zk[2] * X_SCALE[2] - cz) / r
                out.append(dx * dx + dy * dy + dz * dz - 1.0)
            return out

        dome_fn = ca.Function("domes", [z, p], [ca.vertcat(*domes(z))]) if n_domes else None
        # The NLP as an MX graph calling `step` and `domes` once per stage (mapped), so that
        # the generated C code holds each of them and their derivatives once, called in loops
        # (fully expanded, N = 100 gives ~33 MB of C that cc -O3 does not get through in
        # minutes). The uncompiled IPOPT gets the same graph expanded to SX ("expand").
        nz = NX + 1 + NU
        self.nw = nz * n + NX + 1
        w = ca.MX.sym("w", self.nw)
        pm = ca.MX.sym("p", 4 * n_domes)
        # Column k of `stages` is (z_k, v_k): one reshape, no per-stage slices.
        stages = ca.reshape(w[:nz * n], nz, n)
        zk, vk = stages[:NX + 1, :], stages[NX + 1:, :]
        z_last = w[nz * n:]
        gap = ca.horzcat(zk[:, 1:], z_last) - step.map(n)(zk, vk)
        if n_domes:
            dmap = dome_fn.map(n)(zk, ca.repmat(pm, 1, n))
            # Column-wise: gap_0, domes_0, gap_1, domes_1, ... then the domes at node N.
            g = ca.vertcat(ca.reshape(ca.vertcat(gap, dmap), -1, 1), dome_fn(z_last, pm))
        else:
            g = ca.reshape(gap, -1, 1)
        eq = ([True] * (NX + 1) + [False] * n_domes) * n + [False] * n_domes
        self.nlp = {"x": w, "f": w[n * nz + NX], "g": g, "p": pm}
        self.equality = eq

    def key(self):
        raw = json.dumps([self.ac, self.n_domes, self.n, self.rk4_steps], sort_keys=True)
        return hashlib.sha256(raw.encode()).hexdigest()[:16]

    def z_index(self, k):
        return k * (NX + 1 + NU)

    def v_index(self, k):
        return k * (NX + 1 + NU) + NX + 1

    def bounds(self, leg, guess):
        """lbx/ubx: state and t_f bounds at every node, controls within their
        bounds, the seven fixed boundary values at nodes 0 and N (alpha free)."""
        inf = math.inf
        sb, cb, tb = leg["state_bounds"], leg["control_bounds"], leg["tf_bound"]
        lbx, ubx = [-inf] * self.nw, [inf] * self.nw
        for k in range(self.n + 1):
            i = self.z_index(k)
            for j in range(NX):
                lo, hi = sb[j]
                lbx[i + j] = lo / X_SCALE[j] if lo is not None else -inf
                ubx[i + j] = hi / X_SCALE[j] if hi is not None else inf
            if k < self.n:
                iv = self.v_index(k)
                for j in range(NU):
                    lbx[iv + j] = cb[j][0] / U_SCALE[j]
                    ubx[iv + j] = cb[j][1] / U_SCALE[j]
            # t_f is a state of every stage (FATROP's stage structure); bounded at every
            # node, so that no stage runs backwards while the gaps are still open.
            lbx[i + NX] = tb[0] / T_SCALE
            ubx[i + NX] = tb[1] / T_SCALE
        for k, s in ((0, guess["start"]), (self.n, guess["end"])):
            i = self.z_index(k)
            for j in range(NX):
                if j != 6:  # alpha free at both ends
                    lbx[i + j] = ubx[i + j] = s[j] / X_SCALE[j]
        ng = self.n * (NX + 1) + (self.n + 1) * self.n_domes
        lbg, ubg = [], []
        for k in range(self.n):
            lbg += [0.0] * (NX + 1) + [0.0] * self.n_domes
            ubg += [0.0] * (NX + 1) + [inf] * self.n_domes
        lbg += [0.0] * self.n_domes
        ubg += [inf] * self.n_domes
        assert len(lbg) == ng
        return lbx, ubx, lbg, ubg

    def initial(self, guess):
        """The straight-line guess interpolated linearly onto the N + 1 nodes (it is linear
        in time already), t_f its duration, the guess's controls."""
        t, xs, us = guess["t_s"], guess["states"], guess["controls"]
        tf = t[-1]
        w0 = [0.0] * self.nw

        def interp(tk, rows):
            j = max(0, min(len(t) - 2, next((i for i in range(len(t) - 1) if t[i + 1] >= tk), len(t) - 2)))
            a = 0.0 if t[j + 1] == t[j] else (tk - t[j]) / (t[j + 1] - t[j])
            return [rows[j][c] + a * (rows[j + 1][c] - rows[j][c]) for c in range(len(rows[j]))]

        for k in range(self.n + 1):
            tk = tf * k / self.n
            x = interp(tk, xs)
            i = self.z_index(k)
            for j in range(NX):
                w0[i + j] = x[j] / X_SCALE[j]
            w0[i + NX] = tf / T_SCALE
            if k < self.n:
                u = interp(tk, us)
                iv = self.v_index(k)
                for j in range(NU):
                    w0[iv + j] = u[j] / U_SCALE[j]
        return w0

    def params(self, leg, guess):
        p = []
        for o in guess["domes"]:
            p += [o["x_m"], o["y_m"], o["z_m"], o["radius_m"] + leg["margin_m"]]
        return p


def compile_library(t, solver_name, opts, build_dir):
    """Generates the C code of the NLP's functions that `solver_name` calls (objective,
    constraints, their derivatives, the Lagrangian's Hessian), compiles it with
    `cc -O3 -shared -fPIC` and makes the solver on the compiled library. Returns the solver
    and the seconds spent generating and compiling (0 when the library was already built)."""
    os.makedirs(build_dir, exist_ok=True)
    name = f"peer_{solver_name}_{t.key()}"
    c_file = os.path.join(build_dir, name + ".c")
    so_file = os.path.join(build_dir, name + ".so")
    t0 = time.perf_counter()
    s = ca.nlpsol("gen", solver_name, t.nlp, opts)
    cwd = os.getcwd()
    os.chdir(build_dir)
    try:
        s.generate_dependencies(name + ".c")
    finally:
        os.chdir(cwd)
    gen_s = time.perf_counter() - t0
    compile_s = 0.0
    with open(c_file, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    stamp = so_file + ".sha256"
    cached = os.path.exists(so_file) and os.path.exists(stamp) and open(stamp).read() == digest
    if not cached:
        t0 = time.perf_counter()
        cc = os.environ.get("CC", "cc")
        r = subprocess.run([cc, "-O3", "-shared", "-fPIC", c_file, "-o", so_file, "-lm"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{cc} failed: {r.stderr.strip()[:500]}")
        compile_s = time.perf_counter() - t0
        with open(stamp, "w") as f:
            f.write(digest)
    solver = ca.nlpsol(f"{solver_name}_cg", solver_name, so_file, opts)
    return solver, {"generate_s": gen_s, "compile_s": compile_s, "cached": cached,
                    "c_bytes": os.path.getsize(c_file)}


def solver_options(kind, t, constr_tol):
    quiet = {"print_time": False}
    if kind.startswith("fatrop"):
        o = dict(quiet)
        o["structure_detection"] = "auto"
        o["equality"] = t.equality
        f = {"print_level": 0}
        if constr_tol is not None:
            f["constr_viol_tol"] = constr_tol
        o["fatrop"] = f
        return "fatrop", o
    o = dict(quiet)
    i = {"print_level": 0, "sb": "yes"}
    if constr_tol is not None:
        i["constr_viol_tol"] = constr_tol
    o["ipopt"] = i
    return "ipopt", o


class Solvers:
    """The three solvers of one transcription, built once; their one-off costs kept."""

    def __init__(self, t, build_dir, constr_tol):
        self.t = t
        self.solvers = {}
        self.setup = {}
        self.errors = {}
        for kind in SOLVERS:
            plugin, opts = solver_options(kind, t, constr_tol)
            t0 = time.perf_counter()
            try:
                if kind.endswith("_cg"):
                    s, info = compile_library(t, plugin, opts, build_dir)
                else:
                    s, info = ca.nlpsol(kind, plugin, t.nlp, {**opts, "expand": True}), {}
                info["setup_s"] = time.perf_counter() - t0
                self.solvers[kind] = s
                self.setup[kind] = info
                log(f"{kind} for {t.n_domes} dome(s): ready in {info['setup_s']:.1f} s {info}")
            except Exception as e:  # a solver that cannot be built is reported, not fatal
                self.errors[kind] = f"{type(e).__name__}: {e}"
                log(f"{kind} for {t.n_domes} dome(s) unavailable: {self.errors[kind]}")


def check_nodes(t, leg, guess, w):
    """The solution at the nodes against the problem: worst bound excess as a share of each
    bound's range (states and controls), smallest dome clearance beyond radius + margin, and
    the largest gap-closing defect in scaled units."""
    n = t.n
    worst = 0.0
    sb, cb = leg["state_bounds"], leg["control_bounds"]
    for k in range(n + 1):
        i = t.z_index(k)
        for j in range(NX):
            lo, hi = sb[j]
            if lo is None or hi is None:
                continue
            val = w[i + j] * X_SCALE[j]
            worst = max(worst, (lo - val) / (hi - lo), (val - hi) / (hi - lo))
        if k < n:
            iv = t.v_index(k)
            for j in range(NU):
                lo, hi = cb[j]
                val = w[iv + j] * U_SCALE[j]
                worst = max(worst, (lo - val) / (hi - lo), (val - hi) / (hi - lo))
    clearance = math.inf
    for k in range(n + 1):
        i = t.z_index(k)
        px, py, ph = (w[i + j] * X_SCALE[j] for j in range(3))
        for o in guess["domes"]:
            d = math.sqrt((px - o["x_m"]) ** 2 + (py - o["y_m"]) ** 2 + (ph - o["z_m"]) ** 2)
            clearance = min(clearance, d - o["radius_m"] - leg["margin_m"])
    return worst, clearance


def solve_one(sv, kind, leg, guess):
    t = sv.t
    if kind not in sv.solvers:
        return {"status": "unavailable", "success": False, "error": sv.errors.get(kind, "?")}
    s = sv.solvers[kind]
    lbx, ubx, lbg, ubg = t.bounds(leg, guess)
    w0 = t.initial(guess)
    p = t.params(leg, guess)
    t0 = time.perf_counter()
    r = s(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=p)
    ms = (time.perf_counter() - t0) * 1e3
    st = s.stats()
    w = r["x"].full().ravel().tolist()
    g = r["g"].full().ravel().tolist()
    tf = w[t.z_index(0) + NX] * T_SCALE
    defect = 0.0
    for k in range(t.n):
        base = k * (NX + 1 + t.n_domes)
        defect = max(defect, max(abs(x) for x in g[base:base + NX + 1]))
    worst, clearance = check_nodes(t, leg, guess, w)
    controls = [[w[t.v_index(k) + j] * U_SCALE[j] for j in range(NU)] for k in range(t.n)]
    nodes_ok = worst <= 1e-6 and clearance >= -1e-3 and defect <= 1e-6
    success = bool(st.get("success", False))
    status = str(st.get("return_status", "?"))
    if kind.startswith("fatrop"):
        # FATROP's return_status is a number; its flag and CasADi's unified status say more.
        flag = st.get("fatrop", {}).get("return_flag", "?")
        status = "Solve_Succeeded" if success else \
            f"flag_{flag}_{st.get('unified_return_status', '?')}"
    return {
        "status": status,
        "success": success,
        "ms": ms,
        # FATROP's iter_count leaves out its restoration phase's iterations; the Hessian
        # evaluations count both solvers' iterations alike.
        "iterations": int(st.get("iter_count", -1)),
        "hessians": int(st.get("n_call_nlp_hess_l", -1)),
        "t_f": tf,
        "alpha0": w[t.z_index(0) + 6] * X_SCALE[6],
        "controls": controls,
        "worst_bound_share": worst,
        "node_clearance_m": clearance,
        "max_defect": defect,
        "nodes_ok": nodes_ok,
    }


def finite(v):
    """JSON has no NaN or infinity: those become null."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: finite(x) for k, x in v.items()}
    if isinstance(v, list):
        return [finite(x) for x in v]
    return v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--legs", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--build", required=True)
    ap.add_argument("--start", type=int, default=0, help="first leg index to solve")
    ap.add_argument("--stop", type=int, default=None, help="solve legs before this index only")
    ap.add_argument("--serve", action="store_true",
                    help="solve the legs whose indices arrive on stdin, one per line")
    a = ap.parse_args()
    with open(a.legs) as f:
        data = json.load(f)
    n, m = data["settings"]["n"], data["settings"]["rk4_steps"]
    constr_tol = data["settings"].get("constr_tol")
    log(f"casadi {ca.__version__}, N = {n}, {m} RK4 step(s) per interval, "
        f"constraint tolerance {constr_tol if constr_tol is not None else 'default'}")
    cache = {}
    out = open(a.out, "a")

    def write(row):
        out.write(json.dumps(finite(row), allow_nan=False) + "\n")
        out.flush()

    if a.serve:
        # The answers get their own copy of stdout, and fd 1 becomes stderr: what the solvers'
        # C code prints can then never end up inside an answer line.
        proto = os.fdopen(os.dup(1), "w", buffering=1)
        os.dup2(2, 1)
        # Every solver is built before "ready", so that no code generation or compilation
        # falls between the bench's timings of a leg; each build's costs are reported with
        # the first leg served.
        setup = {}
        for leg in data["legs"]:
            for guess in leg["guesses"]:
                try:
                    t = Transcription(leg["aircraft"], len(guess["domes"]), n, m)
                except Exception as e:  # reported again with the leg's own row
                    log(f"{leg['name']}: {type(e).__name__}: {e}")
                    continue
                if t.key() not in cache:
                    cache[t.key()] = Solvers(t, a.build, constr_tol)
                    setup[t.key()] = {"domes": t.n_domes, **cache[t.key()].setup}
        print("ready", file=proto, flush=True)
        # One leg index per line on stdin, "done <index>" once its row is written.
        for line in sys.stdin:
            li = int(line)
            row = solve_row(li, data["legs"][li], cache, a.build, constr_tol, n, m)
            row["setup"].update(setup)
            setup = {}
            write(row)
            print(f"done {li}", file=proto, flush=True)
    else:
        for li, leg in enumerate(data["legs"]):
            if li < a.start or (a.stop is not None and li >= a.stop):
                continue
            write(solve_row(li, leg, cache, a.build, constr_tol, n, m))
    out.close()


def solve_row(li, leg, cache, build, constr_tol, n, m):
    """Every solver from every guess of one leg: its result row."""
    row = {"index": li, "name": leg["name"], "guesses": [], "setup": {}}
    try:
        for gi, guess in enumerate(leg["guesses"]):
            t = Transcription(leg["aircraft"], len(guess["domes"]), n, m)
            if t.key() not in cache:
                cache[t.key()] = Solvers(t, build, constr_tol)
                row["setup"][t.key()] = {"domes": t.n_domes, **cache[t.key()].setup}
            sv = cache[t.key()]
            res = {}
            for kind in SOLVERS:
                try:
                    res[kind] = solve_one(sv, kind, leg, guess)
                except Exception as e:
                    res[kind] = {"status": "error", "success": False,
                                 "error": f"{type(e).__name__}: {e}"}
                r = res[kind]
                log(f"{leg['name']} guess {gi} {kind}: {r.get('status')} "
                    f"{r.get('ms', float('nan')):.0f} ms, {r.get('iterations', '-')} it, "
                    f"t_f {r.get('t_f', float('nan')):.3f}")
            row["guesses"].append(res)
    except Exception as e:
        row["error"] = f"{type(e).__name__}: {e}"
        log(f"{leg['name']}: {row['error']}\n{traceback.format_exc()}")
    return row

if __name__ == "__main__":
    main()
