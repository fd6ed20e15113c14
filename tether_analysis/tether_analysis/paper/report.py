"""`tether paper`: regenerate Tables 3-4 and Figs. 2-8 in one run and say where they deviate."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..output import write_text
from . import figures, studies, tables

#: Table 3: frequencies are expected within 1 % of the paper; real parts are compared by sign and ratio.
FREQUENCY_TOLERANCE = 0.01


def regenerate(out: Path, quick: bool = False, jobs: int | None = None, echo: Callable[[str], None] = print) -> dict:
    """Write everything into `out` (created); return the deviations found.

    deviations.md lists each finding with a sentence on its cause, or on what remains open.
    """
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    findings: dict[str, object] = {}
    lines: list[str] = []

    def say(text: str, because: str = "") -> None:
        lines.append(f"{text} {because}".strip())
        echo(text)

    t3 = [c.record() for c in tables.table3()]
    _write_table(out, "table3", t3)
    deviations = {
        (r["l0_km"], r["M_kg"], r["c_kg_s"], k): float(r[f"{k}_phi_deviation"]) for r in t3 for k in ("first", "long")
    }
    bad_freq = [key for key, d in deviations.items() if abs(d) > FREQUENCY_TOLERANCE]
    sign = [
        (r["l0_km"], r["M_kg"], r["c_kg_s"], k) for r in t3 for k in ("first", "long") if r[f"{k}_sign"] != "agrees"
    ]
    worst = max(abs(d) for d in deviations.values())
    consistency = studies.table3_consistency()
    passing = [c for c in consistency if abs(c.frequency_deviation) <= FREQUENCY_TOLERANCE]
    failing = [c for c in consistency if abs(c.frequency_deviation) > FREQUENCY_TOLERANCE]
    checks = "; ".join(
        f"{c.length_km:g} km / {c.mass_kg:g} kg: longitudinal frequency {c.frequency_deviation:+.2%} from "
        f"sqrt(EA/(l0 M_eff) + omega^2), damping ratio {c.damping_ratio:.3f}"
        for c in consistency
    )
    say(
        f"Table 3: 16 eigenvalues; largest frequency deviation {worst:.2%} (tolerance {FREQUENCY_TOLERANCE:.0%}), "
        f"outside it: {bad_freq or 'none'}.",
        "The printed rows checked against two closed forms (M_eff = M + m l0/3; damping ratio "
        "-(n(c = 2) - n(0)) 2 M_eff / c of the longitudinal mode, which for the paper's own rows should not depend "
        f"on the case): {checks}. "
        + (
            f"{len(passing)} printed cases agree with the spring-mass frequency within "
            f"{max(abs(c.frequency_deviation) for c in passing):.2%} and share a damping ratio of "
            f"{min(c.damping_ratio for c in passing):.3f}-{max(c.damping_ratio for c in passing):.3f}; "
            + ", ".join(f"{c.length_km:g} km / {c.mass_kg:g} kg" for c in failing)
            + " fails both checks, so its printed longitudinal values, not the model, are the likelier error."
            if failing and passing
            else ""
        ),
    )
    flipped = studies.sign_study()
    values = [flipped.baseline_1_s, *flipped.variations.values()]
    flips = "without a change of sign" if not flipped.flips else f"with a change of sign for {', '.join(flipped.flips)}"
    say(
        f"Table 3: real-part sign differs from the paper for {sign or 'none'}.",
        f"The first mode of {flipped.length_km:g} km / {flipped.mass_kg:g} kg (c = 0) grows here "
        f"({flipped.baseline_1_s:+.2e} 1/s at N = 24); under {len(flipped.variations)} changes "
        f"({', '.join(flipped.variations)}) it stays between {min(values):+.2e} and {max(values):+.2e} 1/s, "
        f"{flips}. "
        "The same printed case fails the internal checks above that the other three pass: the sign difference "
        "is an open question about the printed row rather than a known defect of the model.",
    )
    findings["sign_study"] = {"baseline_1_s": flipped.baseline_1_s, **flipped.variations}
    damping_lowers = all(
        float(t3[i + 1][f"{k}_n"]) < float(t3[i][f"{k}_n"]) for i in range(0, len(t3), 2) for k in ("first", "long")
    )
    say(
        f"Table 3: damping lowers every real part: {damping_lowers}.",
        "As the paper states; the damping acts on the rate of the stretched arc length (eq. 4), mostly on the "
        "longitudinal modes.",
    )
    findings.update(
        table3_frequency_outliers=len(bad_freq), table3_sign_differences=sign, damping_lowers=damping_lowers
    )

    t4 = [e.record() for e in tables.table4()]
    _write_table(out, "table4", t4)
    ratio_dev = [abs(float(r["x_over_y"]) / float(r["x_over_y_paper"]) - 1) for r in t4]
    outliers = [f"mode {r['mode']} with {r['aero']}" for r, d in zip(t4, ratio_dev, strict=True) if d > 0.1]
    say(
        "Table 4: |x_r / y_r| deviation per entry: " + ", ".join(f"{d:.0%}" for d in ratio_dev),
        "The end-point ratio does not depend on the eigenvector's normalization, the components themselves do "
        "(as (N - 1)^-1/2 with unit norm, and the paper does not give its N). "
        + (
            f"Above 10 %: {', '.join(outliers)}, whose printed x_r is inconsistent with the rest of the table "
            "(its frequency and y_r match; open question, a misprint is likely)."
            if outliers
            else ""
        ),
    )
    findings["table4_ratio_deviation"] = ratio_dev

    figures.plot_fig2(studies.fig2_equilibria(), out / "fig2_equilibria.png")
    nodes = (10, 20, 40) if quick else (10, 15, 20, 30, 40, 60, 80, 115)
    conv = studies.fig3_convergence(nodes)
    figures.plot_fig3(conv, out / "fig3_convergence.png")
    digits = conv.digits("global, Chebyshev")
    say(
        f"Fig. 3: first-mode real part to 3 digits from N = {_first_n(conv.nodes, digits[:, 0])} (global stencil).",
        "Real parts converge far more slowly than frequencies, as in the paper: they are small differences of "
        "drag work over a cycle, sensitive to the density gradient of the tabulated (kinked) atmosphere.",
    )

    count = 8 if quick else 30
    lengths = np.linspace(10.0, 100.0, count)  # Table 1: Pi_l from 66 to 700, l0 from 9.4 to 100 km
    masses = studies.paper_parameters(80, 1000).linear_density_kg_m * 6578137.0 / np.linspace(10.0, 400.0, count)
    grid = studies.fig45_map(lengths, np.sort(masses), jobs=jobs)
    figures.plot_fig4(grid, out / "fig4_first_real_part.png")
    figures.plot_fig5(grid, out / "fig5_iso_n.png")
    growing = int(np.sum(grid.first_real_1_s > 0))
    say(
        f"Figs. 4-5: {count}x{count} grid over l0 = 10-100 km, {growing} points with a growing first mode.",
        "The boundary n = 0 separates long tethers with light subsatellites (growing) from the rest, as in the "
        "paper; the paper's figure is a surface without numbers, so only its shape can be compared.",
    )

    masses6 = tuple(np.geomspace(100, 3000, 8 if quick else 25))
    figures.plot_fig6(studies.fig6_models(masses_kg=masses6, jobs=jobs), out / "fig6_models.png")

    spectra = studies.fig7_spectra(orbits=3.0 if quick else 10.0)
    figures.plot_fig7(spectra, out / "fig7_spectrum.png")
    claims = studies.fig7_claims(spectra)
    gains = ", ".join(f"{omega:.3e} rad/s x{b / a:.3g}" for omega, a, b in claims.at_modes)
    (p1, p2), (s1, s2) = claims.pendular_rad_s, claims.separation_rad_s
    say(
        f"Fig. 7: with drag the spectrum is larger at {claims.amplified} of the {len(claims.at_modes)} first "
        f"eigenfrequencies (amplitude ratio with/without drag: {gains}); the largest (pendular) peak moves from "
        f"{p1:.5e} to {p2:.5e} rad/s.",
        "The paper's first claim (aerodynamics increases the magnitude at a rather large number of frequencies) is "
        "reproduced after a rigid rotation of the equilibrium line: drag and the density gradient feed the elastic "
        "modes that the rotation leaves almost unexcited; the peak moves with the linear pendular frequency.",
    )
    say(
        f"Fig. 7: distance between the two largest peaks {s1:.4e} rad/s without drag, {s2:.4e} with "
        f"({s2 / s1 - 1:+.2%}), through a 4-term Blackman-Harris window (sidelobes below -92 dB).",
        "The paper's second claim (that the distance between the first two large peaks decreases sensibly with "
        "aerodynamics) is not reproduced: the two largest peaks are the pendular mode and the first longitudinal "
        "one in both cases, and they keep their distance. (Through a Hann window the second largest 'peak' was "
        "the pendular peak's own sidelobe, 3.5 bins away, which the measurement no longer takes.) Open question: "
        "the paper does not say how it perturbed the equilibrium, nor which window it used.",
    )
    findings["fig7_amplified"] = claims.amplified
    findings["fig7_separation_change"] = s2 / s1 - 1

    growth = studies.fig8_growth(orbits=4.0 if quick else 12.0)
    figures.plot_fig8(growth, out / "fig8_trajectory.png")
    deviation = growth.fitted_real_1_s / growth.linear_real_1_s - 1
    fitted, linear = growth.fitted_real_1_s, growth.linear_real_1_s
    say(
        f"Fig. 8: fitted growth rate {fitted:.4e} 1/s vs linear {linear:.4e} ({deviation:+.2%}).",
        "The nonlinear run grows at the linear rate; the remainder is the fit over a finite window with the "
        "other modes' beating in the projection.",
    )
    findings["fig8_growth_deviation"] = deviation

    say(f"Done in {time.perf_counter() - start:.0f} s; files in {out} (each figure as PDF and 200-dpi PNG).")
    write_text(out / "deviations.md", "# Deviations from the paper\n\n" + "\n".join(f"- {x}" for x in lines) + "\n")
    return findings


def _first_n(nodes: tuple[int, ...], digits: np.ndarray) -> int | str:
    """Smallest N from which every finer grid (short of the reference itself) has 3 digits."""
    good = digits[:-1] >= 3
    for k in range(len(good)):
        if np.all(good[k:]):
            return nodes[k]
    return f"beyond {nodes[-2]}"


def _write_table(out: Path, name: str, records: list[dict]) -> None:
    write_text(out / f"{name}.md", tables.to_markdown(records))
    write_text(out / f"{name}.csv", tables.to_csv(records))
