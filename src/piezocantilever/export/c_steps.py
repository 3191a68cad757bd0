"""The step functions of an exported estimator or controller in C
(docs/theory.md sections 14.2-14.3), rendered from the template files of
:mod:`.templates`: the estimator's missing-sample rule written once (the
``NAME_estimate`` function, ``templates/estimate.c``), the estimator step,
the paper path, the controller step with its safe state, and init/reset.
Each is a transliteration of the Python step, statement by statement:
``kernels.filters.step``, ``kernels.observers.paper_run`` and the controller
period ``kernels.controller.controller_period``.
"""

from __future__ import annotations

from .c_linear import filter_function, literal, modal_function
from .realization import Design
from .templates import render

__all__ = ["step_code", "reset_code", "split_prediction"]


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


def step_code(design: Design, P: str, real: str, single: bool) -> tuple[str, str, str]:
    """(helpers, step definition, step prototype) of an estimator or controller export."""
    kw = dict(P=P, real=real, ZERO=literal(0.0, single), ONE=literal(1.0, single),
              NX=f"{P.upper()}N_STATES")
    helpers = _estimate(design, kw)
    if design.kind == "estimator":
        base = "base_position_m" if design.base_input == "position" else \
            "base_acceleration_m_per_s2"
        proto = f"{real} {P}step({P}state *s, {real} voltage_v,\n    {real} {base})"
        step = render("estimator_step.c", PROTO=proto, BASE=base, PREDICTED="    s->predicted = "
                      "how == 2;\n" if design.predictor else "", **kw)
        return "\n".join(helpers), step, proto
    mrcpe = design.controller == "mrcpe"
    if mrcpe:
        helpers += [render("vso.c", **kw)] if design.form == "paper" else \
            [render("sign.c", **kw), render("vso.c", **kw)]
    proto = (f"{real} {P}step({P}state *s, {real} voltage_v, {real} stage_position_m,\n"
             f"    {real} desired_force_n, {real} desired_force_rate_n_per_s,\n"
             f"    {real} desired_force_accel_n_per_s2, {real} *stage_command_v)")
    rates = ("vel", "accel") if mrcpe else (kw["ZERO"],) * 2
    step = render("controller_step.c", PROTO=proto, FABS="fabsf" if single else "fabs",
                  DECL_FF=f"    {real} a_d1, a_d2, vel, accel;\n" if mrcpe else "",
                  FEEDFORWARD=render("mrcpe_feedforward.c" if mrcpe else "pi_feedforward.c",
                                     **kw),
                  LAW=render("mrcpe_law.c" if mrcpe else "pi_law.c", **kw),
                  ESTIMATES="    s->velocity = %s;\n    s->acceleration = %s;\n" % rates, **kw)
    return "\n".join(helpers), step, proto


def reset_code(design: Design, P: str, real: str, single: bool,
               members) -> tuple[str, str, str]:
    """(init/reset definitions, init prototype, reset prototype); ``members``
    the state layout (:func:`~piezocantilever.export.c_code.state_members`)."""
    Z = literal(0.0, single)
    sets = [f"    s->{name} = {'0' if typ == 'int32' else Z};"
            for typ, name, count, _ in members if name != "x" and count == 1]
    init_p = f"void {P}init({P}state *s)"
    if design.kind == "estimator":
        reset_p, start = f"void {P}reset({P}state *s)", f"{P}reset(s);"
    else:
        reset_p = f"void {P}reset({P}state *s, {real} stage_position_m)"
        first = "pos_hat = stage_position_m" if design.controller == "mrcpe" else "integ = s->u"
        sets += [f"    s->{v};" for v in (
            "a_hold = stage_position_m", "base_ref = stage_position_m",
            "surface = stage_position_m", f"u = stage_position_m / {P}STAGE_GAIN", first,
            "a_d = stage_position_m")]
        start = f"{P}reset(s, {P}INITIAL_POSITION);"
    return render("reset.c", RESET_PROTO=reset_p, INIT_PROTO=init_p, START=start, ZERO=Z,
                  NX=f"{P.upper()}N_STATES", SETS="\n".join(sets)), init_p, reset_p
