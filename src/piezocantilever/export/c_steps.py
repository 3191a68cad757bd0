"""The C of an exported step (docs/theory.md sections 14.1-14.3), rendered
from the template files of :mod:`.templates`: exact literals and the
constant tables; the linear recursions, one function each, unrolled in the
order of evaluation of the Python step (``kernels.filters.modal_step`` and
``kernels.filters.dense_step``); the estimator's missing-sample rule written
once (``NAME_estimate``, templates/estimate.c); the estimator step, the paper
path (``kernels.observers.paper_run``), the controller step with its safe
state (``kernels.controller.controller_period``), and init/reset.

A coefficient that is exactly zero is never multiplied (:func:`chain`); the
design sets the round-off residues of the structure's zeros to exact zeros
(:func:`~piezocantilever.export.realization.structural_zeros`).
"""

from __future__ import annotations

import textwrap

import numpy as np

from .realization import Design
from .templates import render

__all__ = ["literal", "table", "chain", "modal_function", "filter_function", "step_code",
           "split_prediction"]


def literal(x: float, single: bool) -> str:
    """An exact C literal of ``x`` (double) or of float32(x) (single)."""
    s = "%.9g" % float(np.float32(x)) if single else repr(float(x))
    if not any(ch in s for ch in ".en"):
        s += ".0"
    return s + "f" if single else s


def table(c, prefix: str, real: str, single: bool) -> str:
    """A static const declaration of one constant, every row commented."""
    name, v = f"{prefix}{c.name}", c.value
    head = "/* " + "\n   ".join(textwrap.wrap(f"{c.meaning} [{c.unit}]", 88)) + " */\n"
    if v.ndim == 0:
        return head + f"static const {real} {name} = {literal(v, single)};\n"
    lines = [head + f"static const {real} {name}{''.join(f'[{d}]' for d in v.shape)} = {{"]
    for i, x in enumerate(v):
        lab = c.labels[i] if i < len(c.labels) else f"{'entry' if v.ndim == 1 else 'row'} {i}"
        text = literal(x, single) if v.ndim == 1 else \
            "{" + ", ".join(literal(e, single) for e in x) + "}"
        lines.append(f"    {text}{',' if i < len(v) - 1 else ''} /* {lab} */")
    return "\n".join(lines + ["};\n"])


def chain(terms, zero: str) -> str:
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


def _force(P: str, names: str, C, D, real: str, zero: str) -> str:
    """The line forming y = D u + C x of the state before the update."""
    nC, nD = (P + n for n in names)
    y = chain([(D[0], f"{nD}[0] * u0"), (D[1], f"{nD}[1] * u1")]
              + [(C[i], f"{nC}[{i}] * x[{i}]") for i in range(len(C))], zero)
    return f"    const {real} y = {y};"


def modal_function(design: Design, kw: dict) -> str:
    """One step of the real modal recursion (``kernels.filters.modal_step``),
    unrolled: the force of the state before the update, then each state from
    its own old value, the inputs, its left neighbour's old value and its right
    neighbour's (not yet updated), in the order of the Python loop. ``kw``:
    the template fields P, real, ZERO, NX (:mod:`.c_steps`)."""
    P, real, zero = kw["P"], kw["real"], kw["ZERO"]
    T, C, D = (design.constant(n).value for n in ("TRI", "C", "D"))
    n = T.shape[0]
    lines = [_force(P, ("C", "D"), C, D, real, zero)]
    for r in range(n):
        if T[r, 1] != 0.0 or (r + 1 < n and T[r + 1, 0] != 0.0):
            lines.append(f"    const {real} old{r} = x[{r}];")
        terms = [(T[r, 1], f"{P}TRI[{r}][1] * old{r}"), (T[r, 3], f"{P}TRI[{r}][3] * u0"),
                 (T[r, 4], f"{P}TRI[{r}][4] * u1")]
        if r > 0:
            terms.append((T[r, 0], f"{P}TRI[{r}][0] * old{r - 1}"))
        if r < n - 1:
            terms.append((T[r, 2], f"{P}TRI[{r}][2] * x[{r + 1}]"))
        lines.append(f"    x[{r}] = {chain(terms, zero)};")
    return render("modal.c", BODY="\n".join(lines), **kw)


def filter_function(design: Design, kw: dict, *, predict: bool = False) -> str:
    """The estimator's dense filter (``predict``: the Kalman prediction step),
    one step of ``kernels.filters.dense_step`` unrolled: y = D u + C x of the
    state before the update, then x <- A x + B u."""
    P, real, zero = kw["P"], kw["real"], kw["ZERO"]
    names = ("PA", "PB", "PC", "PD") if predict else ("A", "B", "C", "D")
    A, B, C, D = (design.constant(n).value for n in names)
    nA, nB = P + names[0], P + names[1]
    lines = [_force(P, names[2:], C, D, real, zero)]
    for r in range(A.shape[0]):
        e = chain([(B[r, 0], f"{nB}[{r}][0] * u0"), (B[r, 1], f"{nB}[{r}][1] * u1")]
                  + [(A[r, i], f"{nA}[{r}][{i}] * x[{i}]") for i in range(A.shape[0])], zero)
        lines.append(f"    xn[{r}] = {e};")
    lines += [f"    x[{r}] = xn[{r}];" for r in range(A.shape[0])]
    body = "\n".join(lines)
    unused = "".join(f"    (void){u}; /* its column is zero */\n" for u in ("u1", "u0")
                     if f"* {u}" not in body)  # the prediction step has no voltage column
    doc = ("The Kalman prediction step (no measurement update), dense, on a missing voltage:"
           if predict else "The stabilised inverse with its band limit, dense, as "
           "kernels.observers.paper_run runs it (inputs V_c, S'')." if design.form == "paper"
           else "The estimator's filter, dense (kernels.filters.dense_step).")
    doc += (" returns" if predict else " Returns") + " the force of the state before the " \
        "update, then updates it."
    return render("dense.c", DOC="\n   ".join(textwrap.wrap(doc, 86)),
                  FNAME="predict_rest" if predict else "filter", UNUSED=unused, BODY=body, **kw)


def split_prediction(design: Design) -> bool:
    """The design's prediction step carries its random walk as an exact
    integrator (:func:`~piezocantilever.export.realization.random_walk_split`)."""
    return any(c.name == "PV" for c in design.constants)


def _prediction(design: Design, kw: dict) -> tuple[list[str], str]:
    """(helpers, predict branch of NAME_estimate) of the Kalman prediction step."""
    P = kw["P"]
    helpers = [filter_function(design, kw, predict=True)]
    if not split_prediction(design):
        return helpers + [render("predict_dense.c", **kw)], render(
            "predict_branch.c", END_PREDICTION="", **kw)
    pg = float(design.constant("PG").value)
    helpers.append(render("predict_split.c", Z_UPDATE="" if pg == 0.0 else
                          f"    s->z = s->z + {P}PG * b;\n", **kw))
    end = f"    if (s->in_prediction) {{\n        {P}end_prediction(s);\n    }}\n"
    return helpers, render("predict_branch.c", END_PREDICTION=end, **kw)


def _estimate(design: Design, kw: dict) -> list[str]:
    """The helpers of the estimator and ``NAME_estimate``, its missing-sample rule."""
    P = kw["P"]
    if design.form == "paper":
        pos = design.base_input == "position"
        base = render("paper_position.c" if pos else "paper_acceleration.c", **kw)
        doc = "two cascaded observers S -> S' -> S'' on the base position" if pos \
            else "the measured base acceleration S''"
        helpers = [filter_function(design, kw), render("sign.c", **kw),
                   render("paper.c", BASE_CODE=base.rstrip("\n"), BASE_DOC=doc, **kw)]
        run = f"{P}paper(s, v, b)"
    elif design.form == "modal":
        helpers = [modal_function(design, kw)]
        run = f"{P}modal(s->x, v, b)"
    else:
        helpers = [filter_function(design, kw)]
        run = f"{P}filter(s->x, v, b)"
    more, branch = _prediction(design, kw) if design.predictor else ([], "")
    on_v, hold_v = ("runs the Kalman prediction step", "") if design.predictor else \
        ("holds as well", " || !isfinite(v)")
    return helpers + more + [render("estimate.c", ON_VOLTAGE=on_v, HOLD_ON_VOLTAGE=hold_v,
                                    PREDICT=branch, RUN=run, **kw)]


def step_code(design: Design, P: str, real: str, single: bool, members) -> tuple[str, tuple]:
    """(the C of the step: helpers, step, init and reset; the prototypes of
    init, reset and step) of an estimator or controller export; ``members``
    the state layout (:func:`~piezocantilever.export.c_code.state_members`)."""
    kw = dict(P=P, real=real, ZERO=literal(0.0, single), ONE=literal(1.0, single),
              NX=f"{P.upper()}N_STATES")
    helpers = _estimate(design, kw)
    sets = [f"    s->{name} = {'0' if typ == 'int32' else kw['ZERO']};"
            for typ, name, count, _ in members if name != "x" and count == 1]
    init_p = f"void {P}init({P}state *s)"
    if design.kind == "estimator":
        base = "base_position_m" if design.base_input == "position" else \
            "base_acceleration_m_per_s2"
        proto = render("proto_estimator.c", BASE=base, **kw).rstrip("\n")
        step = render("estimator_step.c", PROTO=proto, BASE=base, PREDICTED="    s->predicted = "
                      "how == 2;\n" if design.predictor else "", **kw)
        reset_p, start = f"void {P}reset({P}state *s)", f"{P}reset(s);"
    else:
        mrcpe = design.controller == "mrcpe"
        if mrcpe:
            helpers += [render("vso.c", **kw)] if design.form == "paper" else \
                [render("sign.c", **kw), render("vso.c", **kw)]
        proto = render("proto_controller.c", **kw).rstrip("\n")
        rates = ("vel", "accel") if mrcpe else (kw["ZERO"],) * 2
        step = render("controller_step.c", PROTO=proto, FABS="fabsf" if single else "fabs",
                      DECL_FF=f"    {real} a_d1, a_d2, vel, accel;\n" if mrcpe else "",
                      FEEDFORWARD=render("mrcpe_feedforward.c" if mrcpe else
                                         "pi_feedforward.c", **kw),
                      LAW=render("mrcpe_law.c" if mrcpe else "pi_law.c", **kw),
                      ESTIMATES="    s->velocity = %s;\n    s->acceleration = %s;\n" % rates,
                      **kw)
        reset_p = f"void {P}reset({P}state *s, {real} stage_position_m)"
        sets.append(render("reset_controller.c", FIRST="pos_hat = stage_position_m" if mrcpe
                           else "integ = s->u", **kw).rstrip("\n"))
        start = f"{P}reset(s, {P}INITIAL_POSITION);"
    reset = render("reset.c", RESET_PROTO=reset_p, INIT_PROTO=init_p, START=start,
                   SETS="\n".join(sets), **kw)
    return "\n".join(helpers + [step, reset]), (init_p, reset_p, proto)
