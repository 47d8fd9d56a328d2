"""The soft-body page: a volumetric mass-spring body made from a closed surface (the notes'
"Mesh-Erzeugung für Objekte mit Volumen"), its tet mesh cut open, the render surface anchored
in it, the steps the body allows (the stability study's limits), and the body dropped onto the
floor with explicit Euler past its limit, symplectic Euler inside it and implicit Euler with CG
at ten times the step, each with its outcome read from the data.

The data are the report's softbody part (app/report_jobs.cpp, softbody_jobs): the mesh with its
geometry (`odestudy mesh ... --geometry --json`), `odestudy stability --test softbody`, and four
runs with their trajectories and embedded surfaces (`--surface`, the triangles beside it).
"""
from pagekit import HAVE_MPL, Page, finish, legend_outside, method_style, table

if HAVE_MPL:
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import PolyCollection

# The drop runs: (data name, integrator, label on the figures).
# h: just below half the limit at rest; h_c: just below half the limit in contact.
DROPS = [("explicit-euler", "explicit-euler", "explicit Euler, h"),
         ("symplectic-euler_rest", "symplectic-euler", "symplectic Euler, h"),
         ("symplectic-euler", "symplectic-euler", "symplectic Euler, h_c"),
         ("implicit-euler-cg", "implicit-euler-cg", "implicit Euler with CG, 10 h_c")]

# The lowest z of the tet vertices in the last frame of a trajectory c (its columns) [m].
FINAL_LOWEST = "min(v[-1] for k, v in c.items() if k[0] == 'z' and k[1:].isdigit())"


def lowest_per_frame(c):
    zs = [v for k, v in c.items() if k[0] == "z" and k[1:].isdigit()]
    return [min(z[i] for z in zs) for i in range(len(c["t"]))]


def tet_cut(points, tets, y0):
    """The polygons in which the plane y = y0 cuts the tets, in (x, z), with the tets' indices."""
    polys, which = [], []
    for n, t in enumerate(tets):
        p = points[t]
        d = p[:, 1] - y0
        if d.min() >= 0 or d.max() <= 0:
            continue
        cut = []
        for a in range(4):
            for b in range(a + 1, 4):
                if d[a] * d[b] < 0:
                    s = d[a] / (d[a] - d[b])
                    q = p[a] + s * (p[b] - p[a])
                    cut.append((q[0], q[2]))
        c = np.mean(cut, axis=0)
        cut.sort(key=lambda q: np.arctan2(q[1] - c[1], q[0] - c[0]))
        polys.append(cut)
        which.append(n)
    return polys, which


def surface_cut(points, triangles, y0):
    """The segments in which the plane y = y0 cuts the surface's triangles, in (x, z)."""
    segments = []
    for t in triangles:
        p = points[t]
        d = p[:, 1] - y0
        ends = []
        for a, b in ((0, 1), (1, 2), (2, 0)):
            if d[a] * d[b] < 0:
                s = d[a] / (d[a] - d[b])
                q = p[a] + s * (p[b] - p[a])
                ends.append((q[0], q[2]))
        if len(ends) == 2:
            segments.append(ends)
    return segments


def surface_frame(c, i, m):
    """The embedded surface's vertices at row i of a --surface file (m vertices), as (m, 3)."""
    return np.array([[c[f"x{k}"][i], c[f"y{k}"][i], c[f"z{k}"][i]] for k in range(m)])


def softbody_page(data):
    page = Page(data, "softbody.md", "Soft bodies",
                "The notes' volumetric mass-spring body: not the render mesh turned into springs, "
                "but a tetrahedral mesh of Steiner points inside the shape and in a layer above "
                "its surface, every vertex a mass, every tet edge a spring, and the render "
                "surface riding along by barycentric coordinates. The body here is the default "
                "block of `--problem softbody`, 20 x 10 x 10 cm of a jelly of density 1000 kg/m³.")
    mesh = data.json("softbody_mesh.json")
    stab = data.json("softbody_stability.json")
    runs = {name: data.json(f"softbody_drop_{name}.json") for name, _, _ in DROPS}

    # 1. The mesh.
    s = page.section(
        "A tet mesh from Steiner points, the surface anchored in it",
        claim="Verteile eine Menge von Punkten gleichmäßig (evtl. zufällig) im Inneren der "
              "Geometrie (sog. \"Steiner-Punkte\"). Dito in einer Schicht über der Oberfläche. "
              "... Stelle jeden Vertex des Oberflächen-Meshes als baryzentrische Kombination der "
              "Tetraeder-Vertices dar, in dem er enthalten ist.")
    if mesh:
        g = mesh["geometry"]
        s.text(
            f"The box's surface ({page.num(mesh['surface_vertices'], 'd')} vertices, "
            f"{page.num(mesh['surface_triangles'], 'd')} triangles) gets a jittered grid of "
            f"Steiner points at spacing {page.num(mesh['parameters']['spacing'], 'g')} of its "
            "units inside and in one layer above it; CGAL's Delaunay triangulation of them, cut "
            "down to the surface grown by the layer, gives "
            f"{page.num(mesh['vertices'], 'd')} masses, {page.num(mesh['tets'], 'd')} tets and "
            f"{page.num(mesh['springs'], 'd')} springs (the unique tet edges). The tets hold "
            f"{page.num(mesh['volume'], '.4g')} m³ against the "
            f"{page.num(mesh['enclosed_volume'], '.4g')} m³ the surface encloses (the layer), so "
            f"the body weighs {page.num(mesh['mass'], '.3g')} kg; the flattest tet has a "
            f"dihedral angle of {page.num(mesh['min_dihedral_deg'], '.3g')}°. Every surface "
            f"vertex lies in a tet ({page.num(mesh['embedded_surface_vertices'], 'd')} of "
            f"{page.num(mesh['surface_vertices'], 'd')} embedded, weights from "
            f"{page.num(mesh['barycentric_min'], '.2g')} to "
            f"{page.num(mesh['barycentric_max'], '.3g')}), so x_s = Σ w_k x_k moves it with "
            "the body. The figure cuts the mesh at the middle plane y = 0: the polygons are the "
            "tets the plane crosses, coloured by their radius ratio; the black line is the "
            "surface cut by the same plane, lying inside the layer of tets.")

        def draw():
            from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

            pts = np.array(g["vertices"].value)
            tets = np.array(g["tets"].value)
            rr = np.array(g["radius_ratio"].value)
            layer = np.array(g["in_layer"].value)
            sv = np.array(g["surface"]["vertices"].value)
            st = np.array(g["surface"]["triangles"].value)
            fig = plt.figure(figsize=(10.0, 3.8))
            ax = fig.add_subplot(1, 2, 1)
            polys, which = tet_cut(pts, tets, 0.0)
            pc = PolyCollection(polys, array=rr[which], cmap="viridis", edgecolor="0.3",
                                linewidths=0.4)
            ax.add_collection(pc)
            for seg in surface_cut(sv, st, 0.0):
                ax.plot([seg[0][0], seg[1][0]], [seg[0][1], seg[1][1]], color="black", lw=1.4)
            ax.set_aspect("equal")
            ax.autoscale_view()
            fig.colorbar(pc, ax=ax, label="tet radius ratio (1 = regular)", shrink=0.8)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("z [m]")
            ax.set_title("the tets cut by the plane y = 0; black: the surface", fontsize=9)
            ax3 = fig.add_subplot(1, 2, 2, projection="3d")
            ax3.plot_trisurf(sv[:, 0], sv[:, 1], sv[:, 2], triangles=st, color="#9ecae1",
                             alpha=0.35, edgecolor="0.4", linewidth=0.3)
            for flag, color, label in ((0, "#1f77b4", "Steiner points inside"),
                                       (1, "#ff7f0e", "Steiner points of the layer")):
                p = pts[layer == flag]
                ax3.scatter(p[:, 0], p[:, 1], p[:, 2], s=4, color=color, label=label)
            ax3.set_xlabel("x [m]", fontsize=7)
            ax3.set_ylabel("y [m]", fontsize=7)
            ax3.set_zlabel("z [m]", fontsize=7)
            ax3.tick_params(labelsize=6)
            ax3.set_box_aspect(np.ptp(pts, axis=0))
            ax3.set_title("the render surface among the tet vertices", fontsize=9)
            legend_outside(ax3)
            return fig

        s.figure("softbody_mesh", draw, files=["softbody_mesh.json"])
        s.takeaway("The springs come from the tets, not from the render triangles: the surface "
                   "only rides along, each vertex a fixed barycentric mix of four masses.")

    # 2. The step the body allows.
    s = page.section(
        "The step the body allows",
        claim="Nachteil: nur für sehr kleine Schrittweiten stabil ... Steife Federn "
              "funktionieren nicht gut.")
    drop = runs["symplectic-euler"]
    if stab and drop and mesh:
        q = "dt_max at E=100000, spacing=0.35, kd=0.01"
        rows = stab["rows"]
        ee, se = rows.find(integrator="explicit-euler", quantity=q), rows.find(
            integrator="symplectic-euler", quantity=q)
        ie = rows.find(integrator="implicit-euler-cg")
        par = drop["parameters"]
        m_min = ("density * min(v)")
        s.text(
            "The stability study bisects the largest stable step on real runs of the default "
            f"body (its lowest layer pinned, E = {page.num(par['E'], 'g')} Pa, kd = "
            f"{page.num(par['kd'], 'g')} N s/m) and sets it beside the prediction from its "
            f"fastest mode, ω_max = {page.num(se['parameters']['omega_max'], '.4g')} rad/s "
            "(Spectra). Symplectic Euler is stable up to ω h = 2: predicted "
            f"{page.num(se['theory'], '.3g')} s, measured {page.num(se['measured'], '.3g')} s. "
            "Explicit Euler has no stretch of the imaginary axis in its stability region; only "
            "the dampers give it a limit, predicted "
            f"{page.num(ee['theory'], '.2g')} s from the damping ratio "
            f"{page.num(ee['parameters']['zeta_max'], '.2g')} of the fastest mode; over the "
            f"study's {page.num(ee['parameters']['t_end'], 'g')} s runs the bisection finds "
            f"{page.num(ee['measured'], '.2g')} s, because the nearly undamped modes grow too "
            "slowly to cross the energy bound in that time (a finite-time limit). Implicit "
            f"Euler with CG: {page.quote(ie['note'])}. On the floor the body meets stiffer "
            f"springs: the penalty k_contact = {page.num(par['k_contact'], 'g')} N/m on a vertex "
            f"of mass m raises the top of the spectrum by at most k_contact / m (Weyl's "
            "inequality), and the lightest vertex of the mesh has m_min = "
            f"{page.derived(m_min, '.2g', density=par['density'], v=mesh['geometry']['lumped_volume'])}"
            " kg, so symplectic Euler's limit in contact is at least 1 / sqrt(1 / h² + "
            "k_contact / (4 m_min)) = "
            f"{page.derived('1 / sqrt(1 / h ** 2 + k / (4 * density * min(v)))', '.3g', h=se['theory'], k=par['k_contact'], density=par['density'], v=mesh['geometry']['lumped_volume'])}"
            " s.")
        s.data(["softbody_stability.json", "softbody_mesh.json", "softbody_drop_symplectic-euler.json"])
        s.takeaway("A soft body's step is set by its stiffest mode: that of its worst tets at "
                   "rest, and the floor's penalty spring on the lightest vertex once it lands.")

    # 3. The drop.
    s = page.section(
        "Dropped on the floor: explicit, symplectic and implicit Euler",
        claim="Implizite Integration: + Unconditionally stable, + Steife Federn werden besser "
              "handhabbar ... - Große Schrittweiten nötig, da ein Schritt sehr teuer.")
    if all(runs.values()):
        floor = drop["parameters"]["plane_offset"]
        se_rest, ee_run = runs["symplectic-euler_rest"], runs["explicit-euler"]
        ie_run = runs["implicit-euler-cg"]
        traj = {name: data.csv(f"softbody_drop_{name}.csv") for name, _, _ in DROPS}
        q = "dt_max at E=100000, spacing=0.35, kd=0.01"
        se = stab["rows"].find(integrator="symplectic-euler", quantity=q) if stab else None
        ee = stab["rows"].find(integrator="explicit-euler", quantity=q) if stab else None

        def outcome(name):
            r = runs[name]
            if r["status"].value == "diverged":
                return f"diverges at t = {page.num(r['diverged_at']['t'], '.3g')} s"
            return (f"lands and stays: energy {page.num(r['energy']['initial'], '.3g')} J at "
                    f"the start, {page.num(r['energy']['final'], '.3g')} J at the end, its "
                    "deepest penetration "
                    f"into the floor {page.num(r['max_penetration'], '.2g')} m against the "
                    f"penalty's limit {page.num(r['penetration_limit'], '.2g')} m, and at t = "
                    f"{page.num(traj[name]['t'][-1], 'g')} s its lowest vertex at z - z_floor = "
                    f"{page.derived(FINAL_LOWEST + ' - f', '.2g', c=traj[name], f=drop['parameters']['plane_offset'])}"
                    " m")

        text = (
            f"The block, unpinned, spinning at {page.num(drop['parameters']['wy'], 'g')} rad/s "
            f"about y, falls onto the floor z = {page.num(floor, 'g')} m and lands on an edge. "
            "The steps are computed from the limits above when the report's jobs are listed: "
            f"h = {page.num(ee_run['dt'], 'g')} s, just below half the predicted limit at rest"
            + (f" ({page.derived('h / p', '.2f', h=ee_run['dt'], p=se['theory'])} of it)" if se else "")
            + ", for explicit Euler"
            + (f" ({page.derived('h / p', '.2g', h=ee_run['dt'], p=ee['measured'])} times its "
               "measured limit)" if ee else "")
            + f" and for symplectic Euler; h = {page.num(drop['dt'], 'g')} s, just below half the "
            "limit in contact, for symplectic Euler again; and ten times that, "
            f"h = {page.num(ie_run['dt'], 'g')} s, for implicit Euler with CG. Explicit Euler "
            f"{outcome('explicit-euler')}: past its limit its energy error grows exponentially "
            "from the first steps (figure, right), and the landing finishes it. Symplectic "
            f"Euler at the same step {outcome('symplectic-euler_rest')}, after the body has "
            "landed: stable in the air, not on the floor, whose penalty springs are the "
            "stiffest of the scene. Symplectic Euler inside the limit in contact "
            f"{outcome('symplectic-euler')}. Implicit Euler with CG at ten times that step "
            f"{outcome('implicit-euler-cg')}: stable, and it ends "
            f"{page.derived('a - b', '.2g', a=drop['energy']['final'], b=ie_run['energy']['final'])}"
            " J lower than symplectic Euler, the energy its numerical damping takes.")
        s.text(text)

        def draw():
            fig, (a1, a2) = plt.subplots(1, 2, figsize=(10.5, 3.6))
            for name, m, label in DROPS:
                c = traj[name].value
                st = method_style(m)
                style = dict(color=st["color"], lw=1.2,
                             ls="--" if name.endswith("_rest") else "-")
                run = runs[name].value
                tag = (f"diverged at t = {run['diverged_at']['t']:.3g} s"
                       if run["status"] == "diverged" else "ok")
                a1.plot(c["t"], lowest_per_frame(c), label=f"{label}: {tag}", **style)
                e0 = c["energy"][0]
                a2.semilogy(c["t"], [abs(e - e0) if abs(e - e0) > 0 else np.nan
                                     for e in c["energy"]], label=label, **style)
            a1.axhline(floor.value, color="0.3", lw=2, label="the floor")
            a1.set_ylim(floor.value - 0.05, 0.0)
            a1.set_xlim(0, 1)
            a1.set_xlabel("t [s]")
            a1.set_ylabel("lowest tet vertex z [m]")
            a1.grid(True, alpha=0.3)
            a1.set_title("the lowest point against the floor", fontsize=9)
            a1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=7, ncol=1)
            a2.set_ylim(1e-4, 1e18)
            a2.set_xlim(0, 1)
            finish(a2, "t [s]", "|E(t) - E(0)| [J]")
            a2.set_title("the energy error", fontsize=9)
            a2.get_legend().remove()
            return fig

        s.figure("softbody_drop", draw, files=[f"softbody_drop_{n}.csv" for n, _, _ in DROPS])

        def draw_frames():
            m_s = mesh["surface_vertices"].value if mesh else 0
            picks = [0.0, 0.15, 0.2, 1.0]
            fig, axes = plt.subplots(len(DROPS), len(picks), figsize=(9.0, 6.8), sharex=True,
                                     sharey=True)
            for r, (name, m, label) in enumerate(DROPS):
                c = data.csv(f"softbody_drop_{name}_surface.csv").value
                tri = data.csv(f"softbody_drop_{name}_surface.triangles.csv").value
                triangles = np.array([tri["a"], tri["b"], tri["c"]], dtype=int).T
                for k, t in enumerate(picks):
                    ax = axes[r][k]
                    i = max(j for j, tt in enumerate(c["t"]) if tt <= t + 1e-12)
                    x = surface_frame(c, i, m_s)
                    polys = [[(x[v, 0], x[v, 2]) for v in tt] for tt in triangles]
                    ax.add_collection(PolyCollection(polys, facecolor=method_style(m)["color"],
                                                     alpha=0.25, edgecolor="0.2",
                                                     linewidths=0.3))
                    ax.axhline(floor.value, color="0.3", lw=1.5)
                    ax.set_xlim(-0.25, 0.25)
                    ax.set_ylim(floor.value - 0.05, 0.1)
                    ax.set_aspect("equal")
                    ax.tick_params(labelsize=6)
                    ax.set_title((f"{label}: " if k == 0 else "") + f"t = {c['t'][i]:.3g} s",
                                 fontsize=7, loc="left" if k == 0 else "center")
                    if k == 0:
                        ax.set_ylabel("z [m]", fontsize=7)
                    if r == len(DROPS) - 1:
                        ax.set_xlabel("x [m]", fontsize=7)
            fig.suptitle("the embedded surface seen from the side (its frames from --surface; "
                         "a diverged run stops at its last frame)", fontsize=9)
            return fig

        s.figure("softbody_drop_frames", draw_frames,
                 files=[f"softbody_drop_{n}_surface.csv" for n, _, _ in DROPS])
        s.takeaway("The limit that counts is the one in contact: inside it symplectic Euler "
                   "lands the body, at the step of the body at rest it explodes on the floor, "
                   "explicit Euler explodes anyway; implicit Euler with CG takes ten times the "
                   "step and lands the body too, losing more energy on the way.")

    # Appendix: the study's rows.
    if stab:
        page.appendix("The stability study on the soft body (`odestudy stability --test softbody`)",
                      table(["integrator", "quantity", "measured", "theory", "ratio"],
                            [[r["integrator"], r["quantity"], r.get("measured"), r.get("theory"),
                              r.get("ratio")] for r in stab["rows"].value]))
    return page
