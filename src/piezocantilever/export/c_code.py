"""C99 source of an exported estimator or controller (docs/theory.md section 14).

The generated ``NAME.h`` / ``NAME.c`` pair includes nothing but
``<math.h>`` and ``<stdint.h>``, allocates nothing, and keeps every
variable in one caller-owned state struct; the constants are ``static
const`` tables (read-only data, flash on a microcontroller). The step is a
transliteration of the Python loop it exports, statement by statement and
in the same order of evaluation (section 14.2): the recursions of
``kernels.filters`` with their missing-sample rule (section 14.3), the paper
path ``kernels.observers.paper_run``, and the controller part of
``kernels.loop.run_loop`` with its controller period
``kernels.controller.controller_period``. The fixed code is C template files
shipped with the package (:mod:`.templates`); :mod:`.c_steps` renders the
recursions and the step functions, :mod:`.c_host` the host tools.

The floating-point rules that make the double-precision step reproduce
Python to the last bit (no reassociation, no contraction; ``#error`` under
``-ffast-math``) are docs/theory.md section 14.10.
"""

from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass

import numpy as np

from .c_steps import literal, split_prediction, step_code, table
from .manifest import check_name, step_columns
from .realization import Design, ExportError
from .templates import render

__all__ = ["CSource", "generate", "state_members"]

@dataclass(frozen=True)
class CSource:
    """The two files of the port: ``header`` (NAME.h) and ``source`` (NAME.c)."""

    name: str
    header: str
    source: str


# ---------------------------------------------------------------------------
# state layout (shared with the ctypes mirror of the verifier and the SIL class)

_FLAGS = {"held", "predicted", "in_prediction", "v_missing", "a_missing", "frozen", "clipped",
          "safe_hold"}  # the int32 members; the others are NAME_real


def _scalars(*pairs) -> list[tuple[str, str, int, str]]:
    return [("int32" if n in _FLAGS else "real", n, 1, c) for n, c in pairs]


def state_members(design: Design) -> list[tuple[str, str, int, str]]:
    """(C type, member name, count, comment) of the state struct, in order.

    Type "real" is ``NAME_real`` (double or float), "int32" is ``int32_t``.
    """
    n = design.n_states
    if design.form == "paper":
        m = [("real", "x", n, "stabilised inverse state")] + _scalars(
            ("v_hat", "voltage observer: estimate of V_o [V]"),
            ("v_p", "voltage observer: switching state p [V/s]"))
        if design.base_input == "position":
            m += _scalars(("s_hat", "base observer: estimate of S [m]"),
                          ("s_p", "base observer: switching state [m/s]"),
                          ("r_hat", "base-rate observer: estimate of S' [m/s]"),
                          ("r_p", "base-rate observer: switching state [m/s^2]"))
        m += _scalars(("v_c", "complementary-filter voltage V_c [V]"))
    else:
        coords = "modal coordinates" if design.form == "modal" else "filter coordinates"
        m = [("real", "x", n, f"estimator filter state ({coords})")]
    if split_prediction(design):
        m += _scalars(("z", "force random-walk integrator during a prediction"),
                      ("in_prediction", "1 while the state is split as x_r + PV z"))
    if design.kind == "estimator":
        m += _scalars(("last", "last force estimate [N]"),
                      ("held", "1 when the last estimate was held (a NaN input)"))
        if design.predictor:
            m += _scalars(("predicted", "1 when the last step was a prediction only (NaN "
                           "voltage)"))
        return m
    m += _scalars(("a_hold", "last valid stage position [m]"),
                  ("f_hat", "last force estimate [N] (held over a missing sample)"),
                  ("base_ref", "stage position at reset; S = -(a - base_ref) [m]"),
                  ("surface", "surface position z_s0 along the advance [m]"),
                  ("z_int", "outer force integral z_I [m]"), ("u", "last stage command [V]"))
    if design.controller == "mrcpe":
        m += _scalars(("pos_hat", "position observer: estimate of a [m]"),
                      ("pos_p", "position observer: switching state [m/s]"),
                      ("vel_hat", "velocity observer: estimate of a' [m/s]"),
                      ("vel_p", "velocity observer: switching state [m/s^2]"))
    else:
        m += _scalars(("integ", "PI integrator state [V]"))
    return m + _scalars(
        ("a_d", "last desired advance a_d [m]"),
        ("velocity", "last velocity estimate a' [m/s] (MRC-PE)"),
        ("acceleration", "last acceleration estimate a'' [m/s^2] (MRC-PE)"),
        ("v_missing", "1 when the last voltage sample was missing"),
        ("a_missing", "1 when the last position sample was missing"),
        ("frozen", "1 when the outer integral was frozen (anti-windup)"),
        ("clipped", "1 when the command was clipped to the amplifier range"),
        ("safe_hold", "1 when the command was held (safe state: a missing position or a "
         "non-finite demand, docs/theory.md section 14.3)"))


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
    big = [c.name for c in design.constants if np.any(np.abs(c.value) > np.finfo(np.float32).max)]
    if single and big:
        raise ExportError(f"constants {big} exceed the float32 range: export in double "
                          "precision")
    P, U, real = f"{name}_", name.upper() + "_", f"{name}_real"
    members = state_members(design)
    code, (init_p, reset_p, proto) = step_code(design, P, real, single, members)
    # declare exactly the constants the code uses (an unused static const is a warning)
    used = [c for c in design.constants if re.search(rf"\b{re.escape(P + c.name)}\b", code)]
    title, ctrl = _title(design, precision), design.kind == "controller"
    rows = [f"    {real if typ == 'real' else 'int32_t'} {m}"
            f"{f'[{U}N_STATES]' if m == 'x' else '' if count == 1 else f'[{count}]'};"
            f" /* {comment} */" for typ, m, count, comment in members]
    ins, outs = step_columns(design.kind, design.base_input)
    header = render(
        "header.h", ABOUT=_about(f"{name}.h: {title}.", f"Generated by piezocantilever {version} "
                                 "(docs/theory.md section 14); export again rather than edit. "
                                 f"{provenance}"),
        USAGE=render("usage_controller.h" if ctrl else "usage_estimator.h", name=name),
        DT_TEXT=f"{design.dt:.6g}", U=U, NAME=name, real=real,
        DOC_INPUTS="\n".join(f" *     {c:<30s} {m}" for c, m in ins),
        DOC_OUTPUTS="\n".join(f" *     {c:<30s} {m}" for c, m in outs),
        WHAT="loop" if ctrl else "estimator", PRECISION=precision,
        CTYPE="float" if single else "double", N_STATES=max(design.n_states, 1),
        DT_LITERAL=literal(design.dt, single), MEMBERS="\n".join(rows), INIT_PROTO=init_p,
        RESET_PROTO=reset_p, STEP_PROTO=proto,
        RESET_DOC=" from rest at the measured stage position [m]" if ctrl
        else " from the zero state", STEP_DOC=" and writes the stage command [V]" if ctrl else "")
    about = _about(f"{name}.c: {title}.", f"Generated by piezocantilever {version} "
                   f"(docs/theory.md section 14). {_realisation_doc(design)} Missing samples: "
                   f"{design.info['hold_assumptions'].get('missing_samples', '')}. Every "
                   "constant below is commented with its meaning and SI unit.")
    source = render("source.c", ABOUT=about, NAME=name,
                    TABLES="\n".join(table(c, P, real, single) for c in used), CODE=code)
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


def _about(title: str, text: str) -> str:
    """The opening block comment: ``title`` and ``text`` as its wrapped lines
    (each starting with " * ", but the first, which follows the "/*")."""
    lines = [" * " + ln for ln in textwrap.wrap(title, 86)] + [" *"] + \
        [" * " + ln for ln in textwrap.wrap(text, 86)]
    return "\n".join(lines)[3:]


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
