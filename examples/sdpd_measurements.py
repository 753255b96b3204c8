"""SDPD in the energy formulation: the three measurements of docs/sdpd.md, with plots.

    python examples/sdpd_measurements.py [--out out/sdpd_measurements] [--quick]

1. Sound speed: an SPH (sigma = 0) standing wave in a Tait liquid, fitted with a damped
   cosine, against sqrt((dP/drho)_S) of the equation of state.
2. Shear viscosity: a periodic (reverse) Poiseuille flow (Backer et al. 2005) driven by a
   body force, the profile fitted with two parabolas, against the input eta.
3. Equilibrium and size consistency: the same liquid with particles of K = 100 and 337.5
   molecules; mean kinetic and internal temperatures (block averages) and pressure.

Reduced units throughout (k_B = 1; length, mass, energy and time in the units of the
inputs, temperatures are energies). Writes ``measurements.json`` and ``sdpd_measurements.png``
(every axis with its unit, the quantities defined in the caption) in ``--out`` and prints a
table.
About 2-4 minutes on 2 cores (``--quick``: shorter runs, larger error bars).
"""

import argparse
import json
import pathlib

import numpy as np

from dissipy.io import figures as fg
from dissipy.sdpd.measurements import equilibrium, sound, viscosity
from dissipy.units import UnitSystem

#: acceleration of the body force of dissipy.sdpd.measurements.viscosity [length/time^2]
G = 0.028


def measurements_figure(s, wave, v, poiseuille, eq):
    """The figure ``sdpd_measurements.png`` from what :func:`sound`, :func:`viscosity` and
    :func:`equilibrium` return (``wave = (t, A)``, ``poiseuille = (z, profile, fit)``,
    ``eq``: a list of ``(figures, rows)``), in reduced units, every axis with its unit."""
    units = UnitSystem("reduced")
    time, length = units.label("time"), units.label("length")
    velocity, temperature = units.label("velocity"), units.label("temperature")
    t, a = wave
    z, prof, fit = poiseuille
    fig, ax = fg.figure(3, ncols=3, width=4.6, height=3.8)
    ax[0].plot(t, a, lw=1)
    ax[0].set_xlabel(fg.axis_label("time t", time))
    ax[0].set_ylabel(fg.axis_label("wave amplitude A(t)", units.label("momentum")))
    ax[0].set_title(f"standing wave: c/c_EOS = {s['ratio']:.4f}", fontsize=10)
    ax[1].plot(z, prof, "o", ms=3, label="SDPD (mean of the block profiles)")
    zz = np.linspace(0, z.max() + z[0], 200)
    half = (z.max() + z[0]) / 2
    shape = np.where(zz < half, zz * (half - zz), -(zz - half) * (2 * half - zz))
    ax[1].plot(zz, G / (2 * v["eta_input"]) * shape + fit.slip,
               label=f"exact at the input eta = {v['eta_input']:g}")
    ax[1].set_xlabel(fg.axis_label("height z", length))
    ax[1].set_ylabel(fg.axis_label("flow velocity v_x", velocity))
    ax[1].set_title(f"periodic Poiseuille: eta/eta_in = {v['ratio']:.3f}", fontsize=10)
    ax[1].legend(fontsize=7)
    series = []
    for e, rows in eq:
        ax[2].plot(rows[:, 0], rows[:, 1], lw=0.8, label=f"T_kin, K = {e['K']:g}")
        ax[2].plot(rows[:, 0], rows[:, 2], lw=0.8, label=f"T_int, K = {e['K']:g}")
        series += [rows[:, 1], rows[:, 2]]
    n_out = fg.set_robust_ylim(ax[2], *series) if series else 0
    ax[2].set_xlabel(fg.axis_label("time t", time))
    ax[2].set_ylabel(fg.axis_label("temperature", temperature))
    ax[2].set_title("equilibrium at two particle sizes", fontsize=10)
    ax[2].legend(fontsize=7)
    fg.add_caption(fig, [
        f"Reduced units, k_B = 1 (length {length}, mass {units.label('mass')}, energy "
        f"{units.label('energy')}, time {time}; temperatures are energies). Left: A(t) = "
        "sum_i m_i v_x,i sin(k x_i), k = 2 pi/L_x, the amplitude of an SPH (sigma = 0) "
        "standing wave in a Tait liquid; its damped-cosine fit gives the sound speed c, "
        "against c_EOS = sqrt((dP/drho)_S) of the equation of state. Middle: v_x(z), the mean "
        f"flow velocity along x in bins of z of a periodic Poiseuille flow driven by a body "
        f"force of acceleration g = {G:g} {units.label('length/time^2')} reversed at z = L_z/2;"
        " the line is the exact profile of the input viscosity (with the fitted slip), "
        "eta/eta_in the fitted over the input shear viscosity. Right: T_kin, kinetic "
        "temperature, and T_int, internal temperature (harmonic mean of the particles' T_i), "
        "of particles of K molecules after thermalisation at T = 1.",
        fg.clipped_note({"temperature": n_out})])
    return fig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/sdpd_measurements")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    s, (t, a) = sound(args.quick)
    v, (z, prof, fit) = viscosity(args.quick)
    eq = [equilibrium(K, args.quick) for K in (100.0, 337.5)]
    result = {"sound": s, "viscosity": v, "equilibrium": [e for e, _ in eq]}
    (out / "measurements.json").write_text(json.dumps(result, indent=2))
    print(f"sound speed  {s['c_measured']:.4f} +- {s['c_err']:.1e}  EOS {s['c_eos']:.4f}  "
          f"ratio {s['ratio']:.4f}")
    print(f"viscosity    {v['eta_measured']:.4f} +- {v['eta_err']:.4f}  input "
          f"{v['eta_input']}  ratio {v['ratio']:.4f}")
    for e, _ in eq:
        print(f"K = {e['K']:6.1f} (N = {e['N']}):  T_kin {e['T_kin']:.4f} +- {e['T_kin_err']:.4f}"
              f"  T_int {e['T_int']:.5f} +- {e['T_int_err']:.5f}  P {e['pressure']:.3f} +- "
              f"{e['pressure_err']:.3f}  E drift {e['E_drift_final']:.1e}")
    try:
        fig = measurements_figure(s, (t, a), v, (z, prof, fit), eq)
    except ImportError:  # no matplotlib: the table and the JSON only
        return result
    fg.save(fig, out / "sdpd_measurements.png", dpi=120)
    return result


if __name__ == "__main__":
    main()
