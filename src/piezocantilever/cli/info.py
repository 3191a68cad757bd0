"""``piezocantilever info``: a human-readable summary of a cantilever."""

from __future__ import annotations

import numpy as np

from .common import add_output_arguments, command, config_dict, emit_json, load_description

SENSITIVITY_MODES = (1, 2, 3, 4)  # the classical DPM-n whose static V/N info lists
ZERO_MODES = 16  # DPM used to locate the zeros: converged for the first few


def register(sub) -> None:
    p = command(sub, "info", run, help="summary: stiffness, f1..f4, V/N, the zeros of the "
                                       "force-to-voltage map")
    add_output_arguments(p, out=None)


def summary(sensor, *, temperature: float = 300.0) -> dict:
    """The numbers ``info`` shows, in SI units (the Johnson noise at ``temperature`` [K])."""
    from ..beam import mode_set
    from ..beam.fluid import fluid_modes
    from ..models import dpm, exact_frequency_response, lpm
    from ..readout.noise import bridge_johnson_density
    from ..readout.thermal import self_heating
    ms, fm = mode_set(sensor, 4), fluid_modes(sensor, 4)
    exact = float(exact_frequency_response(sensor, [0.0])[0].real)
    z = dpm(sensor, ZERO_MODES, form="static-correction").zeros()
    w1 = float(ms.omega[0])
    low = z[np.abs(z) < 60 * w1]
    zeros_model = f"DPM-{ZERO_MODES} static-correction, zeros below 60 omega_1"
    if not sensor.fluid.is_vacuum:
        # the fitted fluid states (theory 16.4) add pole-zero pairs on the negative real axis
        low = low[~((np.abs(low.imag) <= 1e-9 * np.abs(low)) & (low.real < 0))]
        zeros_model += (f", in {sensor.fluid.name}; the negative real zeros of its fluid "
                        "states left out")
    return {
        "stiffness_n_per_m": sensor.stiffness,
        "frequencies_hz": ms.frequencies_hz,
        "tip_mass_ratio": sensor.tip_mass_ratio,
        "sensitivity_v_per_n": {"exact": exact, "lpm": lpm(sensor).sensitivity(),
                                **{f"dpm_{n}": dpm(sensor, n, form="classical").sensitivity()
                                   for n in SENSITIVITY_MODES}},
        "sensitivity_model": "exact PDE, LPM, and DPM-1 to DPM-4 in the classical form "
                             "(the static-correction form equals the exact value for every n)",
        "zeros_rad_per_s": [[float(v.real), float(v.imag)] for v in low],
        "zeros_over_omega1": [[float(v.real / w1), float(v.imag / w1)] for v in low],
        "minimum_phase": bool(np.all(low.real <= 0)),
        "zeros_model": zeros_model,
        "johnson_noise_v_per_rthz": bridge_johnson_density(sensor, temperature=temperature),
        "temperature_k": temperature,
        # the resonances in the fluid (theory 16.3) and the self-heating (theory 16.6)
        "fluid_frequencies_hz": fm.fluid_frequency_hz, "quality_factors": fm.quality_factor,
        **self_heating(sensor).to_dict(),
    }


def run(args) -> int:
    description = load_description(args)
    sensor = description.sensor  # in the --fluid flags' medium
    info = {**summary(sensor, temperature=description.noise.temperature),
            "resistance_ohm": sensor.piezoresistor.resistance, "medium": sensor.fluid.name,
            "defaulted": list(description.defaulted)}
    if args.json:
        emit_json(info, config=config_dict(args))
        return 0
    c, pr, br = sensor.cantilever, sensor.piezoresistor, sensor.bridge
    if args.preset:
        from ..presets import NOTE
        print(f"preset {NOTE}")
    print(f"beam        L = {c.length * 1e6:.4g} um, b = {c.width * 1e6:.4g} um, "
          f"h = {c.thickness * 1e6:.4g} um, tip mass = {c.tip_mass:.3g} kg "
          f"(mu = {info['tip_mass_ratio']:.3g})")
    print(f"resistor    [{pr.start * 1e6:.4g}, {pr.end * 1e6:.4g}] um, offset "
          f"{sensor.offset * 1e6:.4g} um, {pr.stress_state}, R = {pr.resistance:.4g} ohm")
    print(f"bridge      V_b = {br.bias:.4g} V, {br.active_arms} active arm(s), gain {br.gain:.4g}")
    print(f"stiffness   k = 3EI/L^3 = {info['stiffness_n_per_m']:.4g} N/m")
    print("modes       " + ", ".join(f"f{i + 1} = {f / 1e3:.4g} kHz"
                                     for i, f in enumerate(info["frequencies_hz"])))
    v = info["sensitivity_v_per_n"]
    print(f"V/N         exact {v['exact']:.5g}; LPM {v['lpm']:.5g} "
          f"({v['lpm'] / v['exact'] - 1:+.1%}); classical " + ", ".join(
              f"DPM-{n} {v[f'dpm_{n}'] / v['exact'] - 1:+.2%}" for n in SENSITIVITY_MODES))
    print(f"zeros       of force -> voltage ({info['zeros_model']}), in omega_1:")
    for re, im in info["zeros_over_omega1"]:
        tag = "  right half plane" if re > 0 else ""
        print(f"            {re:+10.4f} {im:+10.4f}j{tag}")
    print("            minimum phase: " + ("yes" if info["minimum_phase"] else
                                           "no (the exact causal inverse is unstable)"))
    print(f"noise       bridge Johnson noise {info['johnson_noise_v_per_rthz'] * 1e9:.3g} "
          f"nV/sqrt(Hz) at {info['temperature_k']:g} K")
    if not sensor.fluid.is_vacuum:
        print(f"in {sensor.fluid.name:<8} " + ", ".join(
            f"f{i + 1} = {f / 1e3:.4g} kHz (Q {q:.3g})" for i, (f, q) in enumerate(
                zip(info["fluid_frequencies_hz"], info["quality_factors"]))))
    print(f"heating     {info['heating_power_w'] * 1e3:.3g} mW on the beam: max rise "
          f"{info['max_temperature_rise_k']:.3g} K, resistor mean "
          f"{info['mean_resistor_temperature_rise_k']:.3g} K, tip "
          f"{info['tip_temperature_rise_k']:.3g} K; bridge offset "
          f"{info['thermal_offset_v'] * 1e3:.3g} mV")
    print(description.defaults_line())
    return 0
