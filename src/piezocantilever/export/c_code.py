"""C99 source of an exported estimator or controller (docs/theory.md section 14).

The generated ``NAME.h`` / ``NAME.c`` pair includes nothing but
``<math.h>`` and ``<stdint.h>``, allocates nothing, and keeps every
variable in one caller-owned state struct; the constants are ``static
const`` tables (read-only data, flash on a microcontroller). The step is a
transliteration of the Python loop it exports, statement by statement and
in the same order of evaluation:

* the modal recursion ``kernels.filters.modal_step`` and the dense one
  ``kernels.filters.dense_step`` (a linear estimator; the Kalman prediction
  step), with the missing-sample rules of ``kernels.filters.step``;
* ``kernels.observers.paper_run`` (the paper path);
* the controller part of ``kernels.loop.run_loop``: the holds of a missing
  sample, the estimator, the desired motion a_d with its clamp, the outer
  integral with its freeze conditions, two cascaded variable-structure
  observers, the MRC-PE or PI law and the amplifier clip.

Floating-point sums are never reassociated by a C99 compiler without
``-ffast-math``; a product and a sum fused into one rounding (contraction)
would change the last bits, which ISO C mode (``-std=c99``) leaves off in
gcc and the ``FP_CONTRACT`` pragma turns off in clang. With both, the
double-precision step reproduces Python to the last bit on IEEE-754
hardware, and to round-off elsewhere.

``check.c`` is a host tool (stdio, stdlib) that replays ``test_vectors.csv``
and prints the largest error; ``shim_source`` adds the timing and replay
entry points the verifier loads through ctypes.
"""

from __future__ import annotations

import re
import string
import textwrap
from dataclasses import dataclass

import numpy as np

from .manifest import step_columns
from .names import C_KEYWORDS, check_name
from .realization import Design, ExportError

__all__ = ["CSource", "generate", "check_name", "state_members", "input_columns",
           "output_columns", "C_KEYWORDS"]

@dataclass(frozen=True)
class CSource:
    """The two files of the port: ``header`` (NAME.h) and ``source`` (NAME.c)."""

    name: str
    header: str
    source: str


# ---------------------------------------------------------------------------
# literals

def _lit(x: float, single: bool) -> str:
    """An exact C literal of ``x`` (double) or of float32(x) (single)."""
    if single:
        v = float(np.float32(x))
        s = "%.9g" % v
        if not any(ch in s for ch in ".en"):
            s += ".0"
        return s + "f"
    s = repr(float(x))
    if not any(ch in s for ch in ".en"):
        s += ".0"
    return s


def _table(c, prefix: str, real: str, single: bool) -> str:
    """A static const declaration of one constant, every row commented."""
    name = f"{prefix}{c.name}"
    lines = textwrap.wrap(f"{c.meaning} [{c.unit}]", 88)
    head = "/* " + "\n   ".join(lines) + " */\n"
    v = c.value
    if v.ndim == 0:
        return head + f"static const {real} {name} = {_lit(v, single)};\n"
    dims = "".join(f"[{d}]" for d in v.shape)
    lines = [head + f"static const {real} {name}{dims} = {{"]
    if v.ndim == 1:
        for i, x in enumerate(v):
            lab = c.labels[i] if i < len(c.labels) else f"entry {i}"
            comma = "," if i < len(v) - 1 else ""
            lines.append(f"    {_lit(x, single)}{comma} /* {lab} */")
    else:
        for i, row in enumerate(v):
            lab = c.labels[i] if i < len(c.labels) else f"row {i}"
            comma = "," if i < len(v) - 1 else ""
            lines.append("    {" + ", ".join(_lit(x, single) for x in row) + "}" + comma
                         + f" /* {lab} */")
    lines.append("};\n")
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# state layout (shared with the ctypes mirror of the verifier and the SIL class)

def state_members(design: Design) -> list[tuple[str, str, int, str]]:
    """(C type, member name, count, comment) of the state struct, in order.

    Type "real" is ``NAME_real`` (double or float), "int32" is ``int32_t``.
    """
    n = design.n_states
    m: list[tuple[str, str, int, str]] = []
    if design.form == "paper":
        m.append(("real", "x", n, "stabilised inverse state"))
        m += [("real", "v_hat", 1, "voltage observer: estimate of V_o [V]"),
              ("real", "v_p", 1, "voltage observer: switching state p [V/s]")]
        if design.base_input == "position":
            m += [("real", "s_hat", 1, "base observer: estimate of S [m]"),
                  ("real", "s_p", 1, "base observer: switching state [m/s]"),
                  ("real", "r_hat", 1, "base-rate observer: estimate of S' [m/s]"),
                  ("real", "r_p", 1, "base-rate observer: switching state [m/s^2]")]
        m.append(("real", "v_c", 1, "complementary-filter voltage V_c [V]"))
    else:
        coords = "modal coordinates" if design.form == "modal" else "filter coordinates"
        m.append(("real", "x", n, f"estimator filter state ({coords})"))
    if design.kind == "estimator":
        m += [("real", "last", 1, "last force estimate [N]"),
              ("int32", "held", 1, "1 when the last estimate was held (a NaN input)")]
        if design.predictor:
            m.append(("int32", "predicted", 1, "1 when the last step was a prediction only "
                      "(NaN voltage)"))
        return m
    m += [("real", "a_hold", 1, "last valid stage position [m]"),
          ("real", "f_hat", 1, "last force estimate [N] (held over a missing sample)"),
          ("real", "base_ref", 1, "stage position at reset; S = -(a - base_ref) [m]"),
          ("real", "surface", 1, "surface position z_s0 along the advance [m]"),
          ("real", "z_int", 1, "outer force integral z_I [m]"),
          ("real", "u", 1, "last stage command [V]")]
    if design.controller == "mrcpe":
        m += [("real", "pos_hat", 1, "position observer: estimate of a [m]"),
              ("real", "pos_p", 1, "position observer: switching state [m/s]"),
              ("real", "vel_hat", 1, "velocity observer: estimate of a' [m/s]"),
              ("real", "vel_p", 1, "velocity observer: switching state [m/s^2]")]
    else:
        m.append(("real", "integ", 1, "PI integrator state [V]"))
    m += [("real", "a_d", 1, "last desired advance a_d [m]"),
          ("real", "velocity", 1, "last velocity estimate a' [m/s] (MRC-PE)"),
          ("real", "acceleration", 1, "last acceleration estimate a'' [m/s^2] (MRC-PE)"),
          ("int32", "v_missing", 1, "1 when the last voltage sample was missing"),
          ("int32", "a_missing", 1, "1 when the last position sample was missing"),
          ("int32", "frozen", 1, "1 when the outer integral was frozen (anti-windup)"),
          ("int32", "clipped", 1, "1 when the command was clipped to the amplifier range")]
    return m


def input_columns(design: Design) -> list[tuple[str, str]]:
    """(CSV column, meaning) of the step's inputs, in argument order."""
    return step_columns(design.kind, design.base_input)[0]


def output_columns(design: Design) -> list[tuple[str, str]]:
    """(CSV column, meaning) of the step's outputs: the return value first."""
    return step_columns(design.kind, design.base_input)[1]


# ---------------------------------------------------------------------------
# code templates (string.Template: $name; C braces stay as they are)

_SIGN = """\
/* sgn(e) as the observers use it: +1, -1, or 0 at e == 0. */
static $real ${P}sign($real e)
{
    return e > $ZERO ? $ONE : (e < $ZERO ? -$ONE : $ZERO);
}
"""

_PAPER = """\
/* The paper path (kernels.observers.paper_run): variable-structure observer of
   V_o' (paper eqs. 21-25), $BASE_DOC, the complementary filter
   V_c = (V_c + dt V_o' + eps dt V_o) / (1 + eps dt), and the stabilised inverse
   driven by V_c and S'' (docs/theory.md sections 6-7). */
static $real ${P}paper(${P}state *s, $real v, $real b)
{
    $real e = v - s->v_hat;
    $real sg = ${P}sign(e);
    const $real dv = s->v_p + ${P}K0V * e;
    $real acc;
$BASE_CODE
    s->v_c = (s->v_c + ${P}PDT * dv + ${P}EPS_DT * v) / ${P}DENOM;
    return ${P}filter(s->x, s->v_c, acc);
}
"""

_PAPER_POSITION = """\
    s->v_hat += ${P}PDT * dv;
    s->v_p += ${P}PDT * (${P}K1V * sg + ${P}K2V * e);
    {
        $real ds;
        e = b - s->s_hat;
        sg = ${P}sign(e);
        ds = s->s_p + ${P}K0A * e;
        s->s_hat += ${P}PDT * ds;
        s->s_p += ${P}PDT * (${P}K1A * sg + ${P}K2A * e);
        e = ds - s->r_hat;
        sg = ${P}sign(e);
        acc = s->r_p + ${P}K0B * e;
        s->r_hat += ${P}PDT * acc;
        s->r_p += ${P}PDT * (${P}K1B * sg + ${P}K2B * e);
    }"""

_PAPER_ACCELERATION = """\
    s->v_hat += ${P}PDT * dv;
    s->v_p += ${P}PDT * (${P}K1V * sg + ${P}K2V * e);
    acc = b;"""

_VSO = """\
/* One explicit-Euler step of a variable-structure observer
   (kernels.observers.vso_step, docs/theory.md section 7): returns the
   derivative estimate p + k0 (q - q_hat) of the state before the update. */
static $real ${P}vso($real *q_hat, $real *p, $real q, $real k0, $real k1, $real k2)
{
    const $real e = q - *q_hat;
    const $real sg = ${P}sign(e);
    const $real d = *p + k0 * e;
    *q_hat = *q_hat + ${P}DT * d;
    *p = *p + ${P}DT * (k1 * sg + k2 * e);
    return d;
}
"""


def _chain(terms, zero: str) -> str:
    """``t0 + t1 + ...`` of the terms with a non-zero coefficient, left to
    right (C sums left to right, as Python and numba do), or ``zero``.

    A term whose coefficient is exactly zero adds +0 or -0 to the running sum
    (the states and inputs are finite), which changes no value, at most the
    sign of an exact zero: leaving it out keeps the Python result bit for bit.
    """
    kept = [t for coef, t in terms if coef != 0.0]
    if not kept:
        return zero
    lines = [kept[0]]
    for t in kept[1:]:
        if len(lines[-1]) + 3 + len(t) > 70:
            lines.append("+ " + t)
        else:
            lines[-1] += " + " + t
    return "\n        ".join(lines)


def _dense_function(fname: str, P: str, real: str, names, mats, zero: str, doc: str) -> str:
    """One step of a dense filter (``kernels.filters.dense_step``), unrolled:
    y = D u + C x of the state before the update, then x <- A x + B u."""
    A, B, C, D = mats
    nA, nB, nC, nD = (P + n for n in names)
    n = A.shape[0]
    lines = ["/* " + "\n   ".join(textwrap.wrap(doc, 86)) + " */",
             f"static {real} {P}{fname}({real} x[{P.upper()}N_STATES],",
             f"    {real} u0, {real} u1)",
             "{", f"    {real} xn[{P.upper()}N_STATES];"]
    y = _chain([(D[0], f"{nD}[0] * u0"), (D[1], f"{nD}[1] * u1")]
               + [(C[i], f"{nC}[{i}] * x[{i}]") for i in range(n)], zero)
    lines.append(f"    const {real} y = {y};")
    for r in range(n):
        e = _chain([(B[r, 0], f"{nB}[{r}][0] * u0"), (B[r, 1], f"{nB}[{r}][1] * u1")]
                   + [(A[r, i], f"{nA}[{r}][{i}] * x[{i}]") for i in range(n)], zero)
        lines.append(f"    xn[{r}] = {e};")
    lines += [f"    x[{r}] = xn[{r}];" for r in range(n)]
    body = "\n".join(lines)
    for u in ("u0", "u1"):  # the prediction step has no voltage column
        if f"* {u}" not in body:
            lines.insert(4, f"    (void){u}; /* its column is zero */")
    lines += ["    return y;", "}", ""]
    return "\n".join(lines)


def _modal_function(P: str, real: str, T, C, D, zero: str) -> str:
    """One step of the real modal recursion (``kernels.filters.modal_step``),
    unrolled: the force of the state before the update, then each state from
    its own old value, the inputs, its left neighbour's old value and its right
    neighbour's (not yet updated), in the order of the Python loop."""
    n = T.shape[0]
    lines = ["/* One step of the real modal (tridiagonal) recursion",
             "   (kernels.filters.modal_step): returns the force C x + D u of the state",
             "   before the update; state r then",
             "   takes TRI[r] . [old x_(r-1), old x_r, x_(r+1), V, base]. */",
             f"static {real} {P}modal({real} x[{P.upper()}N_STATES],",
             f"    {real} u0, {real} u1)",
             "{"]
    y = _chain([(D[0], f"{P}D[0] * u0"), (D[1], f"{P}D[1] * u1")]
               + [(C[i], f"{P}C[{i}] * x[{i}]") for i in range(n)], zero)
    lines.append(f"    const {real} y = {y};")
    for r in range(n):
        if T[r, 1] != 0.0 or (r + 1 < n and T[r + 1, 0] != 0.0):
            lines.append(f"    const {real} old{r} = x[{r}];")
        terms = [(T[r, 1], f"{P}TRI[{r}][1] * old{r}"), (T[r, 3], f"{P}TRI[{r}][3] * u0"),
                 (T[r, 4], f"{P}TRI[{r}][4] * u1")]
        if r > 0:
            terms.append((T[r, 0], f"{P}TRI[{r}][0] * old{r - 1}"))
        if r < n - 1:
            terms.append((T[r, 2], f"{P}TRI[{r}][2] * x[{r + 1}]"))
        lines.append(f"    x[{r}] = {_chain(terms, zero)};")
    lines += ["    return y;", "}", ""]
    return "\n".join(lines)


def _filter_function(design: Design, P: str, real: str, zero: str) -> str:
    mats = [design.constant(n).value for n in ("A", "B", "C", "D")]
    doc = {"paper": "The stabilised inverse with its band limit, dense, as "
                    "kernels.observers.paper_run runs it (inputs V_c, S'').",
           "dense": "The estimator's filter, dense (kernels.filters.dense_step)."}
    return _dense_function("filter", P, real, ("A", "B", "C", "D"), mats, zero,
                           doc.get(design.form, doc["dense"]) + " Returns the force of the "
                           "state before the update, then updates it.")


def _predict_function(design: Design, P: str, real: str, zero: str) -> str:
    mats = [design.constant(n).value for n in ("PA", "PB", "PC", "PD")]
    return _dense_function("predict", P, real, ("PA", "PB", "PC", "PD"), mats, zero,
                           "The Kalman prediction step (no measurement update), dense, on a "
                           "missing voltage: returns the force of the state before the "
                           "update, then updates it.")


def _subst(text: str, **kw) -> str:
    return string.Template(text).substitute(**kw)


def _est_step(design: Design, P: str, real: str, single: bool) -> tuple[str, str, str]:
    """(helpers, step definition, step prototype) of an estimator export."""
    kw = dict(P=P, real=real, NX=f"{P.upper()}N_STATES", ZERO=_zero(single),
              ONE=_one(single))
    base_arg = "base_position_m" if design.base_input == "position" \
        else "base_acceleration_m_per_s2"
    proto = f"{real} {P}step({P}state *s, {real} voltage_v,\n    {real} {base_arg})"
    helpers = []
    if design.form == "paper":
        helpers += [_filter_function(design, P, real, _zero(single)), _subst(_SIGN, **kw),
                    _paper_helper(design, kw)]
        body = f"""\
{proto}
{{
    if (!isfinite(voltage_v) || !isfinite({base_arg})) {{
        /* a missing sample: hold the last estimate, leave the state untouched */
        s->held = 1;
        return s->last;
    }}
    s->held = 0;
    s->last = {P}paper(s, voltage_v, {base_arg});
    return s->last;
}}
"""
        return "\n".join(helpers), body, proto
    run = f"{P}modal(s->x, voltage_v, {base_arg})" if design.form == "modal" else \
        f"{P}filter(s->x, voltage_v, {base_arg})"
    Z = _zero(single)
    if design.form == "modal":
        helpers.append(_modal_function(P, real, design.constant("TRI").value,
                                       design.constant("C").value,
                                       design.constant("D").value, Z))
    else:
        helpers.append(_filter_function(design, P, real, Z))
    if design.predictor:
        helpers.append(_predict_function(design, P, real, Z))
    if design.predictor:
        body = f"""\
{proto}
{{
    if (!isfinite({base_arg})) {{
        /* a missing base sample: hold the last estimate, leave the state untouched */
        s->held = 1;
        return s->last;
    }}
    s->held = 0;
    if (isfinite(voltage_v)) {{
        s->predicted = 0;
        s->last = {run};
    }} else {{
        /* a missing voltage: the Kalman prediction step, no measurement update */
        s->predicted = 1;
        s->last = {P}predict(s->x, {_zero(single)}, {base_arg});
    }}
    return s->last;
}}
"""
    else:
        body = f"""\
{proto}
{{
    if (!isfinite(voltage_v) || !isfinite({base_arg})) {{
        /* a missing sample: hold the last estimate, leave the state untouched */
        s->held = 1;
        return s->last;
    }}
    s->held = 0;
    s->last = {run};
    return s->last;
}}
"""
    return "\n".join(helpers), body, proto


def _paper_helper(design: Design, kw: dict) -> str:
    pos = design.base_input == "position"
    code = _subst(_PAPER_POSITION if pos else _PAPER_ACCELERATION, **kw)
    doc = "two cascaded observers S -> S' -> S'' on the base position" if pos \
        else "the measured base acceleration S''"
    return _subst(_PAPER, BASE_CODE=code, BASE_DOC=doc, **kw)


def _zero(single: bool) -> str:
    return "0.0f" if single else "0.0"


def _one(single: bool) -> str:
    return "1.0f" if single else "1.0"


def _ctrl_step(design: Design, P: str, real: str, single: bool) -> tuple[str, str, str]:
    """(helpers, step and init/reset definitions, step prototype) of a controller."""
    Z, ONE = _zero(single), _one(single)
    kw = dict(P=P, real=real, NX=f"{P.upper()}N_STATES", ZERO=Z, ONE=ONE)
    fabs = "fabsf" if single else "fabs"
    helpers = []
    hold = "        fh = s->f_hat; /* hold the last estimate, state untouched */\n"
    if design.form == "paper":
        helpers += [_filter_function(design, P, real, Z), _subst(_SIGN, **kw),
                    _paper_helper(design, kw)]
        est = (f"    if (v_missing || s->a_missing) {{\n{hold}"
               f"    }} else {{\n"
               f"        fh = {P}paper(s, vm, sb);\n"
               f"    }}\n"
               f"    s->f_hat = fh;\n")
    else:
        if design.form == "modal":
            helpers.append(_modal_function(P, real, design.constant("TRI").value,
                                           design.constant("C").value,
                                           design.constant("D").value, Z))
            run = f"{P}modal(s->x, vm, sb)"
        else:
            helpers.append(_filter_function(design, P, real, Z))
            run = f"{P}filter(s->x, vm, sb)"
        if design.predictor:
            helpers.append(_predict_function(design, P, real, Z))
            on_v = (f"        /* the Kalman prediction step, no measurement update */\n"
                    f"        fh = {P}predict(s->x, {Z}, sb);\n")
        else:
            on_v = hold
        est = (f"    if (s->a_missing) {{\n{hold}"
               f"    }} else if (v_missing) {{\n{on_v}"
               f"    }} else {{\n"
               f"        fh = {run};\n"
               f"    }}\n"
               f"    s->f_hat = fh;\n")
    mrcpe = design.controller == "mrcpe"
    if mrcpe:
        if design.form != "paper":
            helpers.append(_subst(_SIGN, **kw))
        helpers.append(_subst(_VSO, **kw))
    proto = (f"{real} {P}step({P}state *s, {real} voltage_v, {real} stage_position_m,\n"
             f"    {real} desired_force_n, {real} desired_force_rate_n_per_s,\n"
             f"    {real} desired_force_accel_n_per_s2, {real} *stage_command_v)")
    if mrcpe:
        law = f"""\
    /* variable-structure observers on the measured advance: a -> a' -> a'' */
    vel = {P}vso(&s->pos_hat, &s->pos_p, am, {P}K0_POS, {P}K1_POS, {P}K2_POS);
    accel = {P}vso(&s->vel_hat, &s->vel_p, vel, {P}K0_VEL, {P}K1_VEL, {P}K2_VEL);
    u_prev = s->u;
    {{
        /* MRC-PE: sliding variable s = e' + lambda e, perturbation estimate psi_hat,
           u = (a_d'' - f_n - psi_hat - lambda e' - K sat(s / Phi)) / b_hat */
        const {real} e = am - a_d;
        const {real} ed = vel - a_d1;
        const {real} sv = ed + {P}SLOPE * e;
        const {real} fn = -{P}DAMP * vel - {P}OMEGA_SQ * am;
        const {real} psi = accel - fn - {P}B_HAT * u_prev;
        {real} sat = sv / {P}BOUNDARY;
        if (sat > {ONE}) {{
            sat = {ONE};
        }} else if (sat < -{ONE}) {{
            sat = -{ONE};
        }}
        u = (a_d2 - fn - psi - {P}SLOPE * ed - {P}GAIN * sat) / {P}B_HAT;
    }}
"""
        ff = f"""\
    a_d1 = desired_force_rate_n_per_s * {P}COMP;
    a_d2 = desired_force_accel_n_per_s2 * {P}COMP;
"""
        decl_ff = f"    {real} a_d1, a_d2, vel, accel;\n"
    else:
        law = f"""\
    u_prev = s->u;
    {{
        /* PI with conditional integration: no integration into a clipped command */
        const {real} e = a_d - am;
        const {real} ui = s->integ + {P}DT * {P}KI * e;
        u = {P}KP * e + ui;
        if (!((u > {P}U_HI && e > {Z}) || (u < {P}U_LO && e < {Z}))) {{
            s->integ = ui;
        }}
    }}
"""
        ff = ("    (void)desired_force_rate_n_per_s;   /* the PI has no feed-forward */\n"
              "    (void)desired_force_accel_n_per_s2;\n")
        decl_ff = ""
    body = f"""\
{proto}
{{
    {real} vm = voltage_v;
    {real} am = stage_position_m;
    {real} sb, fh, a_d, ferr, u, u_prev;
{decl_ff}    int v_missing, clamp, sat_prev;
    /* sensor samples: a missing one (NaN) reaches the estimator as missing
       (kernels.filters.step); the observers and the law hold the last position */
    v_missing = !isfinite(vm);
    s->v_missing = v_missing;
    if (!isfinite(am)) {{
        am = s->a_hold;
        s->a_missing = 1;
    }} else {{
        s->a_hold = am;
        s->a_missing = 0;
    }}
    /* force estimate from V_o and the base position S = -(a - a(0)) */
    sb = -(am - s->base_ref);
{est}    /* desired advance (paper Fig. 4, docs/theory.md section 8), clamped to the travel */
    a_d = s->surface + desired_force_n / {P}K_ASSUMED + fh / {P}K_C + s->z_int;
    clamp = 0;
    if (a_d > {P}TRAVEL_HI) {{
        a_d = {P}TRAVEL_HI;
        clamp = 1;
    }} else if (a_d < {P}TRAVEL_LO) {{
        a_d = {P}TRAVEL_LO;
        clamp = 1;
    }}
{ff}    /* outer integral of the force error, frozen while the command is clamped or
       the stage is far from a_d (anti-windup) */
    ferr = desired_force_n - fh;
    sat_prev = (s->u >= {P}U_HI && ferr > {Z}) || (s->u <= {P}U_LO && ferr < {Z});
    if (clamp || sat_prev || {fabs}(am - a_d) > {P}TOL_TRACK) {{
        s->frozen = 1;
    }} else {{
        s->frozen = 0;
        s->z_int += {P}DT * {P}OMEGA_I * ferr / {P}K_ASSUMED;
    }}
{law}    /* amplifier range */
    s->clipped = 0;
    if (u > {P}U_HI) {{
        u = {P}U_HI;
        s->clipped = 1;
    }} else if (u < {P}U_LO) {{
        u = {P}U_LO;
        s->clipped = 1;
    }}
    if (!isfinite(u)) {{
        u = u_prev;
    }}
    s->u = u;
    s->a_d = a_d;
"""
    body += ("    s->velocity = vel;\n    s->acceleration = accel;\n" if mrcpe else
             f"    s->velocity = {Z};\n    s->acceleration = {Z};\n")
    body += "    *stage_command_v = u;\n    return fh;\n}\n"
    return "\n".join(helpers), body, proto


def _reset_code(design: Design, P: str, real: str, single: bool) -> tuple[str, str, str]:
    """(init/reset definitions, init prototype, reset prototype)."""
    Z = _zero(single)
    clear = [f"    for (i = 0; i < {P.upper()}N_STATES; ++i) {{\n        s->x[i] = {Z};\n    }}"]
    for typ, name, count, _ in state_members(design):
        if name == "x" or count != 1:
            continue
        clear.append(f"    s->{name} = {'0' if typ == 'int32' else Z};")
    if design.kind == "estimator":
        init_p = f"void {P}init({P}state *s)"
        reset_p = f"void {P}reset({P}state *s)"
        code = f"""\
{reset_p}
{{
    int i;
{chr(10).join(clear)}
}}

{init_p}
{{
    {P}reset(s);
}}
"""
        return code, init_p, reset_p
    init_p = f"void {P}init({P}state *s)"
    reset_p = f"void {P}reset({P}state *s, {real} stage_position_m)"
    sets = ["    s->a_hold = stage_position_m;",
            "    s->base_ref = stage_position_m;",
            "    s->surface = stage_position_m;",
            f"    s->u = stage_position_m / {P}STAGE_GAIN;"]
    if design.controller == "mrcpe":
        sets.append("    s->pos_hat = stage_position_m;")
    else:
        sets.append("    s->integ = s->u;")
    code = f"""\
{reset_p}
{{
    int i;
{chr(10).join(clear)}
{chr(10).join(sets)}
    s->a_d = stage_position_m;
}}

{init_p}
{{
    {P}reset(s, {P}INITIAL_POSITION);
}}
"""
    return code, init_p, reset_p


def generate(design: Design, *, name: str, precision: str = "double",
             version: str = "", provenance: str = "") -> CSource:
    """The C99 pair NAME.h / NAME.c of ``design`` (module docstring).

    ``precision`` "double" or "single" (float32 everywhere: state,
    constants, arithmetic).
    """
    check_name(name)
    if precision not in ("double", "single"):
        raise ExportError(f"--precision {precision!r} must be 'double' or 'single'")
    single = precision == "single"
    if single:
        big = [c.name for c in design.constants
               if np.any(np.abs(c.value) > np.finfo(np.float32).max)]
        if big:
            raise ExportError(f"constants {big} exceed the float32 range: export in double "
                              "precision")
    P = f"{name}_"
    U = name.upper() + "_"
    real = f"{name}_real"
    if design.kind == "estimator":
        helpers, step, proto = _est_step(design, P, real, single)
    else:
        helpers, step, proto = _ctrl_step(design, P, real, single)
    reset, init_p, reset_p = _reset_code(design, P, real, single)
    code = "\n".join([helpers, step, reset])
    # declare exactly the constants the code uses (an unused static const is a warning)
    consts = list(design.constants)
    # the sizes of the tables are macros of the header
    used = [c for c in consts if re.search(rf"\b{re.escape(P + c.name)}\b", code)]
    tables = "\n".join(_table(c, P, real, single) for c in used)
    title = _title(design, precision)
    doc_inputs = "\n".join(f" *     {col:<30s} {mean}" for col, mean in input_columns(design))
    doc_outputs = "\n".join(f" *     {col:<30s} {mean}" for col, mean in output_columns(design))
    members = []
    for typ, mname, count, comment in state_members(design):
        ctype = real if typ == "real" else "int32_t"
        dim = f"[{U}N_STATES]" if mname == "x" else ("" if count == 1 else f"[{count}]")
        members.append(f"    {ctype} {mname}{dim}; /* {comment} */")
    usage = (f" *     {name}_state s;\n *     {name}_init(&s);\n"
             + (f" *     each sample: f = {name}_step(&s, voltage_v, base);\n"
                if design.kind == "estimator" else
                f" *     each period: f = {name}_step(&s, voltage_v, stage_position_m,\n"
                f" *                      fd, fd_rate, fd_accel, &u);  then apply u\n"
                f" *     {name}_reset(&s, position) restarts at a measured contact "
                "position [m].\n"))
    about_h = _wrap(f"{name}.h: {title}.") + "\n *\n" + _wrap(
        f"Generated by piezocantilever {version} (docs/theory.md section 14); export again "
        f"rather than edit. {provenance}")
    header = f"""\
/* {about_h[3:]}
 *
 * Usage (no dynamic memory, no global state: all of it lives in the struct):
{usage} *
 * Step inputs, sampled at t_k every {design.dt:.6g} s:
{doc_inputs}
 * Step outputs:
{doc_outputs}
 *
 * Compile as C99 without -ffast-math and without floating-point contraction
 * (gcc: -std=c99, or -ffp-contract=off in a GNU mode) for round-off agreement
 * with the Python {"loop" if design.kind == "controller" else "estimator"}.
 */
#ifndef {U}H
#define {U}H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {{
#endif

/* the arithmetic type of the port: {precision} precision */
typedef {"float" if single else "double"} {real};

#define {U}N_STATES {max(design.n_states, 1)} /* states of the estimator's filter */
#define {U}SAMPLE_TIME_S {_lit(design.dt, False)} /* sample time [s] */

typedef struct {name}_state {{
{chr(10).join(members)}
}} {name}_state;

/* Start from the design's initial state. */
{init_p};
/* Start again{" from rest at the measured stage position [m]" if design.kind == "controller"
              else " from the zero state"}. */
{reset_p};
/* One sample; returns the force estimate [N]{" and writes the stage command [V]"
                                               if design.kind == "controller" else ""}. */
{proto};

#ifdef __cplusplus
}}
#endif

#endif /* {U}H */
"""
    about = _wrap(f"{name}.c: {title}.") + "\n *\n" + _wrap(
        f"Generated by piezocantilever {version} (docs/theory.md section 14). "
        f"{_realisation_doc(design)} Missing samples: "
        f"{design.info['hold_assumptions'].get('missing_samples', '')}. Every constant below "
        "is commented with its meaning and SI unit.")
    source = f"""\
/* {about[3:]}
 */
#include "{name}.h"

#include <math.h>

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

{tables}
{code}"""
    return CSource(name=name, header=header, source=source)


def _title(design: Design, precision: str) -> str:
    est = {"kalman": "steady-state Kalman force estimator", "inverse":
           "causal reflected inverse force estimator", "lpm": "lumped-model (LPM) force "
           "estimator", "observer": "the paper's observer-path force estimator"}[design.estimator]
    n = design.options.get("n_modes", 4)
    model = "LPM" if design.estimator == "lpm" else f"DPM-{n}"
    rate = f"{design.rate_hz / 1e3:.6g} kHz"
    if design.kind == "controller":
        law = "MRC-PE" if design.controller == "mrcpe" else "PI"
        return f"{law} force controller with a {est} ({model}) at {rate}, {precision} precision"
    return f"{est}, {model}, base {design.base_input}, at {rate}, {precision} precision"


def _wrap(text: str, width: int = 86) -> str:
    """``text`` as the lines of a C block comment (each starting with " * ")."""
    return "\n".join(" * " + ln for ln in textwrap.wrap(text, width))


def _realisation_doc(design: Design) -> str:
    if design.kind == "controller":
        return ("The controller step of kernels.loop.run_loop, statement by statement: "
                "holds, estimator (the estimator's own recursion), desired motion, outer "
                "integral, "
                + ("observers, MRC-PE law" if design.controller == "mrcpe" else "PI law")
                + ", amplifier clip.")
    if design.form == "modal":
        return ("The estimator runs in its real modal coordinates (tridiagonal recursion, "
                "kernels.filters.modal_step), as the Python estimator does.")
    if design.form == "dense":
        return "The estimator runs as a dense filter (kernels.filters.dense_step), as the " \
            "Python estimator does."
    return "The paper path of kernels.observers.paper_run."
