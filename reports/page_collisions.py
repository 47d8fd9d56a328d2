"""The collisions page: the notes' "inkonsistent / konsistent" picture made from our own run
(one state of a sphere dropped onto a thin soft slab, both penalty responses evaluated on it,
cut through the sphere), and the measurements of `odestudy collide` (naive against consistent
on its scenes: depth error, direction flips, tunnelled points, force jump, energy gain, CVODE's
rejected steps), each number read from the data.

The data are the report's collisions part (app/report_jobs.cpp, collisions_jobs): `odestudy
collide --quick --json --cut collide_cut.json` (the full report: every scene; --quick: the
pressed block's rows, and the cut, which runs the slab).
"""
from pagekit import HAVE_MPL, Page, fmt

if HAVE_MPL:
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D

RESPONSES = [("naive", "naive: the nearest point of the slab's surface"),
             ("consistent", "consistent: Heidelberger, Teschner, Gross 2004")]
# The sphere's points among a cut's points.
SPHERE_POINTS = "sum(1 for p in pts if p['body'] == 'sphere')"
UP, DOWN, ZERO, SLAB_POINT = "#1f77b4", "#d62728", "#2ca02c", "0.45"


def gains(row):
    return ", ".join(fmt(g["gain"], ".3g") for g in row["energy_gain_per_bounce"])


def collisions_page(data):
    page = Page(data, "collisions.md", "Collisions between soft bodies",
                "Two tet meshes that meet: the spatial hash of Teschner et al. 2003 and the exact "
                "tet tests find which vertices of one body lie inside the other, and a penalty "
                "force k_contact d r pushes each of them out. The notes' question is which depth "
                "d and direction r: the nearest point of the other body's surface (the naive "
                "answer), or the depth carried in from the edges that cross the surface (the "
                "consistent penalty forces of Heidelberger, Teschner and Gross 2004).")
    j = data.json("collide.json")
    cut = data.json("collide_cut.json")
    rows = j["rows"] if j else None

    def row(scene, method):
        return rows.find(scene=scene, method=method) if rows else None

    # 1. The picture.
    s = page.section(
        "One state, two force fields",
        claim="Naiver Ansatz: Berechne für jeden eingedrungenen Massepunkt von P die kleinste "
              "Distanz zur Oberfläche von Q — Kraft (Betrag + Richtung). Problem: unplausible "
              "Kräfte, \"Durchtunneln\". ... inkonsistent — konsistent")
    if cut:
        par = cut["parameters"]
        signs = cut["force_signs"]
        naive_both = signs["naive"]["up"].value > 0 and signs["naive"]["down"].value > 0
        consistent_one = signs["consistent"]["down"].value == 0
        s.text(
            f"A sphere of radius {page.quote(par['radius'])} m falls at "
            f"{page.quote(par['speed'])} m/s onto a slab {page.num(cut['thickness'], 'g')} m "
            f"thick, its rim pinned (mesh spacing {page.quote(par['spacing'])} m, k_contact = "
            f"{page.num(cut['k_contact'], 'g')} N/m, undamped), integrated with velocity Verlet "
            f"at h = {page.num(cut['dt'], '.3g')} s and the {page.quote(cut['run'])} response. "
            "The state drawn is that of the run's deepest penetration: step "
            f"{page.num(cut['step'], 'd')}, t = {page.num(cut['t'], '.3g')} s, where a sphere "
            f"vertex in contact lies {page.num(cut['depth_below_top'], '.3g')} m below the "
            "slab's deformed top (its midsurface plus half the thickness)."
            + (" The consistent run's: a state that response itself reaches (in the naive run "
               "the naive force has already pulled the sphere into the slab)."
               if cut["run"].value == "consistent" else "")
            + " On that one state both "
            "responses are evaluated (the contact module's `contacts_at`; the detection is the "
            "same for both), and the figure cuts it with the plane y = "
            f"{page.num(cut['plane_y'], '.3g')} m through the sphere's centre: the polygons are "
            "the tets the plane crosses, the arrows the forces on the penetrating vertices within "
            f"half a cell ({page.num(cut['half_width'], 'g')} m) of it, to the same scale in "
            "both panels. Of the sphere's "
            f"{page.derived(SPHERE_POINTS, 'd', pts=cut['points'])}"
            " points there, the naive force pushes "
            f"{page.num(signs['naive']['up'], 'd')} up and {page.num(signs['naive']['down'], 'd')} "
            f"down, the consistent one {page.num(signs['consistent']['up'], 'd')} up and "
            f"{page.num(signs['consistent']['down'], 'd')} down."
            + (" The naive force pushes some of the sphere's points down, into the slab, where "
               "the nearest point of its surface is below them; the consistent one pushes none "
               "down: its depth and direction come from the sphere's edges that cross the "
               "slab's surface, where the sphere entered." if naive_both and consistent_one
               else ""))

        def draw():
            pts = cut["points"].value
            forces = [np.array(p[k]["force"]) for p in pts for k, _ in RESPONSES if p[k]]
            f_max = max((np.hypot(f[0], f[2]) for f in forces), default=0.0)
            sphere_polys = cut["polygons"]["sphere"].value
            xs = [q[0] for poly in sphere_polys for q in poly]
            zs = [q[1] for poly in sphere_polys for q in poly]
            spacing = float(par["spacing"].value)
            x0, x1 = min(xs) - 2 * spacing, max(xs) + 2 * spacing
            z_mid, thick = cut["midplane_z"].value, cut["thickness"].value
            z0, z1 = z_mid - 0.5 * thick - 1.5 * spacing, max(zs) + spacing
            # The longest arrow 1.5 cells long, in both panels.
            scale = f_max / (1.5 * spacing) if f_max > 0 else 1.0
            fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.0), sharex=True, sharey=True)
            for ax, (key, title) in zip(axes, RESPONSES):
                ax.add_collection(PolyCollection(cut["polygons"]["slab"].value, facecolor="#fdd0a2",
                                                 edgecolor="#a6611a", linewidths=0.4, alpha=0.8))
                ax.add_collection(PolyCollection(sphere_polys, facecolor="#c6dbef",
                                                 edgecolor="#2b6ca3", linewidths=0.4, alpha=0.6))
                ax.axhline(z_mid, color="black", ls=":", lw=1.0)
                m = np.array(cut["midsurface"].value)
                if len(m):
                    ax.plot(m[:, 0], m[:, 1], color="black", ls="--", lw=1.0)
                for body, colour in (("sphere", None), ("slab", SLAB_POINT)):
                    sel = [p for p in pts if p["body"] == body and p[key] and p[key]["resolved"]]
                    if not sel:
                        continue
                    x = np.array([p["position"][0] for p in sel])
                    z = np.array([p["position"][2] for p in sel])
                    u = np.array([p[key]["force"][0] for p in sel])
                    w = np.array([p[key]["force"][2] for p in sel])
                    c = [colour or (UP if wk > 0 else DOWN if wk < 0 else ZERO) for wk in w]
                    ax.scatter(x, z, s=10, color=c, zorder=3)
                    ax.quiver(x, z, u, w, color=c, angles="xy", scale_units="xy", scale=scale,
                              width=0.004, headwidth=3.5, headlength=4, zorder=4)
                unresolved = [p for p in pts if p[key] and not p[key]["resolved"]]
                if unresolved:
                    ax.scatter([p["position"][0] for p in unresolved],
                               [p["position"][2] for p in unresolved], marker="x", s=18,
                               color="black", zorder=4)
                ax.set_xlim(x0, x1)
                ax.set_ylim(z0, z1)
                ax.set_aspect("equal")
                ax.set_xlabel("x [m]")
                ax.set_title(title, fontsize=9)
            axes[0].set_ylabel("z [m]")
            handles = [Line2D([], [], color=UP, marker=">", ls="-", label="force on a sphere point, up"),
                       Line2D([], [], color=DOWN, marker=">", ls="-", label="force on a sphere point, down"),
                       Line2D([], [], color=ZERO, marker="o", ls="",
                              label="no force on a sphere point (depth d <= 0)"),
                       Line2D([], [], color=SLAB_POINT, marker=">", ls="-",
                              label="force on a slab point inside the sphere"),
                       Line2D([], [], color="black", marker="x", ls="", label="unreached (no depth)"),
                       Line2D([], [], color="black", ls=":", label="the slab's midplane at rest"),
                       Line2D([], [], color="black", ls="--", label="its deformed midsurface")]
            fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8,
                       bbox_to_anchor=(0.5, -0.04))
            fig.suptitle(f"the cut y = {cut['plane_y'].value:.3g} m at t = {cut['t'].value:.3g} s "
                         f"(the {cut['run'].value} run's deepest penetration); the longest arrow "
                         f"{f_max:.3g} N", fontsize=9)
            return fig

        s.figure("collisions_cut", draw, files=["collide_cut.json"])
        if naive_both and consistent_one:
            s.takeaway("The same penetration gets two force fields: the naive one pushes part of "
                       "the sphere further into the thin slab, the consistent one pushes none of "
                       "it that way.")

    # 2. The table.
    s = page.section(
        "Naive against consistent, measured",
        claim="Konsistente Penalty Forces: 1. Phase: identifiziere alle eindringenden Punkte von "
              "P; 2. Phase: bestimme alle schneidenden Kanten von P ...; 3. Phase: berechne "
              "ungefähre Kraft für \"Randpunkte\"; 4. Phase: Propagation mittels breadth-first "
              "traversal durch das Tetraeder-Mesh")
    if rows:
        s.text(
            "`odestudy collide` runs each scene with both responses (undamped, velocity Verlet "
            "at half the stability limit of a Gershgorin bound with the contact's stiffness; "
            "CVODE BDF for its rejected steps). The columns: *depth error* (the pressed block: "
            "the largest |d − d_true| over its penetrating vertices at the start, relative to "
            "the pressed depth; d_true is the vertex's distance below the box's top face), "
            "*flips* (the slab: sign changes of the force's vertical direction on a sphere "
            "vertex between consecutive steps in contact), *tunnelled* (the slab: sphere vertices "
            "on the slab's far side at the end: below its deformed midsurface and in none of its "
            "tets), *deepest / (t/2)* (the slab: the deepest a sphere vertex in contact got below the "
            "slab's deformed top over the run, over half the thickness: above 1 it crossed the "
            "midsurface, where the naive closest surface point is on the far face), *force jump* (the largest change of the contact forces in one step over their "
            "largest value: continuous forces give O(h)), *energy gain* ((E(t_p) − E(0)) / E(0) "
            "of the undamped bounce at h, h/2, ..., t_p the first step after contact at which no "
            "point penetrates and the two sides move apart, up to 4 t_end: E has no term for the "
            "penalty's stored energy, which is zero only there; a dash where the scene starts in "
            "contact or the bodies do not part), *CVODE netf* (CVODE's error-test failures: a "
            "discontinuous force shows there). A dash elsewhere: the quantity does not apply to "
            "the scene.")
        s.table(["scene", "method", "depth error", "flips", "tunnelled", "deepest / (t/2)", "force jump",
                 "energy gain at h, h/2, ...", "CVODE netf", "h [s]", "status"],
                [[r["scene"], r["method"], r.get("depth_error"), r.get("direction_flips"),
                  r.get("tunnelled_points"), r.get("deepest_over_half_thickness"), r["force_jump"],
                  gains(r),
                  r["cvode_error_test_failures"], r["parameters"]["dt"], r["status"]]
                 for r in rows.value])
        sn, sc = row("slab", "naive"), row("slab", "consistent")
        pn, pc = row("press", "naive"), row("press", "consistent")
        parts = []
        if sn and sc:
            parts.append(
                "On the slab the naive response's force flips "
                f"{page.num(sn['direction_flips'], 'd')} times and leaves "
                f"{page.num(sn['tunnelled_points'], 'd')} sphere vertices on the slab's far side; "
                f"the consistent one flips {page.num(sc['direction_flips'], 'd')} times and "
                f"leaves {page.num(sc['tunnelled_points'], 'd')}. CVODE rejects "
                f"{page.num(sn['cvode_error_test_failures'], 'd')} steps with the naive force "
                f"there and {page.num(sc['cvode_error_test_failures'], 'd')} with the "
                "consistent one.")
        if pn and pc:
            parts.append(
                "On the pressed block, whose true depths are known, the consistent depth is off "
                f"by {page.num(pc['depth_error'], '.2g')} of the pressed depth, the naive one by "
                f"{page.num(pn['depth_error'], '.2g')} (its vertices nearer the box's side than "
                "its top get the distance to the side).")
        # Velocity Verlet's own energy error would fall by four per halving of h: a gain that
        # keeps more than half its size at the smallest h is the force's, not the method's.
        # Rows without a gain (a scene that starts in contact, bodies that never part) say
        # nothing either way.
        def measured_gains(method):  # per row that measures it: the gains at h, h/2, ... (Refs)
            out = []
            for r in rows.where(method=method):
                g = r["energy_gain_per_bounce"]
                if len(g.value) >= 2 and all(e["gain"] is not None for e in g.value):
                    out.append([g[i]["gain"] for i in range(len(g.value))])
            return out

        def kept(g):  # the gain keeps more than half its size from the largest h to the smallest
            return abs(g[-1].value) > 0.5 * abs(g[0].value)

        # On a conservative force velocity Verlet's energy error falls by four per halving of h;
        # a fall by more than two per halving (an order above 1) in every row is that error
        # going to zero.
        def falls(g):
            halvings = len(g) - 1
            return abs(g[-1].value) < abs(g[0].value) / 2.0 ** halvings

        naive, consistent = measured_gains("naive"), measured_gains("consistent")
        conservative = bool(consistent) and all(falls(g) for g in consistent)
        if conservative:
            parts.append(
                "The consistent response's energy gain per bounce falls with h in every row that "
                "measures it (" + "; ".join(
                    ", ".join(page.num(e, ".2g") for e in g) for g in consistent) +
                "), as velocity Verlet's energy error on a conservative force does (by four "
                "per halving): each contact keeps its direction and its point on Q over its "
                "lifetime and starts at zero force, so its force is the gradient of a potential "
                "that begins and ends at zero.")
            if naive and all(kept(g) for g in naive):
                parts.append(
                    "The naive response's does not: it keeps more than half its size from the "
                    "largest step to the smallest in every row, for its force is not the "
                    "gradient of a potential (d is not), so the gain is the force's own, not the "
                    "integrator's error.")
        elif (naive + consistent) and all(kept(g) for g in naive + consistent):
            parts.append(
                "What the table does not show: the energy gain per bounce going to zero as h "
                "shrinks. In every row that measures it, it keeps more than half its size from "
                "the largest step to the smallest, for either response: the penalty force is not "
                "the gradient of a potential (d is not), so the gain is the force's own, not the "
                "integrator's error.")
        if all(row(r["scene"], "consistent")["force_jump"].value >= r["force_jump"]
               for r in rows.value if r["method"] == "naive" and row(r["scene"], "consistent")):
            parts.append(
                "Nor does the consistent force jump less between steps: in every scene here its "
                "force jump is at least the naive one's (its depth, propagated through the mesh, "
                "changes as vertices enter and leave the border set).")
        parts.append(
            "These rows are collide's --quick meshes; the README's section on `odestudy "
            "collide` has the full meshes and the sweep over the slab's thickness and the speed "
            "that led to this scene (on a slab one mesh edge thick both responses tunnel).")
        s.text(" ".join(parts))
        s.data(["collide.json"])
        if (sn and sc and sn["direction_flips"].value > 0 and sn["tunnelled_points"].value > 0
                and sc["direction_flips"].value == 0 and sc["tunnelled_points"].value == 0):
            s.takeaway("On the thin slab the naive force flips and lets points through where the "
                       "consistent one does neither; " +
                       ("the consistent one's energy gain per bounce goes to zero with h, the "
                        "naive one's does not." if conservative else
                        "neither makes a penalty contact conserve energy."))
    return page
