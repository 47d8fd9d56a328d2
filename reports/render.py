#!/usr/bin/python3
"""Renders the odestudy teaching pages from the data files that `odestudy report` wrote.

    /usr/bin/python3 reports/render.py DIR      (DIR holds data/; pages and figures/ go there)

Every number on a page is read from DIR/data; nothing is measured here. The form of the pages
(sections in the lecture's order with the notes' claim, numbers beside theory, one figure with
the commands that made its data, a take-away; the full tables in an appendix) is
reports/pagekit.py; this file says what each page shows. Without matplotlib the pages and
tables are still written, with a note saying what to install.
"""
import math
import multiprocessing
import os
import sys
from types import SimpleNamespace

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from pagekit import (HAVE_MPL, GENERATED, Data, Derived, Page, atomic_write, finish,  # noqa: E402
                     fmt, legend_outside, method_style, table)
from page_collisions import collisions_page  # noqa: E402
from page_softbody import softbody_page  # noqa: E402

if HAVE_MPL:
    import matplotlib.pyplot as plt
    import numpy as np

LECTURE = ["explicit-euler", "midpoint", "rk4", "verlet", "implicit-euler"]


def quantity_rows(ref):
    """A lookup (integrator, quantity) -> the row of a stability study's data, or None."""
    return lambda m, q: ref["rows"].find(integrator=m, quantity=q) if ref else None


def clean(v):
    """A value for a log axis: None and non-positive values become NaN (a gap)."""
    return v if isinstance(v, (int, float)) and v > 0 and math.isfinite(v) else float("nan")


# ================================================================ convergence


def convergence_page(data):
    page = Page(data, "convergence.md", "Convergence orders",
                "The lecture gives every method an order p: halving the step h divides the error "
                "at a fixed time by 2^p. Each method below ran at N = 16, 32, ... steps over "
                "[0, T] and its error was measured against the exact solution or a checked "
                "CVODE reference; the observed order is the least-squares slope of log(error) "
                "against log(h) over the asymptotic range, past the coarse steps where the error "
                "is not yet small and above the reference's accuracy floor (the appendix states "
                "the range and says which points were used).")
    rot = data.json("convergence_rotating-field.json")
    local = data.json("convergence_local.json")
    spring = data.json("convergence_damped-spring.json")

    def row(ref, integrator):
        return ref["rows"].find(integrator=integrator) if ref else None

    def ok_points(r):
        return [p for p in r["points"] if p["status"] == "ok" and p.get("error_max")]

    # 1. Local against global error.
    s = page.section(
        "Errors accumulate: the local and the global error",
        claim="Taylor-Expansion liefert x(t + Δt) = x(t) + Δt ẋ(t) + O(Δt²) ... "
              "Weiterer Nachteil: Fehler akkumulieren sich schnell (bei Euler).")
    methods = ["explicit-euler", "midpoint", "rk4"]
    if local and rot:
        parts = []
        for m in methods:
            lo, gl = row(local, m), row(rot, m)
            if lo is None or gl is None or lo.get("observed_order_max") is None:
                continue
            parts.append(f"{m}: local {page.num(lo['observed_order_max'], '.2f')} (theory "
                         f"{page.num(lo['expected_order'], 'd')}), global "
                         f"{page.num(gl['observed_order_max'], '.2f')} (theory "
                         f"{page.num(gl['expected_order'], 'd')})")
        s.text("One step of a method of order p from the exact initial state errs by "
               "O(h^(p+1)), its local error; the N = T/h steps to a fixed time T add up N such "
               "errors, each carried forward by the flow, so the global error is O(h^p). "
               "Measured on the rotating field over one revolution (exact reference), the slopes "
               "are " + "; ".join(parts) + ".")

        def draw():
            fig, ax = plt.subplots(figsize=(6.4, 4.2))
            for m in methods:
                for ref, ls, what in ((local, "--", "local (one step)"),
                                      (rot, "-", "global (at t <= T)")):
                    r = row(ref, m)
                    if r is None:
                        continue
                    pts = ok_points(r.value)
                    ax.loglog([p["dt"] for p in pts], [p["error_max"] for p in pts], ls=ls, ms=4,
                              mfc="none" if ls == "--" else None, label=f"{m}, {what}",
                              **method_style(m))
            return finish(ax, "step h [s]", "error, mixed norm [-]",
                          "rotating field: one step against the whole run")

        s.figure("convergence_local_global", draw,
                 ["convergence_local.json", "convergence_rotating-field.json"])
    s.takeaway("A local error of O(h^(p+1)) per step becomes a global error of O(h^p): Euler "
               "loses one order to the accumulation, and so does every method.")

    # 2. The lecture's methods on the single spring.
    s = page.section(
        "The orders of the lecture's methods on the single spring",
        claim="Runge-Kutta 4-ter Ordnung ... Benötigt 4 Funktionsauswertungen (Kräfte berechnen) "
              "pro Zeitschritt. Konvergenzordnung: e(Δt) = O(Δt⁴).")
    if spring:
        ref = spring["references"].find(problem="damped-spring")
        parts = []
        for m in LECTURE:
            r = row(spring, m)
            if r is not None and r.get("observed_order_max") is not None:
                parts.append(f"{m} {page.num(r['observed_order_max'], '.2f')} (theory "
                             f"{page.num(r['expected_order'], 'd')})")
        rk4 = row(spring, "rk4")
        evals = ""
        if rk4 is not None:
            first = rk4["points"][0]
            evals = (f" RK4 costs {page.derived('e / n', '.3g', e=first['rhs_evals'], n=first['steps'])}"
                     f" force evaluations a step (counted by the problem, not declared).")
        s.text("The two masses with a spring and damper of the notes, spinning (nonlinear), "
               f"against CVODE BDF at rtol {page.num(ref['rtol'], '.0e')} (its accuracy floor "
               f"{page.num(ref['floor'], '.1e')}, from a second run at rtol/10). Observed "
               "orders of the maximum error over eight sample times: " + ", ".join(parts) + "."
               + evals + " The right panel is what the evaluations buy: for the same work, the "
               "higher order wins by orders of magnitude.")

        def draw():
            fig, axes = plt.subplots(1, 2, figsize=(10, 4.0), sharey=True)
            for m in LECTURE:
                r = row(spring, m)
                if r is None or r.value["status"] != "ok":
                    continue
                pts = ok_points(r.value)
                errs = [p["error_max"] for p in pts]
                axes[0].loglog([p["dt"] for p in pts], errs, ms=4, label=m, **method_style(m))
                axes[1].loglog([p["rhs_evals"] for p in pts], errs, ms=4, **method_style(m))
            for ax in axes:
                ax.axhline(ref.value["floor"], color="k", ls=":", lw=1)
                ax.grid(True, which="both", alpha=0.3)
            axes[0].text(0.02, 0.03, "reference floor", transform=axes[0].transAxes, fontsize=7)
            axes[0].set_xlabel("step h [s]")
            axes[1].set_xlabel("force evaluations over the run [-]")
            axes[0].set_ylabel("max error over samples, mixed norm [-]")
            axes[0].set_title("error against h")
            axes[1].set_title("error against work")
            axes[1].legend(*axes[0].get_legend_handles_labels(), loc="upper left",
                           bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)
            return fig

        s.figure("convergence_spring", draw, ["convergence_damped-spring.json"])
        tolerance = None
        agree = {}
        for name in ("exponential-decay", "rotating-field", "damped-spring", "cloth"):
            d = data.json(f"convergence_{name}.json")
            if d:
                tolerance = tolerance or d["tolerance"]
                audited = [r for r in d["rows"].value if r["axis"] == "dt" and r["status"] == "ok"]
                agree[name] = (sum(r["verdict"] == "agrees" for r in audited), len(audited))
        s.text("Over all four problems, the fixed-step methods that agree with their order within "
               f"{page.num(tolerance, 'g')}: " + ", ".join(f"{p} {a} of {n}" for p, (a, n) in agree.items())
               + " (the appendix lists every pair and says why any other does not).")
    s.takeaway("The orders are as the lecture says: 1, 2, 4, and 2 for Verlet; RK4's four "
               "evaluations a step are its price, and it pays for itself.")

    # 3. Verlet's start-up.
    s = page.section(
        "Verlet needs the notes' start",
        claim="Initialisierung: x(Δt) = x(0) + Δt v(0) + ½ Δt² (1/m) f(x(0), v(0)). "
              "Bemerkung: Geschwindigkeit taucht nicht mehr (explizit) auf.")
    naive = data.json("convergence_verlet-start.json")
    taylor = row(spring, "verlet") if spring else None
    if naive and taylor is not None:
        n = naive["rows"].find(integrator="verlet")
        s.text("Verlet's recurrence x_{k+1} = 2 x_k - x_{k-1} + h² a_k needs x_1. With the notes' "
               "Taylor start x_1 = x_0 + h v_0 + h²/2 a_0 the observed order on the spring is "
               f"{page.num(taylor['observed_order_max'], '.2f')} (theory "
               f"{page.num(taylor['expected_order'], 'd')}); with the naive start x_1 = x_0 + "
               f"h v_0 (`--opt start=euler`) it is {page.num(n['observed_order_max'], '.2f')} "
               f"(theory {page.num(n['expected_order'], 'd')}). The naive x_1 misses h²/2 a_0: "
               "the recurrence reads that as an initial velocity wrong by h a_0 / 2, an O(h) "
               "error that every later step carries along, so the whole run is first order.")

        def draw():
            fig, ax = plt.subplots(figsize=(6.4, 4.2))
            for r, label, ls in ((taylor.value, "Taylor start (the notes')", "-"),
                                 (n.value, "naive start x1 = x0 + h v0", "--")):
                pts = ok_points(r)
                ax.loglog([p["dt"] for p in pts], [p["error_max"] for p in pts], ls=ls, ms=4,
                          label=label, **method_style("verlet", mfc="none" if ls == "--" else None))
            return finish(ax, "step h [s]", "max error over samples, mixed norm [-]",
                          "Verlet on the spring: the start decides the order")

        s.figure("convergence_verlet_start", draw,
                 ["convergence_damped-spring.json", "convergence_verlet-start.json"])
    s.takeaway("A start-up error of O(h²) in one position is an O(h) error in the velocity: the "
               "h²/2 a0 term of the notes' initialization is what keeps Verlet second order.")

    # 4. The cloth.
    cloth = data.json("convergence_cloth.json")
    s = page.section("The cloth: the orders hold on a stiff system, once h is small enough",
                     claim="Nur stabil für sehr kleine Schrittweiten.")
    cloth_methods = ["explicit-euler", "midpoint", "rk4", "verlet", "implicit-euler-cg"]
    if cloth:
        ref = cloth["references"].find(problem="cloth")
        rk4 = row(cloth, "rk4")
        s.text(f"The audit's small cloth ({page.num(ref['parameters']['n'], 'd')} x "
               f"{page.num(ref['parameters']['n'], 'd')} particles, default springs and dampers, "
               f"T = {page.num(ref['t_end'], 'g')} s), against CVODE (floor "
               f"{page.num(ref['floor'], '.1e')}). At the coarsest steps the explicit methods are "
               "unstable (their errors are pre-asymptotic, left out of the fits; the range is "
               f"{page.quote(cloth['asymptotic_range'])}). RK4's slope "
               f"{page.num(rk4['observed_order_max'], '.2f')} is not a higher order: its verdict "
               f"is \"{rk4.value['verdict']}\": {page.quote(rk4['reason'])}. Its error falls from "
               "the unstable steps to the reference floor within a few halvings, too few for "
               "the asymptotic slope to show.")
        bw, cg = row(cloth, "baraff-witkin"), row(cloth, "implicit-euler-cg")
        rbw, rcg = row(rot, "baraff-witkin") if rot else None, row(rot, "implicit-euler-cg") if rot else None
        if None not in (bw, cg, rbw, rcg):
            diff = ("max(abs(p['error_max'] - q['error_max']) / q['error_max'] "
                    "for p, q in zip(a, b) if p['status'] == 'ok' and q['status'] == 'ok')")
            s.text("Baraff-Witkin solves (M - h D - h² K) dv = h (f + h K v); implicit-euler-cg, "
                   "the notes' scheme, the same without h D. Where the force does not depend on "
                   "the velocity (D = 0, the rotating field) the two systems are the same and so "
                   "are the runs: the largest relative difference of their errors there is "
                   f"{page.derived(diff, '.3g', a=rbw['points'], b=rcg['points'])}. On the cloth "
                   f"with its dampers it is {page.derived(diff, '.3g', a=bw['points'], b=cg['points'])}"
                   ": the h D dv term is one order of h smaller than the others, so both are first "
                   "order with almost the same error.")

        def draw():
            fig, ax = plt.subplots(figsize=(6.4, 4.4))
            for m in cloth_methods:
                r = row(cloth, m)
                if r is None or r.value["status"] != "ok":
                    continue
                pts = [p for p in r.value["points"] if p["status"] == "ok"]
                ax.loglog([p["dt"] for p in pts], [clean(p["error_max"]) for p in pts], ms=4,
                          label=f"{m} (p = {fmt(r.value['observed_order_max'], '.2f')})",
                          **method_style(m))
            ax.axhline(ref.value["floor"], color="k", ls=":", lw=1)
            ax.axhline(1e-2, color="0.5", ls="--", lw=0.8)
            ax.text(0.02, 0.95, "above 0.01: pre-asymptotic, not fitted", transform=ax.transAxes,
                    fontsize=7, va="top")
            ax.text(0.02, 0.03, "reference floor", transform=ax.transAxes, fontsize=7)
            if rk4 is not None:
                used = [p for p in rk4.value["points"] if p["used"]]
                if used:
                    ax.annotate("RK4: local slopes fall toward 4,\nthe floor comes first "
                                "(pre-asymptotic)", xy=(used[0]["dt"], used[0]["error_max"]),
                                xytext=(0.3, 0.72), textcoords="axes fraction", fontsize=7,
                                color=method_style("rk4")["color"],
                                arrowprops={"arrowstyle": "->", "color": method_style("rk4")["color"]})
            return finish(ax, "step h [s]", "max error over samples, mixed norm [-]",
                          "small cloth, default dampers")

        s.figure("convergence_cloth", draw, ["convergence_cloth.json"])
    s.takeaway("On a stiff cloth the orders are there, between the step where a method becomes "
               "stable and the reference's floor; a slope above the order is a range too short, "
               "not a better method.")

    # Appendix: every pair on every problem.
    for name in ("exponential-decay", "rotating-field", "damped-spring", "cloth"):
        d = data.json(f"convergence_{name}.json")
        if not d:
            page.appendix(name, "No data: the convergence part failed.")
            continue
        ref = d["references"].find(problem=name).value
        text = (f"Reference: {ref['source']}, accuracy floor {fmt(ref['floor'], '.1e')} "
                f"({ref['floor_method']}), T = {fmt(ref['t_end'])} s; parameters "
                f"{', '.join(f'{k} = {v}' for k, v in ref['parameters'].items())}. "
                f"Norm: {d.value['norm']}; asymptotic range: {d.value['asymptotic_range']}.\n\n")
        text += table(["integrator", "expected", "observed (max)", "observed (at T)", "verdict",
                       "note"],
                      [[r["integrator"], r["expected_order"] if r["axis"] == "dt" else "(rtol)",
                        r["observed_order_max"], r["observed_order"],
                        "n/a" if r["status"] == "n/a" else r["verdict"], r["reason"]]
                       for r in d["rows"].value])
        page.appendix(f"{name}: every integrator", text)
    return page


# ================================================================ stability

THEORY_R = {
    "explicit-euler": lambda z: 1 + z,
    "midpoint": lambda z: 1 + z + z * z / 2,
    "rk4": lambda z: 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24,
    "implicit-euler": lambda z: 1 / (1 - z),
    "implicit-midpoint": lambda z: (1 + z / 2) / (1 - z / 2),
}


def spring_stretch(c):
    """|x2 - x1| - l0 of the damped spring (l0 = 1) at every row of a trajectory."""
    return [math.dist((a, b, e), (f, g, h)) - 1.0 for a, b, e, f, g, h in
            zip(c["x0"], c["y0"], c["z0"], c["x1"], c["y1"], c["z1"])]


def stability_page(data):
    page = Page(data, "stability.md", "Stability",
                "The lecture's explicit integrators are only stable for small steps, and the "
                "stable range shrinks as the springs stiffen; implicit Euler is stable at every "
                "step. Every limit below was measured on runs of our own step() functions "
                "(bisection, or one step on a linear test field) and is set beside the theory of "
                "the method's amplification factor R(z).")
    spring = data.json("stability_spring.json")

    srow = quantity_rows(spring)

    def spring_figure(curves, title, ylim=(-1.0, 1.0)):
        """The stretch against time of the runs stability_spring_NAME (curves: (NAME, style,
        what it shows)), labelled with their method and h, over the fine RK4 reference."""
        fig, ax = plt.subplots(figsize=(7.2, 3.8))
        for name, style, note in curves + [("reference", {"color": "k", "ls": ":"}, "reference")]:
            c, j = data.csv(f"stability_spring_{name}.csv"), data.json(f"stability_spring_{name}.json")
            if c and j:
                ax.plot(c.value["t"], spring_stretch(c.value), ms=3, **style,
                        label=f"{j.value['integrator']}, h = {j.value['dt']:g} s: {note}")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylim(*ylim)
        return finish(ax, "t [s]", "stretch |x2 - x1| - l0 [m]", title, grid=False)

    # 1. The single spring: overshooting and explosion.
    s = page.section(
        "Explicit Euler on the single spring: overshooting, then explosion",
        claim="Nachteil: nur für sehr kleine Schrittweiten stabil ... Bei größeren Schrittweiten "
              "wird zusätzliche Energie im System erzeugt, und schließlich explodiert es. "
              "Beispiel: Overshooting bei einfacher Feder.")
    over, expl = srow("explicit-euler", "dt (overshoot onset)"), srow("explicit-euler",
                                                                       "dt (explosion onset)")
    band = data.json("stability_spring_explicit-euler_0.22.json")
    if over is not None and expl is not None and band:
        par = over["parameters"]
        s.text(
            f"The spring anchored at one end, ks = {page.num(par['ks'], 'g')} N/m, kd = "
            f"{page.num(par['kd'], 'g')} N s/m, m = 1 kg: over-damped (damping ratio ζ = "
            f"{page.num(par['zeta'], '.3g')}), so the exact stretch creeps back to 0 and never "
            "crosses it. Its two rates are s = -ω(ζ ∓ sqrt(ζ² - 1)), and explicit Euler "
            "multiplies each mode by 1 + h s a step. Measured by bisection on runs: the stretch "
            f"overshoots from h = {page.num(over['measured'], '.4g')} s (theory, from the closed "
            f"form of the discrete solution: {page.num(over['theory'], '.4g')} s) and the spring "
            f"explodes from h = {page.num(expl['measured'], '.4g')} s (theory "
            f"{page.num(expl['theory'], '.4g')} s, where the fast mode's factor reaches -1: h = "
            f"2 / |s_fast| = {page.derived('2 / (w * (z + sqrt(z * z - 1)))', '.4g', w=par['omega'], z=par['zeta'])}"
            f" s). Why overshoot starts only at {page.num(over['measured'], '.4g')} s: from h = 1/|s_fast| = "
            f"{page.derived('1 / (w * (z + sqrt(z * z - 1)))', '.4g', w=par['omega'], z=par['zeta'])}"
            " s the fast mode's factor is negative, so that part of the motion alternates in "
            "sign; but it decays faster than the slow mode and stays hidden until |1 + h s_fast| "
            "exceeds 1 + h s_slow, i.e. h > 2 / (|s_fast| + |s_slow|) = 1 / (ζ ω) = "
            f"{page.derived('1 / (z * w)', '.4g', w=par['omega'], z=par['zeta'])} s; the "
            f"detection threshold ({page.lit('1e-3', 'the overshoot test: the stretch falls below -1e-3 of the initial one')}"
            " of the initial stretch) puts the first visible overshoot a little later. Between "
            "the two onsets (the figure's h = "
            f"{page.num(band['dt'], 'g')} s) Euler overshoots and still settles.")

        def draw():
            return spring_figure(
                [("explicit-euler_0.05", {"color": "#1f77b4", "marker": "o"}, "smooth"),
                 ("explicit-euler_0.22", {"color": "#ff7f0e", "marker": "o"},
                  "overshoots, settles"),
                 ("explicit-euler_0.25", {"color": "#d62728", "marker": "o"}, "explodes")],
                "explicit Euler on the anchored over-damped spring")

        s.figure("stability_spring", draw,
                 ["stability_spring_explicit-euler_0.05.csv", "stability_spring_explicit-euler_0.22.csv",
                  "stability_spring_explicit-euler_0.25.csv", "stability_spring_reference.csv",
                  "stability_spring.json"])
    s.takeaway("Explicit Euler is stable only while h |s| < 2 for every rate s of the system; "
               "before it explodes it already overshoots, where the exact motion never does.")

    # 2. Exponential decay.
    dec = data.json("stability_decay.json")
    s = page.section(
        "Exponential decay: oscillation from h = 1/k, divergence from h = 2/k",
        claim="Betrachte die DGL ẋ(t) = -k x(t) ... Falls Δt > 1/k: x oscilliert um 0, geht aber "
              "(hoffentlich) gegen 0. Falls Δt > 2/k: x → ∞.")
    drow = quantity_rows(dec)
    osc, div = drow("explicit-euler", "dt (oscillation onset)"), drow("explicit-euler", "dt (divergence onset)")
    if osc is not None and div is not None:
        k = osc["parameters"]["k"]
        rk4, mid = drow("rk4", "dt (divergence onset)"), drow("implicit-midpoint", "dt (oscillation onset)")
        s.text(
            f"At k = {page.num(k, 'g')} /s (one k for the bisection and for the figure's runs): "
            f"explicit Euler's x_{{n+1}} = (1 - k h) x_n oscillates from h = "
            f"{page.num(osc['measured'], '.4g')} s (theory 1/k = "
            f"{page.derived('1 / k', '.4g', k=k)} s) and diverges from h = "
            f"{page.num(div['measured'], '.4g')} s (theory 2/k = {page.derived('2 / k', '.4g', k=k)}"
            " s). The same bisection finds RK4 diverging from h = "
            f"{page.num(rk4['measured'], '.4g')} s (its real interval over k: "
            f"{page.num(rk4['theory'], '.4g')} s) and implicit midpoint, stable at every step, "
            f"oscillating from h = {page.num(mid['measured'], '.4g')} s (R(-kh) < 0 from k h = 2). "
            "Implicit Euler, x_{n+1} = x_n / (1 + k h), decays monotonically at every step.")

        def draw():
            fig, axes = plt.subplots(1, 3, figsize=(11, 3.3))
            for ax, (dt, kh) in zip(axes, (("0.125", "0.5"), ("0.375", "1.5"), ("0.625", "2.5"))):
                for m in ("explicit-euler", "implicit-euler"):
                    c = data.csv(f"stability_decay_{m}_{dt}.csv")
                    if c:
                        ax.plot(c.value["t"], c.value["y0"], ms=4, label=m, **method_style(m))
                t = np.linspace(0, 12 * float(dt), 300)
                ax.plot(t, np.exp(-k.value * t), "k:", label="exact")
                ax.axhline(0, color="k", lw=0.5)
                ax.set_title(f"h = {dt} s (k h = {kh})")
                ax.set_xlabel("t [s]")
            axes[0].set_ylabel("x [-]")
            axes[2].set_yscale("symlog", linthresh=1)
            legend_outside(axes[2])
            return fig

        s.figure("stability_decay", draw,
                 [f"stability_decay_{m}_{dt}.csv" for dt in ("0.125", "0.375", "0.625")
                  for m in ("explicit-euler", "implicit-euler")] + ["stability_decay.json"])
    s.takeaway("Explicit Euler's factor 1 - k h turns negative at h = 1/k and leaves the unit "
               "interval at h = 2/k; implicit Euler's 1/(1 + k h) never does.")

    # 3. The rotating field.
    rot = data.json("stability_rotating.json")
    s = page.section(
        "The rotating field: Euler spirals outward, however small the step",
        claim="Euler läuft in Spiralen nach außen, egal wie klein die Schrittweite gewählt wird!")
    if rot:
        growth = rot["rows"].where(integrator="explicit-euler", quantity="log(r(T))/T")
        by_dt = {r.value["parameters"]["dt"]: r for r in growth}
        small, mid = by_dt.get(0.001), by_dt.get(0.1)
        verlet_csv = data.csv("stability_rotating_verlet.csv")
        energy = data.json("energy_rotating-field.json")
        ver = energy["rows"].find(integrator="verlet", dt=0.1) if energy else None
        text = ("Explicit Euler multiplies the radius by |1 + i h| = sqrt(1 + h²) every step, "
                "so r grows at the rate ln(1 + h²) / (2 h) ≈ h/2 per unit time: positive for "
                "every h > 0, which is the notes' point, and shrinking with h, which is "
                "convergence. ")
        if small is not None and mid is not None:
            text += (f"Measured log(r(T))/T: {page.num(mid['measured'], '.4g')} /s at h = "
                     f"{page.num(mid['parameters']['dt'], 'g')} s (theory "
                     f"{page.num(mid['theory'], '.4g')}), "
                     f"{page.num(small['measured'], '.4g')} /s at h = "
                     f"{page.num(small['parameters']['dt'], 'g')} s (theory "
                     f"{page.num(small['theory'], '.4g')}): even there the radius doubles after "
                     f"ln 2 / rate = {page.derived('log(2) / g', '.4g', g=small['measured'])} s. ")
        if verlet_csv and ver is not None:
            text += ("Verlet does not spiral: it is symplectic and keeps a modified invariant "
                     "close to r² (the energy page), so its points stay on a nearby closed curve; "
                     "over the figure's 20 s its largest radius is "
                     f"{page.derived('max(sqrt(a * a + b * b) for a, b in zip(x, y))', '.5g', x=verlet_csv['y0'], y=verlet_csv['y1'])}"
                     f", and over {page.derived('T / (2 * pi)', '.0f', T=ver['t_end'])} periods of "
                     "the energy study the largest relative error of "
                     f"r² at h = {page.num(ver['dt'], 'g')} s is {page.num(ver['max_relative_error'], '.3g')} "
                     f"(\"{ver.value['behaviour']}\"): the same O(h²) offset, not a growth. "
                     "Implicit Euler spirals inward at the rate Euler spirals outward.")
        s.text(text)

        def draw():
            fig, ax = plt.subplots(figsize=(5.8, 5.8))
            g = np.linspace(-2.6, 2.6, 15)
            X, Y = np.meshgrid(g, g)
            ax.quiver(X, Y, -Y, X, color="0.85", width=0.002)
            for m in ("explicit-euler", "midpoint", "rk4", "verlet", "implicit-euler"):
                c = data.csv(f"stability_rotating_{m}.csv")
                if c:
                    st = method_style(m)
                    ax.plot(c.value["y0"], c.value["y1"], lw=1, color=st["color"], label=m)
            t = np.linspace(0, 2 * np.pi, 200)
            ax.plot(np.cos(t), np.sin(t), "k:", lw=1, label="exact")
            ax.set_aspect("equal")
            ax.set_xlim(-2.8, 2.8)
            ax.set_ylim(-2.8, 2.8)
            return finish(ax, "y1 [-]", "y2 [-]",
                          "y' = (-y2, y1): h = 0.1 s, t from 0 to 20 s", grid=False)

        s.figure("stability_rotating", draw,
                 [f"stability_rotating_{m}.csv" for m in ("explicit-euler", "midpoint", "rk4",
                                                          "verlet", "implicit-euler")]
                 + ["stability_rotating.json", "energy_rotating-field.json"])
    s.takeaway("Euler's spiral grows like e^(h t / 2): for every step, but slowly for small ones; "
               "a symplectic method stays on a closed curve.")

    # 4. Stability regions.
    lin = data.json("stability_linear.json")
    s = page.section(
        "Conditionally stable: the stability regions",
        claim="Bisherige Schemata sind nur conditionally stable, d.h. nur stabil für Δt in einem "
              "bestimmten Bereich ... Ziel: unconditionally stable.")
    if lin:
        irow = quantity_rows(lin)
        margin = lin["criteria"]["amplification_margin"]
        ee_im = irow("explicit-euler", "imaginary-axis h*lambda")
        mid_im = irow("midpoint", "imaginary-axis h*lambda")
        rk_re, rk_im = irow("rk4", "real-axis h*lambda"), irow("rk4", "imaginary-axis h*lambda")
        s.text(
            "One step of each method on y' = [[a, -b], [b, a]] y returns its amplification "
            "factor R(z) at z = (a + i b) h: a method is stable where |R(z)| <= 1 (shaded). "
            "Measured: the real interval of explicit Euler and of the midpoint rule is "
            f"{page.num(irow('explicit-euler', 'real-axis h*lambda')['measured'], '.4g')} and "
            f"{page.num(irow('midpoint', 'real-axis h*lambda')['measured'], '.4g')}, RK4's "
            f"{page.num(rk_re['measured'], '.4g')} on the real axis and "
            f"{page.num(rk_im['measured'], '.4g')} on the imaginary axis (theory "
            f"{page.num(rk_re['theory'], '.4g')} and {page.num(rk_im['theory'], '.4g')}). On the "
            "imaginary axis, where an undamped oscillator's eigenvalues lie, explicit Euler and "
            "the midpoint rule have no stable interval: |R(iy)| = sqrt(1 + y²) and sqrt(1 + "
            "y⁴/4) exceed 1 for every y > 0. The measured "
            f"{page.num(ee_im['measured'], '.2g')} and {page.num(mid_im['measured'], '.2g')} are "
            f"the resolution of the test, which counts |R| <= 1 + {page.num(lin['criteria']['amplification_margin'], '.0e')}"
            " as stable: 1 + y²/2 reaches it at y = sqrt(2 margin) = "
            f"{page.derived('sqrt(2 * m)', '.2g', m=margin)}, 1 + y⁴/8 at y = (8 margin)^(1/4) "
            f"= {page.derived('(8 * m) ** 0.25', '.2g', m=margin)}. Implicit Euler is stable "
            "outside the circle |z - 1| = 1, so on the whole left half-plane and more; implicit "
            "midpoint exactly on the left half-plane.")

        def draw():
            names = ["explicit-euler", "midpoint", "rk4", "implicit-euler", "implicit-midpoint"]
            fig, axes = plt.subplots(1, 5, figsize=(13, 3.0), sharey=True)
            xs, ys = np.meshgrid(np.linspace(-4, 3, 400), np.linspace(-3.5, 3.5, 400))
            z = xs + 1j * ys
            regions = {r["integrator"]: r["boundary"] for r in lin.value["regions"]}
            for ax, m in zip(axes, names):
                st = method_style(m)
                with np.errstate(all="ignore"):
                    R = np.abs(THEORY_R[m](z))
                ax.contourf(xs, ys, R, levels=[0, 1.0], colors=[st["color"]], alpha=0.25)
                ax.contour(xs, ys, R, levels=[1.0], colors=[st["color"]], linewidths=1.0)
                b = regions.get(m, [])
                ax.plot([p[0] for p in b], [p[1] for p in b], ".", ms=2, color="k")
                ax.axhline(0, color="k", lw=0.4)
                ax.axvline(0, color="k", lw=0.4)
                ax.set_xlim(-4, 3)
                ax.set_ylim(-3.5, 3.5)
                ax.set_aspect("equal")
                ax.set_title(m, fontsize=9)
                ax.set_xlabel("Re(h λ) [-]")
            axes[0].set_ylabel("Im(h λ) [-]")
            fig.suptitle("shaded: |R(z)| <= 1 (stable); line: theory; dots: |R| = 1 measured "
                         "from step()", fontsize=9, y=1.04)
            return fig

        s.figure("stability_regions", draw, ["stability_linear.json"])
        lecture_rows = []
        for m in ("explicit-euler", "midpoint", "rk4", "implicit-euler", "implicit-midpoint"):
            for q in ("real-axis h*lambda", "imaginary-axis h*lambda"):
                r = irow(m, q)
                if r is not None:
                    r = r.value
                    lecture_rows.append([m, q, "unconditional" if r["unconditional"] else r["measured"],
                                         "unconditional" if r["theory_unconditional"] else r["theory"]])
        s.table(["integrator", "interval", "measured", "theory"], lecture_rows)
    s.takeaway("The explicit methods are stable inside a bounded region, so h must shrink as the "
               "eigenvalues grow; the implicit ones contain the whole left half-plane.")

    # 5. Symplectic Euler and Verlet on the damped spring.
    s = page.section(
        "Verlet on the damped spring: half of symplectic Euler's step",
        claim="Verlet: verwendet x(t - Δt) ... Bemerkung: Geschwindigkeit taucht nicht mehr "
              "(explizit) auf.")
    se, ve = srow("symplectic-euler", "dt (explosion onset)"), srow("verlet", "dt (explosion onset)")
    if se is not None and ve is not None:
        par = se["parameters"]
        w, z = par["omega"], par["zeta"]
        s.text(
            "On the same over-damped spring (damping rate c = kd/m = 2 ζ ω = "
            f"{page.derived('2 * z * w', '.3g', w=w, z=z)} /s) symplectic Euler explodes from h = "
            f"{page.num(se['measured'], '.4g')} s (theory {page.num(se['theory'], '.4g')} s: its "
            "map has the eigenvalue -1 where h² ω² + 2 c h = 4, h = (sqrt(c² + 4 ω²) - c) / ω² = "
            f"{page.derived('(sqrt(4 * z * z * w * w + 4 * w * w) - 2 * z * w) / (w * w)', '.4g', w=w, z=z)}"
            f" s) and Verlet from h = {page.num(ve['measured'], '.4g')} s. Verlet has no velocity "
            "of its own: the damper sees the readout v_k = (x_k - x_{k-1})/h + h/2 a_{k-1}, "
            "which feeds the last acceleration back once more. Its map (x_k, x_{k-1}, a_{k-1}) "
            "has the characteristic polynomial (λ - 1)² (λ + c h/2) + ω² h² λ² + c h λ (λ - 1), "
            "which has the root -1 where h² ω² + 4 c h = 4: h = 2 (sqrt(c² + ω²) - c) / ω² = "
            f"{page.derived('2 * (sqrt(4 * z * z * w * w + w * w) - 2 * z * w) / (w * w)', '.4g', w=w, z=z)}"
            " s (measured above). The damper enters with 4 c h instead of 2 c h, so for a "
            "strong damper (c much larger than ω) Verlet's limit is 1/c, half of symplectic "
            "Euler's 2/c. Velocity Verlet, whose damper sees a predicted end velocity, "
            f"measures the same {page.num(srow('velocity-verlet', 'dt (explosion onset)')['measured'], '.4g')} s.")

        def draw():
            return spring_figure(
                [("symplectic-euler_0.1", method_style("symplectic-euler"), "below its limit"),
                 ("symplectic-euler_0.19", method_style("symplectic-euler", mfc="none"),
                  "above its limit"),
                 ("verlet_0.1", method_style("verlet"), "above its limit")],
                "the anchored over-damped spring")

        s.figure("stability_spring_verlet", draw,
                 ["stability_spring_symplectic-euler_0.1.csv", "stability_spring_symplectic-euler_0.19.csv",
                  "stability_spring_verlet_0.1.csv", "stability_spring_reference.csv",
                  "stability_spring.json"])
    s.takeaway("How a method sees the velocity decides its stability under damping: Verlet's "
               "reconstructed velocity halves the stable step on a stiff damper.")

    # 6. Implicit integration on the spring.
    s = page.section(
        "Implicit Euler: stable at every step, unless the damper is taken explicitly",
        claim="Eine Möglichkeit: implizite Euler-Integration ... (M - Δt² K) v^(t+1) = M v^t + "
              "Δt f(x^t).")
    cg, bw = srow("implicit-euler-cg", "dt (explosion onset)"), srow("baraff-witkin", "dt (explosion onset)")
    cg_run = data.json("stability_spring_implicit-euler-cg_0.25.json")
    if cg is not None and bw is not None:
        par = cg["parameters"]
        w, z = par["omega"], par["zeta"]
        text = (
            "The notes' linearized step (M - h² K) v+ = M v + h f(x, v) takes the spring "
            "implicitly but evaluates the damper at the old velocity v. On the over-damped "
            f"spring it explodes from h = {page.num(cg['measured'], '.4g')} s (implicit-euler-cg). "
            "Its linear map has the eigenvalue -1 where h² ω² - 2 c h + 4 = 0, h = (c - sqrt(c² "
            f"- 4 ω²)) / ω² = {page.derived('(2 * z * w - sqrt(4 * z * z * w * w - 4 * w * w)) / (w * w)', '.4g', w=w, z=z)}"
            " s, the very step at which explicit Euler explodes: the fast, over-damped mode is "
            "the damper's, and the damper is explicit.")
        if cg.value["measured"] > 1.001 * (2 * z.value * w.value - math.sqrt(
                4 * z.value ** 2 * w.value ** 2 - 4 * w.value ** 2)) / w.value ** 2:
            text += (" The bisection reports a larger step because just past that limit the "
                     "growing oscillation saturates within the run (the spring passes through "
                     "zero length) and its energy stops growing in the second half, the "
                     "criterion of the test")
        if cg_run:
            text += (f"; at h = {page.num(cg_run['dt'], 'g')} s the energy climbs to "
                     f"{page.derived('e / e0', '.3g', e=cg_run['energy']['final'], e0=cg_run['energy']['initial'])}"
                     " times its initial value")
        text += (". Baraff-Witkin, (M - h D - h² K) dv = h (f + h K v), takes the damper "
                 "implicitly too and has no explosion step: "
                 + (f"none found up to h = {page.num(spring['criteria']['probe_bound'], '.0e')} s"
                    if bw.value["measured"] is None else page.num(bw["measured"]))
                 + 
                 ", as implicit Euler with Newton.")
        s.text(text)

        def draw():
            return spring_figure(
                [("implicit-euler-cg_0.25", method_style("implicit-euler-cg"), "damper explicit"),
                 ("baraff-witkin_0.25", method_style("baraff-witkin"), "damper implicit"),
                 ("implicit-euler_0.25", method_style("implicit-euler"), "Newton")],
                "the anchored over-damped spring past explicit Euler's limit", ylim=(-1.2, 1.0))

        s.figure("stability_spring_implicit", draw,
                 [f"stability_spring_{m}_0.25.csv" for m in ("implicit-euler-cg", "baraff-witkin",
                                                             "implicit-euler")]
                 + ["stability_spring_reference.csv"])
    s.takeaway("\"Unconditionally stable\" holds for the part of the force that is implicit: the "
               "notes' scheme needs h below the damper's limit, Baraff-Witkin does not.")

    # 7. The cloth's largest stable step against the stiffness.
    cl = data.json("stability_cloth.json")
    s = page.section(
        "The stable range depends on the stiffness",
        claim="Dieser Bereich hängt von der Steifigkeit der Federn ab ... Typ.weise Δt = 10⁻⁴ .. "
              "10⁻³ sec!")
    if cl:
        crow = quantity_rows(cl)
        exp_se = crow("symplectic-euler", "exponent of dt_max in ks")
        exp_rk = crow("rk4", "exponent of dt_max in ks")
        q_damped = "dt_max at ks_structural=10000, n=10, kd=1"
        ee, md, he = crow("explicit-euler", q_damped), crow("midpoint", q_damped), crow("heun", q_damped)
        se_d, rk_d = crow("symplectic-euler", q_damped), crow("rk4", q_damped)
        text = (
            "The largest stable step of each explicit method on the 10 x 10 cloth, found by "
            "bisection on 1-s runs, beside the prediction interval / ω_max from the spectrum of "
            "M⁻¹K at the initial state (Spectra). Undamped, all three stiffnesses scaled "
            "together: h_max falls as ks^(-1/2), the measured exponent is "
            f"{page.num(exp_se['measured'], '.4g')} for symplectic Euler and "
            f"{page.num(exp_rk['measured'], '.4g')} for RK4 (theory "
            f"{page.num(exp_se['theory'], '.2g')}). Explicit Euler, the midpoint rule and Heun "
            "have no stable step on the undamped cloth at all: its eigenvalues ±i ω lie on the "
            "imaginary axis, where these methods are unstable (the predicted h_max is 0; the "
            "cloth page shows the runs). ")
        if None not in (ee, md, he, se_d, rk_d):
            zeta = ee["parameters"]["zeta_max"]
            text += (
                f"With the default dampers (kd = {page.num(ee['parameters']['kd'], 'g')} N s/m) they do have one: explicit Euler "
                f"{page.num(ee['measured'], '.3g')} s, midpoint {page.num(md['measured'], '.3g')} "
                f"s, Heun {page.num(he['measured'], '.3g')} s, at {page.num(ee['ratio'], '.3g')}, "
                f"{page.num(md['ratio'], '.3g')} and {page.num(he['ratio'], '.3g')} of the "
                "prediction (measured / predicted). The prediction takes the damping ratio of the fastest mode, ζ = "
                f"{page.num(zeta, '.3g')}. A damped mode's limit is 2ζ/ω for explicit Euler "
                "(proportional to ζ) and about (8ζ)^(1/3)/ω for the midpoint rule (its region "
                "touches the imaginary axis with |R(iy)|² = 1 + y⁴/4), but ζ/ω is not the same "
                "for every mode: the dampers are the same kd on every spring while ks differs "
                "by spring type (structural, shear, bend: ten times apart), so D is not "
                "proportional to K and modes carried by the stiff "
                "structural springs are damped less for their frequency. If the binding mode is "
                f"one near ω_max with {page.num(ee['ratio'], '.3g')} of the fastest mode's ζ, "
                "as explicit Euler's ratio says, the midpoint rule's ratio is its cube root, "
                f"{page.derived('r ** (1 / 3)', '.3g', r=ee['ratio'])}: measured "
                f"{page.num(md['ratio'], '.3g')} (midpoint) and {page.num(he['ratio'], '.3g')} "
                "(Heun, the same linear stability). Symplectic Euler and "
                "RK4, stable on the imaginary axis, hardly depend on ζ: "
                f"{page.num(se_d['ratio'], '.4g')} and {page.num(rk_d['ratio'], '.4g')}. (The "
                "study predicts from the fastest mode only; the binding mode would need the "
                "eigenvalues of the damped system.) ")
        s.text(text)

        def draw():
            fig, ax = plt.subplots(figsize=(6.6, 4.2))
            ax.axhspan(1e-4, 1e-3, color="0.9", zorder=0)
            ax.text(0.02, 0.08, "shaded: the notes' range 1e-4 .. 1e-3 s", fontsize=7,
                    transform=ax.transAxes)
            for m in ("symplectic-euler", "verlet", "rk4"):
                rs = [r for r in cl["rows"].value if r["integrator"] == m
                      and r["quantity"].endswith(", n=10, kd=0")]
                rs.sort(key=lambda r: r["parameters"]["ks_structural"])
                ks = [r["parameters"]["ks_structural"] for r in rs]
                st = method_style(m)
                ax.loglog(ks, [clean(r["measured"]) for r in rs], ls="none", mfc="none", ms=8,
                          marker=st["marker"], color=st["color"], label=f"{m}, measured")
                ax.loglog(ks, [clean(r["theory"]) for r in rs], ls=":", color=st["color"],
                          label=f"{m}, predicted")
            for m in ("explicit-euler", "midpoint"):
                r = crow(m, q_damped)
                if r is not None and r.value["measured"]:
                    st = method_style(m)
                    ax.loglog([1e4], [r.value["measured"]], ls="none", ms=8, marker=st["marker"],
                              color=st["color"], label=f"{m}, measured (kd = 1)")
            ax.text(0.55, 0.88, "explicit Euler, midpoint, Heun undamped:\nno stable step "
                    "(predicted 0, none found)", transform=ax.transAxes, fontsize=7)
            return finish(ax, "ks_structural [N/m] (shear and bend scaled with it)",
                          "largest stable h [s]",
                          "cloth 10 x 10, undamped unless marked")

        s.figure("stability_cloth", draw, ["stability_cloth.json"])
    s.takeaway("Ten times stiffer springs need a step sqrt(10) times smaller; without dampers, "
               "explicit Euler and the midpoint rule need a step of zero.")

    # Appendix.
    for name, title in (("linear", "Stability intervals and R(z)"),
                        ("decay", "Exponential decay"), ("rotating", "The rotating field"),
                        ("spring", "The anchored spring"),
                        ("oscillator", "Second-order methods on the oscillator"),
                        ("cloth", "The cloth's largest stable step")):
        d = data.json(f"stability_{name}.json")
        if not d:
            page.appendix(title, "No data: this part failed.")
            continue
        rows = []
        for r in d["rows"].value:
            if r["quantity"] == "n/a":
                rows.append([r["integrator"], "n/a", "-", "-", "-", r["note"]])
                continue
            interval = "interval" in r["quantity"] or r["quantity"].endswith("h*lambda") \
                or r["quantity"].startswith("dt") or r["quantity"] == "omega*h"
            rows.append([r["integrator"] + (f" (dt = {fmt(r['parameters']['dt'])})"
                                            if "dt" in r["parameters"] and name == "rotating" else ""),
                         r["quantity"],
                         "unconditional" if interval and r["unconditional"] else r["measured"],
                         "unconditional" if interval and r["theory_unconditional"] else r["theory"],
                         r["ratio"], r["note"]])
        page.appendix(title, table(["integrator", "quantity", "measured", "theory",
                                    "measured/theory", "note"], rows))
    return page


# ================================================================ energy


def energy_page(data):
    page = Page(data, "energy.md", "Energy: drift, boundedness and numerical damping",
                "An undamped spring system keeps its energy. The lecture: explicit Euler adds "
                "energy until the system explodes, implicit Euler takes it away (unwanted "
                "damping). Between them are the symplectic methods (symplectic Euler, Verlet, "
                "velocity Verlet, and implicit midpoint), whose energy error stays bounded; "
                "this page shows that they do and why. The energy error is e = (E - E0)/|E0| (on "
                "the cloth, which starts at rest with E0 = 0, divided by the run's peak kinetic "
                "energy).")
    spring = data.json("energy_damped-spring.json")
    rot = data.json("energy_rotating-field.json")
    cloth = data.json("energy_cloth.json")

    def long_run(ref, m):
        """The study's long run (omega h = 0.5) of a method, as a Ref."""
        rs = [r for r in ref["rows"].where(integrator=m) if abs(r.value["omega_h"] - 0.5) < 1e-9]
        return rs[0] if rs else None

    # 1. Explicit Euler adds energy, implicit Euler removes it.
    s = page.section(
        "Explicit Euler adds energy, implicit Euler removes it",
        claim="Bei größeren Schrittweiten wird zusätzliche Energie im System erzeugt, und "
              "schließlich explodiert es ... Implizite Integration: unerwünschte Dämpfung durch "
              "das Integrationsverfahren selbst.")
    runs = {m: (data.csv(f"energy_spring_{m}.csv"), data.json(f"energy_spring_{m}.json"))
            for m in LECTURE}
    if spring and all(c and j for c, j in runs.values()):
        cells = []
        for m in LECTURE + ["symplectic-euler", "velocity-verlet", "implicit-midpoint"]:
            r = long_run(spring, m)
            if r is not None:
                cells.append([m, r.value["behaviour"], r.value["max_relative_error"],
                              r.value["drift_rate"], r.value["status"]])
        ee, ie = runs["explicit-euler"][1], runs["implicit-euler"][1]
        rk, ve = runs["rk4"][1], runs["verlet"][1]
        long_ee = long_run(spring, "explicit-euler")
        s.text(
            f"The undamped spinning spring of the notes at h = {page.num(ee['dt'], 'g')} s "
            f"(ω h = {page.derived('h * sqrt(ks * (1 / m1 + 1 / m2))', '.2g', h=ee['dt'], ks=ee['parameters']['ks'], m1=ee['parameters']['m1'], m2=ee['parameters']['m2'])}"
            f", ω = sqrt(ks (1/m1 + 1/m2)) the stretch's frequency) to t = "
            f"{page.num(ve['t_end'], 'g')} s. Explicit Euler's energy grows by about the factor "
            "1 + (ω h)² a step until the run blows up at t = "
            f"{page.num(ee['diverged_at']['t'], '.3g')} s; implicit Euler's decays to nothing "
            f"(|e| reaches {page.num(ie['energy']['max_relative_error'], '.3g')}); RK4's drifts, "
            f"slowly, to {page.num(rk['energy']['max_relative_error'], '.3g')}; Verlet's stays at "
            "the level it reached in the first period, "
            f"{page.num(ve['energy']['max_relative_error'], '.3g')}. The energy study runs each "
            f"method for {page.derived('T * wh / (2 * pi * h)', '.0f', T=long_ee['t_end'], wh=long_ee['omega_h'], h=long_ee['dt'])}"
            f" periods at ω h = {page.num(long_ee['omega_h'], 'g')} and labels the error (table): "
            + page.quote(spring["criteria"]["behaviour"]) + ". A bounded error oscillates about "
            "a level it reaches early and keeps; a secular one moves its mean.")

        def draw():
            fig, ax = plt.subplots(figsize=(7.0, 4.0))
            for m, (c, j) in runs.items():
                cols = c.value
                e0, worst, envelope = cols["energy"][0], 0.0, []
                for e in cols["energy"][1:]:
                    worst = max(worst, abs(e / e0 - 1))
                    envelope.append(clean(worst))
                ax.loglog(cols["t"][1:], envelope, lw=1.4, color=method_style(m)["color"],
                          label=m + (" (blew up)" if j.value["status"] == "diverged" else ""))
            ax.set_ylim(1e-4, 1e3)
            return finish(ax, "t [s]", "largest |E - E0| / |E0| up to t [-]",
                          f"undamped spring, h = {ee.value['dt']:g} s")

        s.figure("energy_long", draw, [f"energy_spring_{m}.csv" for m in LECTURE]
                 + ["energy_damped-spring.json"])
        s.table(["integrator", "behaviour", "max relative error", "drift rate [1/s]", "status"],
                cells)
    s.takeaway("Over long times only the symplectic methods keep the energy: explicit methods "
               "add it, implicit Euler and RK4 remove it.")

    # 2. Phase-space area.
    s = page.section(
        "Symplectic methods keep phase-space area",
        claim="Veranschaulichung von DGLs: Visualisiere f als Vektorfeld ... Lösung eines "
              "Anfangswertproblems = Pfad durch dieses Feld.")
    blob = {m: data.csv(f"energy_blob_{m}.csv") for m in
            ("explicit-euler", "implicit-euler", "symplectic-euler", "implicit-midpoint")}
    runs = {m: data.json(f"energy_blob_{m}.json") for m in blob}
    if all(blob.values()) and all(runs.values()):
        run = runs["explicit-euler"]
        pts = run["parameters"]["points"].value
        area = ("polygon_area([c[f'y{2 * j}'][i] for j in range(n)], [c[f'y{2 * j + 1}'][i] for j "
                "in range(n)]) / polygon_area([c[f'y{2 * j}'][0] for j in range(n)], "
                "[c[f'y{2 * j + 1}'][0] for j in range(n)])")
        last = {m: Derived(area.replace("[i]", "[-1]"), c=blob[m], n=runs[m]["parameters"]["points"])
                for m in blob}
        s.text(
            f"{page.num(run['parameters']['points'], 'd')} initial states on a circle of radius "
            f"{page.num(run['parameters']['radius'], 'g')} about (1, 0), carried by the rotating "
            f"field (the unit oscillator x'' = -x) with h = {page.num(run['dt'], 'g')} s for "
            f"{page.num(run['steps'], 'd')} steps. A linear method maps the polygon of the states "
            "to the polygon of their images, so its area is multiplied every step by the "
            "determinant of the one-step matrix: 1 + h² for explicit Euler, 1/(1 + h²) for "
            "implicit Euler, exactly 1 for symplectic Euler and implicit midpoint. Measured area "
            "ratio at the end: explicit Euler "
            f"{page.num(last['explicit-euler'], '.5g')} (theory (1 + h²)^N = "
            f"{page.derived('(1 + h * h) ** N', '.5g', h=run['dt'], N=run['steps'])}), implicit "
            f"Euler {page.num(last['implicit-euler'], '.5g')} (theory "
            f"{page.derived('(1 + h * h) ** -N', '.5g', h=run['dt'], N=run['steps'])}), "
            f"symplectic Euler {page.num(last['symplectic-euler'], '.5g')}, implicit midpoint "
            f"{page.num(last['implicit-midpoint'], '.5g')}. In one degree of freedom, keeping "
            "area is what symplectic means; symplectic Euler shears the blob (it is not a "
            "rotation) but never inflates it.")

        def draw():
            fig, axes = plt.subplots(1, 4, figsize=(13, 3.6), sharex=True, sharey=True)
            t = np.linspace(0, 2 * np.pi, 200)
            for ax, (m, c) in zip(axes, blob.items()):
                cols = c.value
                st = method_style(m)
                n = pts
                for i in range(0, len(cols["t"]), 5):
                    xs = [cols[f"y{2 * j}"][i] for j in range(n)] + [cols["y0"][i]]
                    ys = [cols[f"y{2 * j + 1}"][i] for j in range(n)] + [cols["y1"][i]]
                    ax.fill(xs, ys, color=st["color"], alpha=0.35)
                    ax.plot(xs, ys, color=st["color"], lw=0.6)
                    ax.text(np.mean(xs), np.mean(ys), f"{cols['t'][i]:.1f}", fontsize=6,
                            ha="center", va="center")
                ax.plot(np.cos(t), np.sin(t), "k:", lw=0.8)
                ax.set_aspect("equal")
                ax.set_title(m, fontsize=9)
                ax.set_xlabel("y1 [-]")
            axes[0].set_ylabel("y2 [-]")
            fig.suptitle("the ensemble at t = 0, 2.5, 5, 7.5, 10, 12.5 s (labels: t)", fontsize=9)
            return fig

        s.figure("energy_phase_area", draw, [f"energy_blob_{m}.csv" for m in blob])
    s.takeaway("A symplectic map keeps the area of any set of states; explicit Euler inflates "
               "it by 1 + h² a step, implicit Euler shrinks it by as much.")

    # 3. The modified energy.
    s = page.section(
        "Why the energy stays bounded: a modified energy is conserved exactly",
        claim=None)
    se_csv, vv_csv = data.csv("energy_modified_symplectic-euler.csv"), data.csv(
        "energy_modified_velocity-verlet.csv")
    se_run = data.json("energy_modified_symplectic-euler.json")
    if se_csv and vv_csv and se_run and rot:
        h = se_run["dt"]
        rows = []
        for r in rot["rows"].value:
            if r["integrator"] in ("symplectic-euler", "velocity-verlet") and r["max_relative_error"]:
                hh = r["dt"]
                theory = hh / (2 - hh) if r["integrator"] == "symplectic-euler" else hh * hh / 4
                rows.append([r["integrator"], r["dt"], r["max_relative_error"], theory])
        se_r = rot["rows"].find(integrator="symplectic-euler", dt=h.value)
        vv_r = rot["rows"].find(integrator="velocity-verlet", dt=h.value)
        s.text(
            "Symplectic Euler on the oscillator (v+ = v - h x, x+ = x + h v+) conserves "
            "Ẽ = x² + v² - h x v exactly: its one-step matrix M satisfies Mᵀ S M = S for "
            "S = [[1, -h/2], [-h/2, 1]]. The true energy E = x² + v² then moves on the "
            "ellipse Ẽ = 1 between 1/(1 + h/2) and 1/(1 - h/2): its relative error is at most "
            "h / (2 - h), at every time, and never grows. At h = "
            f"{page.num(h, 'g')} s: measured {page.num(se_r['max_relative_error'], '.4g')} over "
            f"{page.derived('T / (2 * pi)', '.0f', T=se_r['t_end'])} periods (the energy study's "
            f"long run), theory {page.derived('h / (2 - h)', '.4g', h=h)}. Velocity Verlet "
            "conserves Ẽ = v² + (1 - h²/4) x² and its error is at most h²/4: measured "
            f"{page.num(vv_r['max_relative_error'], '.4g')}, theory "
            f"{page.derived('h * h / 4', '.4g', h=h)}. The figure follows both over "
            f"{page.num(se_run['t_end'], 'g')} s: E oscillates at that level, Ẽ stays at round-off. "
            "For a nonlinear system the modified energy is a series in h, not a closed form, and "
            "it is conserved up to terms exponentially small in 1/h: the same picture, the "
            "reason symplectic errors stay bounded for very long times.")

        def draw():
            fig, ax = plt.subplots(figsize=(7.0, 3.8))
            hv = h.value
            for c, m, mod in ((se_csv.value, "symplectic-euler",
                               lambda x, v: x * x + v * v - hv * x * v),
                              (vv_csv.value, "velocity-verlet",
                               lambda x, v: v * v + (1 - hv * hv / 4) * x * x)):
                x = np.array(c["y0"])
                v = -np.array(c["y1"])  # the x'' view: v = -omega y2, omega = 1
                E, Em = x * x + v * v, mod(x, v)
                st = method_style(m)
                ax.semilogy(c["t"], np.maximum(np.abs(E / E[0] - 1), 1e-17), color=st["color"],
                            lw=1, label=f"{m}: E")
                ax.semilogy(c["t"], np.maximum(np.abs(Em / Em[0] - 1), 1e-17), color=st["color"],
                            ls="--", lw=1, label=f"{m}: modified Ẽ")
            ax.set_ylim(1e-17, 1)
            return finish(ax, "t [s]", "relative error [-]", f"unit oscillator, h = {hv:g} s")

        s.figure("energy_modified", draw, ["energy_modified_symplectic-euler.csv",
                                           "energy_modified_velocity-verlet.csv",
                                           "energy_rotating-field.json"])
        s.table(["integrator", "h [s]", "max relative energy error", "theory"], rows)
    s.takeaway("A symplectic method conserves a nearby energy exactly; the true energy's error "
               "is the fixed distance between the two, O(h^p), for all time.")

    # 4. The order of the bounded energy error.
    s = page.section("The bounded error shrinks with the method's order", claim=None)
    if spring:
        fitted = [o for o in spring["orders"] if o.value["observed"] is not None]
        parts = [f"{o.value['integrator']} {page.num(o['observed'], '.3g')} (theory "
                 f"{page.num(o['expected'], 'd')})" for o in fitted]
        sweep = [r for r in spring["rows"].where(integrator="verlet") if r.value["omega_h"] < 0.5]
        s.text("Where the error is bounded at every step of the sweep (ω h = "
               + ", ".join(page.num(r["omega_h"], "g") for r in sweep)
               + f", {page.derived('T * wh / (2 * pi * h)', '.0f', T=sweep[0]['t_end'], wh=sweep[0]['omega_h'], h=sweep[0]['dt'])}"
               " periods), its size is fitted against h. On the spring: " + ", ".join(parts)
               + ". Methods whose error is not bounded get no order (the appendix says why for "
               "each); adaptive methods get none either, since their error follows the "
               "tolerance, not the step.")

        def draw():
            fig, ax = plt.subplots(figsize=(6.0, 3.8))
            for o in fitted:
                m = o.value["integrator"]
                rs = [r for r in spring["rows"].value if r["integrator"] == m and r["dt"] in o.value["dts"]]
                rs.sort(key=lambda r: r["dt"])
                ax.loglog([r["dt"] for r in rs], [r["max_relative_error"] for r in rs], ms=5,
                          label=f"{m} (slope {fmt(o.value['observed'], '.2f')})", **method_style(m))
            return finish(ax, "step h [s]", "max |E - E0| / |E0| [-]",
                          "undamped spring, 100 periods")

        s.figure("energy_orders", draw, ["energy_damped-spring.json"])
    s.takeaway("First-order symplectic Euler keeps an O(h) energy error, the second-order "
               "methods an O(h²) one.")

    # 5. The cloth.
    s = page.section("On the cloth: bounded needs a run that repeats its motion", claim=None)
    if cloth:
        def crow(m, dt_index):
            rs = [r for r in cloth["rows"].where(integrator=m) if r.value["status"] == "ok"]
            rs.sort(key=lambda r: r.value["dt"])
            return rs[dt_index] if len(rs) > abs(dt_index) else None
        ve0, ve1 = crow("verlet", 0), crow("verlet", 1)
        vv0 = crow("velocity-verlet", 0)
        if ve0 is not None and ve1 is not None and vv0 is not None:
            s.text(
                "The undamped cloth released at rest: it falls, swings and ripples, and over the "
                f"study's runs ({page.num(ve0['t_end'], '.3g')} s for the sweep) it does not come "
                "back to where it was. Its first quarter is almost at rest (e near 0), the last "
                "in full motion, so the criterion reports the symplectic methods' errors as "
                f"moving where they are labelled so: Verlet \"{ve0.value['behaviour']}\", velocity "
                f"Verlet \"{vv0.value['behaviour']}\" at the smallest step, and it fits no order. The errors are small "
                f"(Verlet's max |e| {page.num(ve0['max_relative_error'], '.3g')} at h = "
                f"{page.num(ve0['dt'], '.3g')} s) and scale with h²: halving h divides Verlet's by "
                f"{page.derived('a / b', '.3g', a=ve1['max_relative_error'], b=ve0['max_relative_error'])}"
                " at the same end time, the modified-energy offset of a second-order method, not "
                "a drift that would grow with t. What the criterion cannot decide over a motion "
                "that has not repeated, it does not call bounded; the table keeps its verdict.")

        def draw():
            fig, ax = plt.subplots(figsize=(7.0, 3.8))
            for m in ("symplectic-euler", "verlet", "velocity-verlet", "rk4", "implicit-euler-cg"):
                rs = [r for r in cloth["rows"].value if r["integrator"] == m and r["status"] == "ok"
                      and abs(r["omega_h"] - 0.5) < 1e-9]
                if not rs or not rs[0]["series"]:
                    continue
                ser = rs[0]["series"]
                st = method_style(m)
                ax.semilogy([p[0] for p in ser], [clean(abs(p[1])) for p in ser], lw=1,
                            color=st["color"], label=f"{m} ({rs[0]['behaviour']})")
            return finish(ax, "t [s]", "|E - E0| / peak kinetic energy [-]",
                          "undamped cloth, ω_max h = 0.5")

        s.figure("energy_cloth", draw, ["energy_cloth.json"])
    s.takeaway("On a motion that never repeats, \"bounded\" cannot be read off one run; the h² "
               "scaling at a fixed time is what marks the symplectic methods there.")

    # 6. Numerical damping.
    s = page.section(
        "Numerical damping of the implicit methods",
        claim="Unerwünschte Dämpfung durch das Integrationsverfahren selbst.")
    damp = []
    for ref in (spring, rot, cloth):
        if ref:
            damp += [r for r in ref["rows"] if r.value.get("damping_ratio") is not None
                     and r.value.get("damping_ratio_theory") is not None
                     and r.value["integrator"] in ("implicit-euler", "implicit-euler-cg", "baraff-witkin")]
    if damp:
        worst = max(damp, key=lambda r: abs(r.value["damping_ratio"] - r.value["damping_ratio_theory"]))
        big = max(damp, key=lambda r: r.value["omega_h"])
        s.text(
            "Implicit Euler multiplies an undamped mode of frequency ω by 1/(1 - i ω h) a step: "
            "the amplitude shrinks by 1/sqrt(1 + ω²h²), which is a damping ratio ζ = "
            "-ln|λ| / |ln λ| added by the method alone. Measured on each problem's fastest mode "
            "(a run started along it, the decay fitted): at ω h = "
            f"{page.num(big['omega_h'], '.2g')} {big.value['integrator']} on the "
            f"{big.value['problem']} adds ζ = {page.num(big['damping_ratio'], '.4g')} (theory "
            f"{page.num(big['damping_ratio_theory'], '.4g')}); the largest difference from "
            f"theory over all {len(damp)} runs is "
            f"{page.derived('abs(a - b)', '.2g', a=worst['damping_ratio'], b=worst['damping_ratio_theory'])}."
            " The notes' implicit-euler-cg and Baraff-Witkin take one linearized step and damp "
            "exactly as implicit Euler on these linear modes.")

        def draw():
            fig, ax = plt.subplots(figsize=(6.4, 3.8))
            w = np.logspace(-2.5, 0.5, 100)
            # zeta = -ln|lambda| / |ln lambda| of lambda = 1 / (1 - i w).
            zeta = [0.5 * math.log(1 + x * x) / abs(complex(-0.5 * math.log(1 + x * x), math.atan(x)))
                    for x in w]
            ax.loglog(w, zeta, "k-", lw=1, label="theory 1/sqrt(1 + ω²h²) a step")
            for m in ("implicit-euler", "implicit-euler-cg", "baraff-witkin"):
                rs = [r.value for r in damp if r.value["integrator"] == m]
                st = method_style(m, mfc="none", ls="none", ms=7)
                ax.loglog([r["omega_h"] for r in rs], [r["damping_ratio"] for r in rs],
                          label=f"{m}, measured", **st)
            return finish(ax, "ω h [-]", "numerical damping ratio ζ [-]")

        s.figure("energy_damping", draw,
                 ["energy_rotating-field.json", "energy_damped-spring.json", "energy_cloth.json"])
    s.takeaway("Implicit Euler's stability is bought with damping ζ ≈ ω h / 2 for small ω h, "
               "approaching 1 as ω h grows: the stiff modes are damped away.")

    # Appendix.
    for name, ref in (("rotating-field", rot), ("damped-spring", spring), ("cloth", cloth)):
        if not ref:
            page.appendix(name, "No data: this part failed.")
            continue
        rows = []
        for r in ref["rows"].value:
            ran = r["status"] not in ("n/a", "skipped")
            rows.append([r["integrator"], r["dt"] if ran else "-", r["t_end"] if ran else "-",
                         r["max_relative_error"], r["drift_rate"],
                         r["behaviour"] if ran else r["status"], r["damping_ratio"],
                         r["damping_ratio_theory"], r["reason"]])
        text = table(["integrator", "h [s]", "T [s]", "max |e|", "drift [1/s]", "behaviour",
                      "ζ measured", "ζ theory", "note"], rows)
        text += "\n" + table(["integrator", "expected order", "observed", "note"],
                             [[o["integrator"], o["expected"], o["observed"], o["note"]]
                              for o in ref["orders"].value])
        page.appendix(f"{name}: every run and the order of its energy error", text)
    return page


# ================================================================ cloth


def cloth_grid(c, i):
    """Positions of the n x n cloth at row i of a trajectory: (xs, ys, zs, n)."""
    particles = sum(1 for k in c if k.startswith("x") and k[1:].isdigit())
    return ([c[f"x{p}"][i] for p in range(particles)], [c[f"y{p}"][i] for p in range(particles)],
            [c[f"z{p}"][i] for p in range(particles)], math.isqrt(particles))


def draw_cloth(ax, c, i, color, sphere=None, box=((-0.1, 1.1), (-0.1, 1.1), (-1.2, 0.1))):
    """The structural springs of the cloth at row i in a 3D axis (particle (i, j) is i + n j),
    within box = (x, y, z) limits [m]."""
    xs, ys, zs, n = cloth_grid(c, i)
    for a in range(n):
        for line in (range(a * n, (a + 1) * n), range(a, n * n, n)):
            ax.plot([xs[p] for p in line], [ys[p] for p in line], [zs[p] for p in line], lw=0.6,
                    color=color)
    if sphere:
        cx, cy, cz, r = sphere
        u, w = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        ax.plot_wireframe(cx + r * np.cos(u) * np.sin(w), cy + r * np.sin(u) * np.sin(w),
                          cz + r * np.cos(w), lw=0.3, color="0.6")
    ax.set_xlim(*box[0])
    ax.set_ylim(*box[1])
    ax.set_zlim(*box[2])
    ax.tick_params(labelsize=5, pad=0)


def cloth_box(frames):
    """Axis limits [m] that hold the cloth in every (trajectory, row) of frames, and the
    default box (the flat cloth and a metre below it) at least."""
    lo, hi = [-0.1, -0.1, -1.2], [1.1, 1.1, 0.1]
    for c, i in frames:
        i = min(i, len(c["t"]) - 1)
        for axis, coords in enumerate(cloth_grid(c, i)[:3]):
            lo[axis] = min(lo[axis], min(coords) - 0.05)
            hi[axis] = max(hi[axis], max(coords) + 0.05)
    return tuple(zip(lo, hi))


def frames_figure(rows, picks, title):
    """Rows of cloth snapshots: rows = [(label, csv columns, color, sphere)], picks = rows of
    each trajectory to draw."""
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

    fig = plt.figure(figsize=(2.3 * len(picks), 2.4 * len(rows)))
    box = cloth_box([(c, i) for _, c, _, _ in rows for i in picks])
    for r, (label, c, color, sphere) in enumerate(rows):
        for k, i in enumerate(picks):
            i = min(i, len(c["t"]) - 1)
            ax = fig.add_subplot(len(rows), len(picks), r * len(picks) + k + 1, projection="3d")
            draw_cloth(ax, c, i, color, sphere, box)
            ax.set_title(f"{label}\nt = {c['t'][i]:.3g} s" if k == 0 else f"t = {c['t'][i]:.3g} s",
                         fontsize=7)
    fig.suptitle(f"{title} (x, y, z in m)", fontsize=9)
    return fig


def energy_curve(ax, c, label, **style):
    """|E(t) - E0| of a trajectory on a log axis [J]."""
    e0 = c["energy"][0]
    ax.semilogy(c["t"], [clean(abs(e - e0)) for e in c["energy"]], label=label, **style)


# The growth rate of |E - E0| (t, e: a trajectory's columns) where it lies in [0.1, 1e8] J.
GROWTH_RATE = ("slope([a for a, b in zip(t, e) if 0.1 < abs(b - e[0]) < 1e8], "
               "[log(abs(b - e[0])) for a, b in zip(t, e) if 0.1 < abs(b - e[0]) < 1e8])")

def in_growth_window(c):
    """How many samples of a trajectory GROWTH_RATE fits."""
    return sum(1 for e in c["energy"] if 0.1 < abs(e - c["energy"][0]) < 1e8)


# The slope of log violation against log sweeps over the rows with at least one sweep.
SWEEP_SLOPE = ("slope([log(r['iterations']) for r in x if r['iterations'] >= 1], "
               "[log(r['max_violation']) for r in x if r['iterations'] >= 1])")


def cloth_page(data):
    page = Page(data, "cloth.md", "Cloth",
                "The notes' cloth: a 10 x 10 grid of particles joined by structural, shear and "
                "bend springs with dampers, hanging from two corners under gravity, or falling "
                "onto a sphere. It is where the lecture's explicit and implicit integration meet "
                "stiff springs.")
    stab = data.json("stability_cloth.json")
    hang = data.json("cloth_hang_implicit-euler-cg.json")

    crow = quantity_rows(stab)
    q_damped, q_undamped = ("dt_max at ks_structural=10000, n=10, kd=1",
                            "dt_max at ks_structural=10000, n=10, kd=0")

    # 1. The explicit methods' steps.
    s = page.section(
        "Explicit integration needs steps of 1e-4 to 1e-3 s",
        claim="Nachteil: nur für sehr kleine Schrittweiten stabil. Typ.weise Δt = 10⁻⁴ .. 10⁻³ "
              "sec! ... Steife Federn funktionieren nicht gut.")
    page.lit("1e-4", "the notes' range of explicit steps")
    page.lit("1e-3", "the notes' range of explicit steps")
    runs = {m: data.json(f"cloth_undamped_{m}.json") for m in ("explicit-euler", "midpoint", "heun",
                                                               "symplectic-euler")}
    if stab and hang and all(runs.values()):
        par = hang["parameters"]
        rows = []
        for m in ("explicit-euler", "midpoint", "heun", "rk4", "symplectic-euler", "verlet",
                  "velocity-verlet"):
            d, u = crow(m, q_damped), crow(m, q_undamped)
            rows.append([m, d.value["measured"] if d else None, d.value["theory"] if d else None,
                         u.value["measured"] if u else None, u.value["theory"] if u else None])
        ee = runs["explicit-euler"]
        ee_csv, mid_csv = data.csv("cloth_undamped_explicit-euler.csv"), data.csv(
            "cloth_undamped_midpoint.csv")
        om = crow("symplectic-euler", q_undamped)["parameters"]["omega_max"]
        se_d = crow("symplectic-euler", q_damped)
        s.text(
            f"The default cloth: ks = {page.num(par['ks_structural'], 'g')}, "
            f"{page.num(par['ks_shear'], 'g')} and {page.num(par['ks_bend'], 'g')} N/m "
            f"(structural, shear, bend), kd = {page.num(par['kd'], 'g')} N s/m on every spring, "
            f"mass {page.num(par['mass'], 'g')} kg; its fastest mode has ω_max = "
            f"{page.num(om, '.4g')} rad/s. The largest stable steps, by bisection on 1-s runs "
            "(table), lie around the notes' range 1e-4 to 1e-3 s: with the dampers from "
            f"{page.num(crow('explicit-euler', q_damped)['measured'], '.2g')} s (explicit Euler) "
            f"to {page.num(crow('rk4', q_damped)['measured'], '.2g')} s (RK4), symplectic Euler "
            f"{page.num(se_d['measured'], '.2g')} s. Without dampers explicit "
            "Euler, midpoint and Heun have none at all: the undamped cloth's eigenvalues ±i ω "
            "lie on the imaginary axis, where |R| > 1 for these methods at every h > 0. At h = "
            f"{page.num(ee['dt'], 'g')} s, inside the notes' range, explicit Euler's energy grows "
            f"until the run diverges at t = {page.num(ee['diverged_at']['t'], '.3g')} s; its fastest "
            "mode gains the factor 1 + (ω h)² in energy a step, a rate of ln(1 + (ω_max h)²) / h = "
            f"{page.derived('log(1 + (w * h) ** 2) / h', '.3g', w=om, h=ee['dt'])} /s; measured "
            f"(the slope of ln |E - E0| where it lies between {page.lit('0.1', 'the fit window [J]')}"
            f" and {page.lit('1e8', 'the fit window [J]')} J): "
            f"{page.derived(GROWTH_RATE, '.3g', t=ee_csv['t'], e=ee_csv['energy'])} /s. The "
            "midpoint rule and Heun gain only 1 + (ω h)⁴/4 a step, "
            f"{page.derived('log(1 + (w * h) ** 4 / 4) / h', '.3g', w=om, h=ee['dt'])} /s for "
            "the fastest mode: their growth takes a second to show, then it is the same "
            "explosion" + (
                f"; measured {page.derived(GROWTH_RATE, '.3g', t=mid_csv['t'], e=mid_csv['energy'])}"
                " /s, the rate of a mode at "
                f"{page.derived(GROWTH_RATE.join(['(', ' / log(1 + (w * h) ** 4 / 4) * h) ** 0.25']), '.2g', t=mid_csv['t'], e=mid_csv['energy'], w=om, h=ee['dt'])}"
                " ω_max (the rate goes as ω⁴): the top of the spectrum of the moving cloth, not "
                "quite the fastest mode of the flat one"
                if in_growth_window(mid_csv.value) >= 3 else
                f" (this run, to t = {page.num(runs['midpoint']['t_end'], 'g')} s, ends before it)")
            + ". Symplectic Euler, stable on the imaginary axis up to ω h = 2, keeps its error "
            "bounded.")

        def draw():
            fig, ax = plt.subplots(figsize=(7.0, 3.8))
            for m, run in runs.items():
                c = data.csv(f"cloth_undamped_{m}.csv")
                st = method_style(m)
                status = ("diverged" if run.value["status"] == "diverged" else
                          f"|ΔE| {abs(c.value['energy'][-1] - c.value['energy'][0]):.2g} J at the end")
                energy_curve(ax, c.value, f"{m} ({status})", color=st["color"], lw=1.2)
            ax.set_ylim(1e-9, 1e4)
            return finish(ax, "t [s]", "|E - E0| [J]",
                          f"undamped cloth, h = {runs['explicit-euler'].value['dt']:g} s")

        s.figure("cloth_undamped", draw, [f"cloth_undamped_{m}.csv" for m in runs]
                 + ["stability_cloth.json"])
        s.table(["integrator", "h_max, kd = 1 [s]", "predicted [s]", "h_max, kd = 0 [s]",
                 "predicted [s]"], rows)
    s.takeaway("The notes' 1e-4 to 1e-3 s is the cloth's stable range for the explicit methods; "
               "without dampers explicit Euler and the midpoint rule have no stable step at all.")

    # 2. The blow-up as it happens.
    s = page.section(
        "Past the limit: the cloth blows up",
        claim="Bei größeren Schrittweiten wird zusätzliche Energie im System erzeugt, und "
              "schließlich explodiert es.")
    blow, blow_run = data.csv("cloth_blowup.csv"), data.json("cloth_blowup.json")
    if blow and blow_run and stab:
        c = blow.value
        de = [abs(e - c["energy"][0]) for e in c["energy"]]
        first = next((i for i in range(2, len(de)) if de[i - 1] > 0 and de[i] > 10 * de[i - 1]),
                     len(de) - 3)
        picks = [max(0, first - 2 + k) for k in range(5)]
        se_d = crow("symplectic-euler", q_damped)
        s.text(
            f"Symplectic Euler at h = {page.num(blow_run['dt'], 'g')} s, "
            f"{page.derived('h / m', '.3g', h=blow_run['dt'], m=se_d['measured'])} times its limit "
            f"{page.num(se_d['measured'], '.2g')} s with the dampers. Every step is recorded. For "
            "the first steps the cloth falls as it should; then the fastest mode, amplified "
            "every step, takes over: the energy error jumps tenfold within one step at t = "
            f"{page.num(blow['t'][first], '.3g')} s. The frames colour each "
            "particle by its speed (log scale): the growth starts as a fast vibration of a few "
            "particles, millimetres in position and metres per second in speed, long before the "
            "shape shows anything, and spreads over the sheet within a few steps. The run "
            f"stops at step {page.num(blow_run['diverged_at']['step'], 'd')} (t = "
            f"{page.num(blow_run['diverged_at']['t'], '.3g')} s), when the state exceeds 1e10.")
        page.lit("1e10", "the driver's blow-up threshold, a setting of the study")

        def draw():
            import matplotlib.colors as mcolors

            fig = plt.figure(figsize=(13, 3.0))
            grid = fig.add_gridspec(1, 6, width_ratios=[1, 1, 1, 1, 1, 1.9], wspace=0.35)
            n_particles = sum(1 for k in c if k.startswith("x") and k[1:].isdigit())
            speeds = [[math.sqrt(c[f"vx{p}"][i] ** 2 + c[f"vy{p}"][i] ** 2 + c[f"vz{p}"][i] ** 2)
                       for p in range(n_particles)] for i in picks]
            norm = mcolors.LogNorm(vmin=1e-3, vmax=max(1e-2, max(max(v) for v in speeds)))
            for k, i in enumerate(picks):
                ax = fig.add_subplot(grid[0, k])
                xs, ys, _, n = cloth_grid(c, i)
                for a in range(n):
                    for line in (range(a * n, (a + 1) * n), range(a, n * n, n)):
                        ax.plot([xs[p] for p in line], [ys[p] for p in line], lw=0.4, color="0.6")
                sc = ax.scatter(xs, ys, c=[max(v, 1e-3) for v in speeds[k]], s=9, cmap="inferno",
                                norm=norm)
                ax.set_xlim(-0.1, 1.1)
                ax.set_ylim(-0.1, 1.1)
                ax.set_aspect("equal")
                ax.set_title(f"t = {c['t'][i]:.3g} s", fontsize=8)
                ax.tick_params(labelsize=6)
                ax.set_xlabel("x [m]", fontsize=7)
            fig.colorbar(sc, ax=fig.axes, location="left", shrink=0.8, pad=0.06,
                         label="speed [m/s]")
            ax = fig.add_axes([0.80, 0.15, 0.18, 0.7])
            ax.semilogy(c["t"], [clean(v) for v in de], "o-", ms=3,
                        **{k: v for k, v in method_style("symplectic-euler").items() if k != "marker"})
            for i in picks:
                ax.axvline(c["t"][i], color="0.7", lw=0.6)
            ax.set_xlabel("t [s]")
            ax.set_ylabel("|E - E0| [J]")
            ax.set_title("energy error (frames: grey lines)", fontsize=8)
            ax.grid(True, which="both", alpha=0.3)
            return fig

        s.figure("cloth_blowup", draw, ["cloth_blowup.csv", "stability_cloth.json"])
    s.takeaway("An explicit method past its limit does not drift off slowly: the fastest mode "
               "grows by a fixed factor every step, and the cloth is gone within a few steps.")

    # 3. Constraints.
    cons = data.json("cloth_constraints.json")
    s = page.section(
        "Constraints with Verlet: several constraints on one mass",
        claim="Großer Vorteil gegenüber Euler & Runge-Kutta: man kann sehr leicht Constraints "
              "behandeln ... Problem, falls mehrere Constraints denselben Massepunkt "
              "einschränken sollen: verwende Constraint-Algorithmen.")
    if cons and cons["constraints"]["rows"].value:
        rs = cons["constraints"]["rows"]
        zero, one = rs.find(iterations=0), rs.find(iterations=1)
        fits = [r for r in rs.value if r["iterations"] >= 1 and r["max_violation"]]
        s.text(
            "verlet-constrained with rigid structural links: after each Verlet step every link "
            "is moved back to its rest length as in the notes, both ends along the link by half "
            "the error (weighted by inverse mass, so pinned particles stay), which restores a "
            "single link exactly. On the cloth a particle has up to four structural links, and restoring "
            "one moves the particle off the others: one sweep over all links leaves a "
            f"violation of {page.num(one['max_violation'], '.3g')} (largest over the run, "
            "relative to the rest length), where plain Verlet without projection (0 sweeps, the "
            f"links only the springs) stretches them by {page.num(zero['max_violation'], '.3g')}"
            ". Repeating the sweep (Gauss-Seidel, Jakobsen) reduces it, but slowly: the fitted "
            "slope of log violation against log sweeps is "
            f"{page.derived(SWEEP_SLOPE, '.2f', x=rs)}"
            f" over {len(fits)} sweep counts. A sweep corrects each link locally; an error spread "
            "over many links along the sheet (the cloth sagging as a whole) travels one link "
            "per sweep, so a 10-particle side needs of the order of ten sweeps per step to "
            "relax it, and the dynamics add a new error every step.")

        def draw():
            fig, ax = plt.subplots(figsize=(6.0, 3.8))
            r1 = [r for r in rs.value if r["iterations"] >= 1]
            st = method_style("verlet-constrained")
            ax.loglog([r["iterations"] for r in r1], [r["max_violation"] for r in r1], ms=6,
                      label="max over the run", **st)
            ax.loglog([r["iterations"] for r in r1], [r["final_violation"] for r in r1], ls="--",
                      ms=6, mfc="none", label="at the end", **st)
            ax.axhline(zero.value["max_violation"], color="k", ls=":", lw=1,
                       label="0 sweeps: plain Verlet (max)")
            return finish(ax, "projection sweeps per step [-]", "link violation |L - l0| / l0 [-]",
                          "cloth 10 x 10, rigid structural links")

        s.figure("cloth_constraints", draw, ["cloth_constraints.json"])
    s.takeaway("One projection satisfies one constraint exactly; constraints that share a mass "
               "need iterations, and the error falls slowly with their number.")

    # 4. An obstacle.
    falls = {m: (data.csv(f"cloth_fall_{m}.csv"), data.json(f"cloth_fall_{m}.json"))
             for m in ("velocity-verlet", "verlet-constrained", "implicit-euler-cg")}
    s = page.section(
        "An obstacle: penalty force or projection",
        claim="Constraint = Einschränkung der Position ... Ein Massenpunkt darf nicht in ein "
              "Hindernis eindringen.")
    if all(c and j for c, j in falls.values()):
        pen = {m: j for m, (c, j) in falls.items()}
        s.text(
            "The cloth falls onto a sphere. With a penalty force (a stiff spring pushing a "
            "particle out in proportion to its depth) the particles sink in a little: velocity "
            f"Verlet, deepest penetration {page.derived('d * 1000', '.3g', d=pen['velocity-verlet']['max_penetration'])}"
            " mm; implicit Euler with CG at a four times larger step "
            f"{page.derived('d * 1000', '.3g', d=pen['implicit-euler-cg']['max_penetration'])} mm. "
            "Verlet with projection puts every particle back on the surface after each step: "
            f"{page.derived('d * 1000', '.3g', d=pen['verlet-constrained']['max_penetration'])} mm.")

        def draw():
            rows = []
            for m, (c, j) in falls.items():
                p = j.value["parameters"]
                sphere = (p["sphere_x"], p["sphere_y"], p["sphere_z"], p["sphere_radius"])
                rows.append((f"{m}, h = {j.value['dt']:g} s", c.value, method_style(m)["color"], sphere))
            count = len(rows[0][1]["t"])
            picks = sorted({round(k * (count - 1) / 4) for k in range(5)})
            return frames_figure(rows, picks, "falling onto a sphere")

        s.figure("cloth_fall", draw, [f"cloth_fall_{m}.csv" for m in falls])
    s.takeaway("A penalty force lets the obstacle be entered by a little; a projection keeps "
               "the particles exactly outside, at no extra cost in stability.")

    # 5. Implicit Euler at a large step.
    s = page.section(
        "Implicit Euler: stable at h = 1e-2",
        claim="Implizite Integration: + Unconditionally stable, + Steife Federn werden besser "
              "handhabbar, + Globaler Solver: Kräfte werden schon bei einem Simulationsschritt "
              "durch das ganze System propagiert.")
    big = {m: (data.csv(f"cloth_hang_{m}.csv"), data.json(f"cloth_hang_{m}.json"))
           for m in ("symplectic-euler", "implicit-euler-cg", "baraff-witkin")}
    if stab and all(c and j for c, j in big.values()):
        cgj = big["implicit-euler-cg"][1]
        se_d = crow("symplectic-euler", q_damped)
        page.lit("1e-2", "the step of the implicit runs (their command says --dt 0.01)")
        s.text(
            f"The hanging cloth at h = {page.num(cgj['dt'], 'g')} s: implicit Euler with CG and "
            "Baraff-Witkin run stably to the end "
            f"(\"{cgj.value['status']}\", \"{big['baraff-witkin'][1].value['status']}\"), at "
            f"{page.derived('h / m', '.3g', h=cgj['dt'], m=se_d['measured'])} times the step "
            f"{page.num(se_d['measured'], '.2g')} s at which symplectic Euler diverges with the "
            "same dampers, and beside it symplectic Euler at "
            f"{page.num(big['symplectic-euler'][1]['dt'], 'g')} s. Each implicit step solves "
            "one linear system for all particles: "
            f"{page.derived('i / n', '.3g', i=cgj['linear_iterations'], n=cgj['steps'])} CG "
            "iterations a step on average.")

        def draw():
            rows = [(f"{m}, h = {j.value['dt']:g} s", c.value, method_style(m)["color"], None)
                    for m, (c, j) in big.items()]
            return frames_figure(rows, [0, 1, 2, 3, 4], "the hanging cloth, default dampers")

        s.figure("cloth_hang", draw, [f"cloth_hang_{m}.csv" for m in big] + ["stability_cloth.json"])
    s.takeaway("The implicit step is stable at steps the explicit methods cannot take; whether "
               "it pays depends on the linear solves, which the last section counts.")

    # 6. Numerical damping on the cloth.
    damping = [("symplectic-euler", "0.0005"), ("implicit-euler-cg", "0.001"),
               ("implicit-euler-cg", "0.01")]
    dcsv = {k: data.csv(f"cloth_damping_{k[0]}_{k[1]}.csv") for k in damping}
    djs = {k: data.json(f"cloth_damping_{k[0]}_{k[1]}.json") for k in damping}
    s = page.section("The price: implicit Euler damps the cloth",
                     claim="- Unerwünschte Dämpfung durch das Integrationsverfahren selbst.")
    if stab and all(dcsv.values()) and all(djs.values()):
        om = crow("symplectic-euler", q_undamped)["parameters"]["omega_max"]
        big_run, sym = djs[("implicit-euler-cg", "0.01")], djs[("symplectic-euler", "0.0005")]
        small_run = djs[("implicit-euler-cg", "0.001")]
        s.text(
            "The cloth without dampers (kd = 0), so that every loss of energy is the method's. At "
            f"h = {page.num(big_run['dt'], 'g')} s the fastest mode has ω_max h = "
            f"{page.derived('w * h', '.3g', w=om, h=big_run['dt'])} and implicit Euler multiplies "
            "its amplitude by 1/sqrt(1 + (ω h)²) = "
            f"{page.derived('1 / sqrt(1 + (w * h) ** 2)', '.2g', w=om, h=big_run['dt'])} a step: "
            "the ripples are gone after a step or two, and the slow swing loses energy too. At "
            f"the end (t = {page.num(big_run['t_end'], 'g')} s) its energy has fallen by "
            f"{page.derived('abs(e)', '.3g', e=big_run['energy']['final'])} J, at h = "
            f"{page.num(small_run['dt'], 'g')} s by "
            f"{page.derived('abs(e)', '.3g', e=small_run['energy']['final'])} J, while symplectic "
            f"Euler at {page.num(sym['dt'], 'g')} s ends "
            f"{page.derived('abs(e)', '.3g', e=sym['energy']['final'])} J from where it started: the "
            "cloth is still moving. The frames are the last state of each run.")

        def draw():
            from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

            fig = plt.figure(figsize=(13, 3.4))
            grid = fig.add_gridspec(1, 4, width_ratios=[1.7, 1, 1, 1])
            ax = fig.add_subplot(grid[0, 0])
            shades = {"0.001": "#7f7f7f", "0.01": "#000000", "0.0005": None}
            for k in damping:
                c = dcsv[k].value
                st = method_style(k[0])
                color = shades[k[1]] or st["color"]
                ax.plot(c["t"], [e - c["energy"][0] for e in c["energy"]], color=color, lw=1.2,
                        label=f"{k[0]}, h = {k[1]} s")
            ax.set_xlabel("t [s]")
            ax.set_ylabel("E - E0 [J]")
            ax.set_title("undamped cloth (kd = 0)", fontsize=8)
            ax.legend(fontsize=7, loc="lower left")
            ax.grid(True, alpha=0.3)
            box = cloth_box([(dcsv[k].value, len(dcsv[k].value["t"]) - 1) for k in damping])
            for slot, k in enumerate(damping):
                c = dcsv[k].value
                a3 = fig.add_subplot(grid[0, slot + 1], projection="3d")
                color = shades[k[1]] or method_style(k[0])["color"]
                draw_cloth(a3, c, len(c["t"]) - 1, color, box=box)
                a3.set_title(f"{k[0]}, h = {k[1]} s\nt = {c['t'][-1]:.3g} s (x, y, z in m)",
                             fontsize=7)
            return fig

        s.figure("cloth_damping", draw,
                 [f"cloth_damping_{m}_{h}.csv" for m, h in damping] + ["stability_cloth.json"])
    s.takeaway("Large implicit steps are stable because they damp: at ω h = 20 the stiff modes "
               "vanish in a step, and the visible motion loses energy as well.")

    # 7. CG iterations.
    s = page.section(
        "A linear system every step: CG iterations against h and ks",
        claim="Löse dieses LGS mittels einer iterativen Methode, denn: A ändert sich in jedem "
              "Frame ... Große Schrittweiten nötig, da ein Schritt sehr teuer (und in Wahrheit "
              "schon aus vielen Einzelschritten besteht).")
    cg_files = ([f"cloth_cg_h{h}.json" for h in ("0.002", "0.01", "0.05")]
                + [f"cloth_cg_ks{k}.json" for k in ("1000", "30000")])
    ind_files = [f"cloth_cg_indefinite_h{h}.json" for h in ("0.01", "0.05")]
    cgs = {f: data.json(f) for f in cg_files + ind_files}
    if stab and all(cgs.values()):
        omega = {r["parameters"]["ks_structural"]: r["parameters"]["omega_max"]
                 for r in stab["rows"].value if r["integrator"] == "symplectic-euler"
                 and r["quantity"].endswith(", n=10, kd=0")}
        om_ref = {10000: crow("symplectic-euler", q_undamped)}
        tol = cgs[cg_files[0]]["options"]["cg_tol"]

        def point(f):
            """(omega_max h, CG iterations a step) of a run; None without the stiffness's
            omega_max in the stability study."""
            j = cgs[f].value
            w = omega.get(j["parameters"]["ks_structural"])
            return None if w is None else (j["dt"] * w, j["linear_iterations"] / max(1, j["steps_done"]))

        h01, h05 = cgs["cloth_cg_h0.01.json"], cgs["cloth_cg_h0.05.json"]
        i01, i05 = cgs["cloth_cg_indefinite_h0.01.json"], cgs["cloth_cg_indefinite_h0.05.json"]
        s.text(
            "Each step of implicit-euler-cg solves (M - h² K) dv = h (f + h K v) by "
            "Jacobi-preconditioned CG to |r| < "
            f"{page.num(tol, 'g')} |b|. With equal masses the preconditioned matrix has the "
            "eigenvalues 1 + h² ω_i², so its condition number is κ = 1 + (h ω_max)² and CG needs "
            "at most about sqrt(κ)/2 ln(2/tol) iterations: the cost of a step grows with h ω_max, "
            "that is with h and with sqrt(ks). Measured on the undamped cloth over "
            f"{page.num(h01['t_end'], 'g')} s: at h = "
            f"{page.num(h01['dt'], 'g')} s "
            f"{page.derived('i / n', '.3g', i=h01['linear_iterations'], n=h01['steps_done'])} "
            f"iterations a step (ω_max h = "
            f"{page.derived('w * h', '.3g', w=om_ref[10000]['parameters']['omega_max'], h=h01['dt'])}"
            f"), at h = {page.num(h05['dt'], 'g')} s "
            f"{page.derived('i / n', '.3g', i=h05['linear_iterations'], n=h05['steps_done'])}. "
            "Points of a different ks lie near the same curve of h ω_max, as the bound says; far "
            "above ω_max h of 10 the count grows more slowly than the bound, since CG on this "
            "finite system converges in at most as many iterations as the matrix has distinct "
            "eigenvalue clusters. Still: a step five times longer costs "
            f"{page.derived('(a / n) / (b / m)', '.2g', a=h05['linear_iterations'], n=h05['steps_done'], b=h01['linear_iterations'], m=h01['steps_done'])}"
            " times the iterations.")
        s.text(
            "The definiteness fix. CG needs A = M - h² K positive definite. The notes' K "
            "includes, for a compressed spring, a transverse term of the wrong sign "
            "(ks (1 - l0/L) < 0), and h² times it can outweigh M. `definite=true` (the default) "
            "drops that term. On the hanging cloth at h = "
            f"{page.num(i01['dt'], 'g')} s the notes' K is still definite and the two agree "
            f"({page.derived('i / n', '.4g', i=i01['linear_iterations'], n=i01['steps_done'])} "
            "against "
            f"{page.derived('i / n', '.4g', i=h01['linear_iterations'], n=h01['steps_done'])} "
            f"iterations a step); at h = {page.num(i05['dt'], 'g')} s it is not, and CG stops "
            f"at step {page.derived('n + 1', 'd', n=i05['steps_done'])}: "
            f"\"{page.quote(i05['message'])}\". With the fix the same run completes.")

        def draw():
            fig, ax = plt.subplots(figsize=(6.4, 4.0))
            w = np.logspace(0, 2.2, 100)
            ax.loglog(w, 0.5 * np.sqrt(1 + w * w) * math.log(2 / tol.value), "k--", lw=1,
                      label="bound sqrt(κ)/2 ln(2/tol)")
            pts_h = [p for p in map(point, cg_files[:3]) if p]
            ax.loglog([p[0] for p in pts_h], [p[1] for p in pts_h], ms=7, ls="-",
                      label="h = 0.002, 0.01, 0.05 s (ks = 1e4)",
                      **method_style("implicit-euler-cg"))
            pts_k = [p for p in map(point, cg_files[3:]) if p]
            ax.loglog([p[0] for p in pts_k], [p[1] for p in pts_k], "s", ms=8, mfc="none",
                      color="#1f77b4", label="ks = 1e3, 3e4 N/m (h = 0.01 s)")
            for f in ind_files:
                j = cgs[f].value
                x, y = point(f) or (float("nan"), float("nan"))
                ok = j["status"] == "ok"
                if not ok:  # drawn on the definite run of the same h: that step count never came
                    same = [p for p in pts_h if abs(p[0] - x) < 1e-9 * x]
                    y = same[0][1] if same else y
                ax.loglog([x], [y], "o" if ok else "X", ms=10, mfc="none", color="#d62728",
                          label=f"definite=false, h = {j['dt']:g} s: "
                                + ("the same" if ok else f"CG fails at step {j['steps_done'] + 1}"))
            return finish(ax, "ω_max h [-]", "CG iterations per step [-]",
                          "implicit-euler-cg on the undamped cloth")

        s.figure("cloth_cg", draw, cg_files + ind_files + ["stability_cloth.json"])
    s.takeaway("An implicit step costs a solve whose iterations grow with h ω_max: large steps "
               "are stable, but not free; and CG needs the definite K.")

    # Appendix: every cloth run.
    rows = []
    for job in data.jobs:
        if job["part"] != "cloth" or not job["output"].endswith(".json"):
            continue
        j = data.json(job["output"])
        if not j or "status" not in j.value:
            continue
        j = j.value
        rows.append([job["output"][:-5], j["integrator"], j["dt"], j["t_end"], j["status"],
                     (j.get("diverged_at") or {}).get("step"), j["rhs_evals"],
                     j["linear_iterations"], j.get("max_penetration"), j.get("message", "")])
    page.appendix("Every cloth run", table(["run", "integrator", "h [s]", "T [s]", "status",
                                            "diverged at step", "force evaluations",
                                            "CG iterations", "deepest penetration [m]", "message"],
                                           rows))
    if cons:
        page.appendix("Constraint relaxation", cons["constraints"]["note"].value + "\n\n" + table(
            ["sweeps", "max violation", "final violation", "status"],
            [[r["iterations"], r["max_violation"], r["final_violation"], r["status"]]
             for r in cons["constraints"]["rows"].value]))
    return page


# ================================================================ index


def index_page(data, pages):
    meta = data.json("meta.json")
    meta = meta.value if meta else {}
    text = GENERATED + "# odestudy reports\n\n"
    text += ("A companion to the lecture on mass-spring systems: for each of its claims a "
             "paragraph, a figure made from our own runs, the numbers beside theory, and the "
             "`odestudy ...` command that reproduces it (run it from the build, "
             "`build/release/app/odestudy`; it writes its data where it runs). Every number and "
             "figure was measured in one run of `odestudy report`"
             + (" --quick" if meta.get("quick") else "") + "; the data (JSON and CSV, the "
             "schema of `odestudy convergence|stability|energy|run --json`) are in [data/](data/), "
             "and `/usr/bin/python3 reports/render.py reports` redraws the pages from them.\n\n")
    text += "## The lecture, in its order\n\n"
    for page in pages:
        text += f"- [{page.title}]({page.name})\n"
        for i, s in enumerate(page.sections, 1):
            text += f"  {i}. {s.title}\n"
    if os.path.exists(os.path.join(data.root, "performance.md")):
        text += "- [Performance](performance.md) (from `scripts/bench.sh`)\n"
    text += "\n## Run\n\n"
    text += table(["", ""], [["date", meta.get("date")], ["machine", meta.get("machine")],
                             ["cpu", meta.get("cpu")], ["cores", meta.get("cores")],
                             ["compiler", meta.get("compiler")]]
                  + [[k, v] for k, v in (meta.get("versions") or {}).items()])
    if meta.get("failed_parts"):
        text += ("\n**Failed parts (their previous data is kept):** "
                 + "; ".join(meta["failed_parts"]) + "\n")
    if not HAVE_MPL:
        text += "\nFigures were not drawn: install python3-matplotlib.\n"
    return text


def prune_figures(root, pages):
    """Removes the figures no page draws any more (plot_performance.py's are its own)."""
    drawn = {os.path.splitext(os.path.basename(f["figure"]))[0]
             for p in pages for f in p.figures if f["figure"]}
    folder = os.path.join(root, "figures")
    for name in os.listdir(folder):
        stem, ext = os.path.splitext(name)
        if ext in (".png", ".svg") and stem not in drawn and not stem.startswith("performance_"):
            os.remove(os.path.join(folder, name))


def build_page(make, root):
    """One page, in a process of its own: writes it, its numbers and its figures, and returns
    what the index and the pruning need of it (name, title, section titles, figures), or the
    error."""
    try:
        page = make(Data(root))
        page.write()
        sections = [SimpleNamespace(title=s.title) for s in page.sections]
        return SimpleNamespace(name=page.name, title=page.title, sections=sections,
                               figures=page.figures), None
    except Exception as e:  # one broken page must not take the others down
        import traceback

        traceback.print_exc()
        return None, f"{make.__name__}: {e!r}"


def main():
    if len(sys.argv) != 2:
        print("usage: render.py DIR", file=sys.stderr)
        return 2
    root = sys.argv[1]
    makers = (convergence_page, stability_page, energy_page, cloth_page, softbody_page,
              collisions_page)
    # The pages share nothing but the data they read: each is drawn in a process of its own, as
    # many at a time as there are processors to run them (the figures take nearly all of the
    # time, the cloth page's about half, so it starts first). The files are those of one
    # process drawing them all.
    workers = min(len(makers), len(os.sched_getaffinity(0)))
    if workers > 1:
        order = [makers.index(cloth_page)] + [i for i, m in enumerate(makers) if m != cloth_page]
        # "spawn", not "fork": a forked worker inherits the parent's locks in whatever state its
        # threads left them (matplotlib's font cache, the pool's own handler threads), and hung
        # now and then on one of them.
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            done = pool.starmap(build_page, [(makers[i], root) for i in order], chunksize=1)
        results = [done[order.index(i)] for i in range(len(makers))]
    else:
        results = [build_page(make, root) for make in makers]
    built = [page for page, _ in results if page is not None]
    failed = [error for _, error in results if error is not None]
    data = Data(root)
    atomic_write(os.path.join(data.root, "README.md"), index_page(data, built))
    if not failed:
        prune_figures(data.root, built)
    for f in failed:
        print(f"render.py: page {f}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
