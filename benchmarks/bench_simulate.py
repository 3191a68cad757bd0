"""Forward simulation speed of the public path, against plain compiled loops,
scipy.signal.lsim(interp=False) and python-control, on the same models in the
same run, with the arithmetic bound of each case.

    python benchmarks/bench_simulate.py [--samples 1000000] [--repeat 9]
                                        [--lsim-samples 200000] [--json PATH]

Cases (exact ZOH, 10 MHz): the paper's DPM-2 and DPM-8 with the four inputs
[S'', f, f', f''] and the voltage; and sensors other than the preset, through
``CantileverModel.simulate`` (tip-mass ratios 0-3, resistors off the root,
1-3 outputs, DPM-2 to DPM-16). For each it prints ns/sample of

- the public path (``simulate_linear`` or ``model.simulate``, checks included);
- plain numba loops computing the same outputs from the same modal
  coefficients (the obvious loop, and the one with the first output folded
  into the states), and for one output the same loop in C (gcc -O3);
- ``scipy.signal.lsim(interp=False)`` and python-control's discrete
  ``forced_response`` (timed on ``--lsim-samples`` samples);

each compiled path twice, returning a new array and writing into a buffer
the caller holds (``out=`` for the public path), since a new array costs
every path the same page faults; the ratios (public / fastest plain loop,
with new arrays and with buffers: target <= 1.2 each; lsim / public: target
>= 100), the largest difference relative to lsim (target 1e-9, and 1e-12
where SIMD reorders the sums), the same for the plain loop (lsim's own
rounding), and against the same recursion run in extended precision; and
the arithmetic bound: flops and bytes a sample, the flop rate reached, and
the latency bound of the recursion (3 dependent operations a sample per
group of 8 modes, each as long as one measured here). Times are the best
CPU time of the thread over ``--repeat`` rounds, each round running every
compiled path once in turn (all paths are single-threaded; BLAS is held to
one thread). Writes the figures as JSON
(default benchmarks/results/bench_simulate.json).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# single-threaded BLAS: the few small matrix products here (the ZOH
# exponential) gain nothing from threads, and on a busy 2-core machine a BLAS
# worker thread waiting for a core stalls them for milliseconds
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import numba as nb  # noqa: E402
import scipy.signal  # noqa: E402

from piezocantilever import presets  # noqa: E402
from piezocantilever.cli.warm_up import warm_up  # noqa: E402
from piezocantilever.kernels.modal import modal_form  # noqa: E402
from piezocantilever.models import dpm  # noqa: E402
from piezocantilever.models.simulate import simulate_linear  # noqa: E402

DT = 1e-7  # 10 MHz
LANES = 8
BUFFER = "caller's buffer"


# -- plain compiled references: the obvious loops, scalar, no blocking
@nb.njit(cache=False, fastmath=False)
def plain_modal(mr, mi, wr, wi, gr, gi, d, u, y):
    """z_i[k+1] = mu_i z_i[k] + w_i . u[k];  y_o[k] = d_o . u[k] + Re sum_i g_oi z_i[k]."""
    n_m = mr.shape[0]
    zr = np.zeros(n_m)
    zi = np.zeros(n_m)
    for k in range(u.shape[1]):
        for o in range(gr.shape[0]):
            acc = 0.0
            for j in range(u.shape[0]):
                acc += d[o, j] * u[j, k]
            for i in range(n_m):
                acc += gr[o, i] * zr[i] - gi[o, i] * zi[i]
            y[o, k] = acc
        for i in range(n_m):
            a, b = zr[i], zi[i]
            dr = 0.0
            di = 0.0
            for j in range(u.shape[0]):
                dr += wr[i, j] * u[j, k]
                di += wi[i, j] * u[j, k]
            zr[i] = mr[i] * a - mi[i] * b + dr
            zi[i] = mr[i] * b + mi[i] * a + di


@nb.njit(cache=False, fastmath=False)
def plain_folded(mr, mi, wr, wi, hr, hi, d, u, y):
    """The same with output 0 folded into the states (zeta_i = g_0i z_i): y_0
    is a plain sum, the other outputs Re(h_oi zeta_i) with h = g_o / g_0."""
    n_m = mr.shape[0]
    zr = np.zeros(n_m)
    zi = np.zeros(n_m)
    for k in range(u.shape[1]):
        for o in range(hr.shape[0]):
            acc = 0.0
            for j in range(u.shape[0]):
                acc += d[o, j] * u[j, k]
            if o == 0:
                for i in range(n_m):
                    acc += zr[i]
            else:
                for i in range(n_m):
                    acc += hr[o, i] * zr[i] - hi[o, i] * zi[i]
            y[o, k] = acc
        for i in range(n_m):
            a, b = zr[i], zi[i]
            dr = 0.0
            di = 0.0
            for j in range(u.shape[0]):
                dr += wr[i, j] * u[j, k]
                di += wi[i, j] * u[j, k]
            zr[i] = mr[i] * a - mi[i] * b + dr
            zi[i] = mr[i] * b + mi[i] * a + di


@nb.njit(cache=False, fastmath=False)
def dependent_chain(n, a, b):
    """x = (a x - b x) + b, n times: three dependent operations a step, the
    shape of the modal recursion's critical path."""
    x = 0.5
    for _ in range(n):
        x = (a * x - b * x) + b
    return x


C_SOURCE = r"""
void modal(int nm, int nin, long n, const double *mr, const double *mi,
           const double *wr, const double *wi, const double *d, const double *u, double *y) {
  double zr[64] = {0}, zi[64] = {0};
  for (long k = 0; k < n; k++) {
    double acc = 0.0;
    for (int j = 0; j < nin; j++) acc += d[j] * u[j * n + k];
    for (int i = 0; i < nm; i++) {
      double a = zr[i], b = zi[i], dr = 0.0, di = 0.0;
      acc += a;
      for (int j = 0; j < nin; j++) {
        double uj = u[j * n + k];
        dr += wr[i * nin + j] * uj;
        di += wi[i * nin + j] * uj;
      }
      zr[i] = mr[i] * a - mi[i] * b + dr;
      zi[i] = mr[i] * b + mi[i] * a + di;
    }
    y[k] = acc;
  }
}
"""


def c_reference(workdir: Path):
    """The folded one-output modal loop in C (gcc -O3 -march=native), or None."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        return None
    src, lib = workdir / "modal.c", workdir / "modal.so"
    src.write_text(C_SOURCE)
    subprocess.run([gcc, "-O3", "-march=native", "-fPIC", "-shared", "-o", str(lib), str(src)],
                   check=True)
    fn = ctypes.CDLL(str(lib)).modal
    P = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_long] + [P] * 7
    return lambda *arrays: fn(arrays[0].shape[0], arrays[-2].shape[0], arrays[-2].shape[1],
                              *[a.ctypes.data_as(P) for a in arrays])


def best_of_interleaved(paths, repeat):
    """Best CPU time of the calling thread of each path over ``repeat``
    rounds, each round running every path once in turn, so that a slow
    phase of a shared machine falls on all paths alike and the ratios stay
    fair; every path here is single-threaded, and the time other processes
    hold the core does not count. Returns ({name: s}, {name: last result})."""
    best = {name: float("inf") for name in paths}
    outs = {}
    for _ in range(repeat):
        for name, fn in paths.items():
            t0 = time.thread_time()
            outs[name] = fn()
            best[name] = min(best[name], time.thread_time() - t0)
    return best, outs


def folded_coefficients(dm):
    """Modal coefficients with output 0 folded in (as the kernel scales them)."""
    f = modal_form(dm.Ad, dm.Bd, dm.C, dm.D)
    c = f.G[0]
    H = f.G / c[None, :]
    H[0] = 1.0
    W = c[:, None] * f.W
    parts = [np.ascontiguousarray(a) for a in (f.mu.real, f.mu.imag, W.real, W.imag,
                                                H.real, H.imag, dm.D)]
    plain = [np.ascontiguousarray(a) for a in (f.mu.real, f.mu.imag, f.W.real, f.W.imag,
                                                f.G.real, f.G.imag, dm.D)]
    return f, parts, plain


def extended_reference(dm, u, m):
    """The dense recursion of the same (double) Ad, Bd, C, D in extended
    precision over the first m samples: the rounding of the recursion alone."""
    Ad, Bd, C, D = (np.asarray(a, dtype=np.longdouble) for a in (dm.Ad, dm.Bd, dm.C, dm.D))
    x = np.zeros(Ad.shape[0], dtype=np.longdouble)
    ul = np.asarray(u[:, :m], dtype=np.longdouble)
    y = np.empty((C.shape[0], m), dtype=np.longdouble)
    for k in range(m):
        y[:, k] = C @ x + D @ ul[:, k]
        x = Ad @ x + Bd @ ul[:, k]
    return y


def arithmetic(n_m, n_in, n_out, real_rows):
    """Flops and bytes a sample of the modal loop (padding lanes not counted)."""
    rec = 6 * n_m  # complex multiply-add mu z + p: 4 mul, 2 add (+ the drive below)
    drive = n_m * 2 * (2 * n_in - 1) + 2 * n_m  # w . u for Re and Im, added to mu z
    outs = n_m  # folded output: one add a mode
    outs += sum((2 if real else 4) * n_m for real in real_rows)
    feed = n_out * (2 * n_in - 1)
    flops = rec + drive + outs + feed
    bytes_ = 8 * (n_in + n_out)  # inputs read, outputs written, once each
    return flops, bytes_


def bench_case(case, n, n_lsim, cref, repeat, chain_ns):
    import control
    model, call, u, outputs = case["model"], case["call"], case["u"], case["outputs"]
    t = np.arange(n) * DT
    dm = model.discretize(DT)
    f, parts, plain = folded_coefficients(dm)
    U = np.ascontiguousarray(np.vstack(u))
    yp = np.empty((model.n_outputs, n))
    yf = np.empty((model.n_outputs, n))
    plain_modal(*plain, U[:, :10], yp[:, :10])
    plain_folded(*parts, U[:, :10], yf[:, :10])
    yb = np.empty((model.n_outputs, n))
    loops = {"plain numba modal loop": lambda y: plain_modal(*plain, U, y),
             "plain numba folded loop": lambda y: plain_folded(*parts, U, y)}
    if cref is not None and model.n_outputs == 1:
        wr, wi = np.ascontiguousarray(parts[2]), np.ascontiguousarray(parts[3])
        d0 = np.ascontiguousarray(dm.D[0])
        loops["plain C folded loop (gcc -O3)"] = lambda y: cref(parts[0], parts[1], wr, wi, d0,
                                                                U, y)
    # each path twice: writing into a buffer the caller holds, and into a new
    # array (a fresh result costs the same page faults to every path)
    paths = {"public path": lambda: call(t, u),
             f"public path, {BUFFER}": lambda: call(t, u, out=yb)}
    for name, fn in loops.items():
        paths[name] = (lambda fn=fn: fn(np.empty((model.n_outputs, n))))
        paths[f"{name}, {BUFFER}"] = (lambda fn=fn, name=name: fn(
            yp if "modal" in name else yf if "numba" in name else yb[0]))
    rows, outs = best_of_interleaved(paths, repeat)
    y = outs["public path"].y
    sec = rows["public path"]
    sec_out = rows[f"public path, {BUFFER}"]
    plain_new = min(rows[k] for k in loops)
    plain_buf = min(rows[f"{k}, {BUFFER}"] for k in loops)
    plain_fastest = min(plain_new, plain_buf)

    m = min(n, n_lsim)
    t0 = time.thread_time()
    _, y_lsim, _ = scipy.signal.lsim(model.to_scipy(), U[:, :m].T, t[:m], interp=False)
    lsim_s = (time.thread_time() - t0) * n / m
    rows["scipy.signal.lsim(interp=False)"] = lsim_s
    sys_d = control.c2d(control.ss(model.A, model.B, model.C, model.D), DT, method="zoh")
    t0 = time.thread_time()
    control.forced_response(sys_d, t[:m], U[:, :m])
    rows["control.forced_response (c2d zoh)"] = (time.thread_time() - t0) * n / m

    y_lsim = np.atleast_2d(y_lsim.T).reshape(model.n_outputs, m)
    scale = np.max(np.abs(y_lsim), axis=1)
    m_ext = min(m, 3000)
    y_ext = extended_reference(dm, U, m_ext)
    ext_scale = np.max(np.abs(y_ext), axis=1).astype(float)
    n_m = len(f.mu)
    H = f.G / f.G[0][None, :]
    real_rows = [bool(np.all(np.abs(H[o].imag) <= 8 * np.finfo(float).eps * np.abs(H[o])))
                 for o in range(1, model.n_outputs)]
    flops, bytes_ = arithmetic(n_m, model.n_inputs, model.n_outputs, real_rows)
    groups = -(-n_m // LANES)
    ns = {k: v / n * 1e9 for k, v in rows.items()}
    return {
        "case": case["name"], "samples": n, "modes": n_m, "inputs": model.n_inputs,
        "outputs": list(outputs),
        "ns_per_sample": ns,
        "ratio_public_to_fastest_plain_loop": sec / plain_new,
        "ratio_public_to_fastest_plain_loop_in_buffers": sec_out / plain_buf,
        "ratio_public_to_fastest_plain_loop_any": min(sec, sec_out) / plain_fastest,
        "speedup_vs_plain_scalar_modal_loop": rows[f"plain numba modal loop, {BUFFER}"]
        / sec_out,
        "speedup_vs_lsim": lsim_s / sec,
        "max_rel_diff_vs_lsim": float(np.max(np.abs(y[:, :m] - y_lsim).max(axis=1) / scale)),
        "max_rel_diff_plain_loop_vs_lsim": float(
            np.max(np.abs(yp[:, :m] - y_lsim).max(axis=1) / scale)),
        "max_rel_diff_vs_extended_precision": float(np.max(
            np.abs(y[:, :m_ext] - y_ext.astype(float)).max(axis=1) / ext_scale)),
        "max_rel_diff_plain_loop_vs_extended_precision": float(np.max(
            np.abs(yp[:, :m_ext] - y_ext.astype(float)).max(axis=1) / ext_scale)),
        "flops_per_sample": flops, "bytes_per_sample": bytes_,
        "gflops": flops / ns["public path"],
        "gbytes_per_s": bytes_ / ns["public path"],
        "latency_bound_ns_per_sample": groups * 3 * chain_ns,
    }


def cases(n):
    rng = np.random.default_rng(1)
    base = presets.prc400()
    L = base.cantilever.length
    out = []

    def paper(n_modes):
        model = dpm(base, n_modes, form="static-correction").derivative_inputs.select(
            outputs=["voltage"])
        u4 = rng.standard_normal((4, n)) * np.array([[10.0], [1e-7], [1e-1], [1e3]])
        return {"name": f"paper DPM-{n_modes}, 4 inputs [S'', f, f', f''], voltage",
                "model": model, "u": u4, "outputs": ["voltage"],
                "call": lambda t, u, **o: simulate_linear(model, t, u, **o)}

    def sensor(n_modes, ratio, start_frac, outputs, inputs, points=()):
        s = base.with_cantilever(tip_mass=ratio * base.beam_mass)
        if start_frac:
            pr = base.piezoresistor
            s = s.with_piezoresistor(start=start_frac * L, end=start_frac * L + (pr.end - pr.start))
        cm = dpm(s, n_modes, form="static-correction", points=points)
        model = cm.realization.select(inputs=inputs, outputs=outputs)
        sig = {"base_acceleration": rng.standard_normal(n) * 10.0,
               "force": rng.standard_normal(n) * 1e-8}
        given = [sig[k] for k in inputs]
        kw = dict(zip(inputs, given))
        return {"name": f"DPM-{n_modes}, tip-mass ratio {ratio:g}, resistor from "
                        f"{start_frac:g} L, inputs {inputs}, outputs {outputs}",
                "model": model, "u": given, "outputs": outputs,
                "call": lambda t, u, **o: cm.simulate(t, outputs=outputs, **kw, **o)}

    out.append(paper(2))
    out.append(paper(8))
    out.append(sensor(8, 3.0, 0.0, ["voltage", "tip_deflection"],
                      ["base_acceleration", "force"]))
    out.append(sensor(4, 1.0, 0.25, ["voltage"], ["force"]))
    pts = (0.5 * L,)
    out.append(sensor(16, 0.5, 0.1, ["voltage", "tip_deflection", f"w@{pts[0]:.6g}"],
                      ["base_acceleration", "force"], points=pts))
    out.append(sensor(2, 0.0, 0.0, ["tip_deflection", "voltage"], ["force"]))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--lsim-samples", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--json", default=str(Path(__file__).parent / "results"
                                          / "bench_simulate.json"))
    a = ap.parse_args()
    print(f"kernel load/compile: {warm_up():.3f} s (first run on a machine compiles; "
          "later ones load the disk cache)")
    dependent_chain(10, 0.5, 0.25)
    steps = 20_000_000
    chain = best_of_interleaved({"chain": lambda: dependent_chain(steps, 0.999, 0.001)},
                                3)[0]["chain"] / steps / 3 * 1e9
    print(f"one dependent floating-point operation: {chain:.3f} ns (measured)")
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        cref = c_reference(Path(tmp))
        for case in cases(a.samples):
            r = bench_case(case, a.samples, a.lsim_samples, cref, a.repeat, chain)
            results.append(r)
            print(f"\n{r['case']}: {r['modes']} modes, {r['samples']:,} samples at "
                  f"{1 / DT / 1e6:g} MHz")
            for k, v in r["ns_per_sample"].items():
                print(f"  {k:<44s} {v:10.2f} ns/sample")
            print(f"  public / fastest plain loop, new arrays:   "
                  f"{r['ratio_public_to_fastest_plain_loop']:8.2f}  (target <= 1.2)")
            print(f"  the same, each into the caller's buffer:   "
                  f"{r['ratio_public_to_fastest_plain_loop_in_buffers']:8.2f}  (target <= 1.2)")
            print(f"  speed-up over the plain scalar modal loop: "
                  f"{r['speedup_vs_plain_scalar_modal_loop']:8.2f}x")
            print(f"  speed-up over lsim(interp=False):          "
                  f"{r['speedup_vs_lsim']:8.1f}x (target >= 100)")
            print(f"  max |y - y_lsim| / max |y_lsim|:           "
                  f"{r['max_rel_diff_vs_lsim']:8.1e} (plain loop: "
                  f"{r['max_rel_diff_plain_loop_vs_lsim']:.1e})")
            print(f"  against extended precision:                "
                  f"{r['max_rel_diff_vs_extended_precision']:8.1e} (plain loop: "
                  f"{r['max_rel_diff_plain_loop_vs_extended_precision']:.1e})")
            print(f"  arithmetic: {r['flops_per_sample']} flops and {r['bytes_per_sample']} "
                  f"bytes a sample -> {r['gflops']:.2f} GFLOP/s, {r['gbytes_per_s']:.2f} GB/s; "
                  f"latency bound {r['latency_bound_ns_per_sample']:.2f} ns/sample")
    path = Path(a.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"dependent_op_ns": chain, "cases": results}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
