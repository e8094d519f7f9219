#!/usr/bin/python3
"""Charts of `slitview bench` (docs/benchmarks.md).

    bench_charts.py OUT_DIR

reads OUT_DIR/bench.json (written by `slitview bench`) and writes PNG charts
into OUT_DIR/charts/:

    time_vs_error.png   time per frame against RMSE, one colour per method,
                        each method's Pareto front drawn (one panel per scene)
    convergence.png     RMSE against sampling spacing, log-log, with the fitted
                        order per method
    orders.png          the orders part: RMSE against the step (in voxels) per
                        method and setting, log-log, with the fitted order
    antialias.png       the antialias part: RMSE of the perceived eye view
                        against the ideal view and the step across seams,
                        against strength per depth (bars) and the CT head
    sweep_angle.png     error against the volume's rotation about the vertical axis
    sweep_tf.png        error against the width of a narrowing opacity peak
    sweep_distance.png  error against camera distance
    sweep_slits.png     the simulator's seam offset against slit count and
                        shutter distance
    vtk.png             slitview against VTK: time per frame and error

and OUT_DIR/summary.md: the machine, the Pareto-best configuration per
method, the headline and the VTK comparison as Markdown tables (what
docs/benchmarks.md quotes).

Exit status 3 when matplotlib is missing (the bench then reports the charts
as skipped), 0 otherwise; parts missing from bench.json are left out.
"""

import json
import math
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # pragma: no cover - depends on the machine
    print("matplotlib is not available (Debian: python3-matplotlib)", file=sys.stderr)
    sys.exit(3)

COLOURS = {
    "reference": "#444444",
    "raycast": "#1f77b4",
    "slices2d": "#d62728",
    "slices3d": "#2ca02c",
    "splat": "#9467bd",
    "vtk": "#ff7f0e",
    "raycast, ET off": "#17becf",
}
MARKERS = {"reference": "s", "raycast": "o", "slices2d": "^", "slices3d": "v", "splat": "D"}
DPI = 90
FLOOR = 1e-6  # errors of exactly 0 are drawn here on log axes


def positive(v):
    return v is not None and isinstance(v, (int, float)) and v > 0 and math.isfinite(v)


def style(method, config=""):
    base = method.split()[0].rstrip(",")
    colour = COLOURS.get(method, COLOURS.get(base, "#8c564b"))
    marker = MARKERS.get(base, "o")
    return colour, marker


def save(fig, out, name):
    fig.tight_layout()
    path = os.path.join(out, name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    print("wrote", path)


def time_vs_error(record, out):
    rows = record.get("main", {}).get("configs", [])
    if not rows:
        return
    scenes = []
    for r in rows:
        if r["scene"] not in scenes:
            scenes.append(r["scene"])
    fig, axes = plt.subplots(1, len(scenes), figsize=(6.2 * len(scenes), 4.8), squeeze=False)
    tol = 2.0 / 255.0
    for ax, scene in zip(axes[0], scenes):
        srows = [r for r in rows if r["scene"] == scene]
        methods = []
        for r in srows:
            if r["method"] not in methods:
                methods.append(r["method"])
        for m in methods:
            mr = [r for r in srows if r["method"] == m and not r["baseline"]]
            if not mr:
                continue
            colour, marker = style(m)
            xs = [r["frame_median_s"] for r in mr]
            ys = [max(FLOOR, r["error_vs_reference"]["rmse"] or FLOOR) for r in mr]
            # a black edge: every channel of every pixel within 2/255 of the reference
            edges = ["k" if (r["error_vs_reference"]["max_abs"] or 0) <= tol else colour for r in mr]
            ax.scatter(xs, ys, c=colour, marker=marker, s=30, label=m, zorder=3, edgecolors=edges, linewidths=1.2)
            front = sorted([r for r in mr if r["pareto"]], key=lambda r: r["frame_median_s"])
            if len(front) > 1:
                ax.plot([r["frame_median_s"] for r in front],
                        [max(FLOOR, r["error_vs_reference"]["rmse"]) for r in front],
                        c=colour, lw=1.2, zorder=2)
            for r in mr:
                if r["pareto"]:
                    ax.annotate(r["config"], (r["frame_median_s"], max(FLOOR, r["error_vs_reference"]["rmse"])),
                                fontsize=6, xytext=(3, 2), textcoords="offset points", color=colour)
        for b in [r for r in srows if r["baseline"]]:
            ax.axvline(b["frame_median_s"], c=COLOURS["reference"], ls=":", lw=1)
            ax.text(b["frame_median_s"], 0.02, " reference (baseline,\n error 0)", fontsize=6.5,
                    color=COLOURS["reference"], transform=ax.get_xaxis_transform())
        ax.axhline(tol, c="k", ls="--", lw=0.8)
        ax.text(0.01, tol * 1.08, "RMSE 2/255", fontsize=6.5, transform=ax.get_yaxis_transform())
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time per %d-view frame, s (median)" % record["main"]["views"])
        ax.set_ylabel("RMSE against the reference (RGBA)")
        label = {"ct-head": "CT head", "phantom": "Shepp-Logan phantom"}.get(scene, scene)
        ax.set_title("%s, %d hybrid views of %d x %d" % (label, record["main"]["views"],
                                                          record["main"]["frame_size_px"],
                                                          record["main"]["frame_size_px"]), fontsize=10)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=7, loc="best", title="black edge: max error <= 2/255", title_fontsize=6.5)
    save(fig, out, "time_vs_error.png")


def convergence(record, out):
    conv = record.get("convergence", [])
    if not conv:
        return
    scenes = []
    for c in conv:
        if c["scene"] not in scenes:
            scenes.append(c["scene"])
    fig, axes = plt.subplots(1, len(scenes), figsize=(6.0 * len(scenes), 4.6), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        for c in [c for c in conv if c["scene"] == scene]:
            pts = sorted([p for p in c["points"] if positive(p["rmse"])], key=lambda p: p["spacing_mm"])
            if not pts:
                continue
            colour, marker = style(c["method"])
            order = c.get("order_vs_reference")
            lab = c["method"] + (" (order %.2f)" % order if order is not None else "")
            ax.plot([p["spacing_mm"] for p in pts], [p["rmse"] for p in pts], marker=marker, c=colour, label=lab)
            fit = [p for p in pts if p.get("fitted", True)]
            if order is not None and len(fit) >= 2:
                # the fitted line through the fitted points' centroid
                lx = [math.log(p["spacing_mm"]) for p in fit]
                ly = [math.log(p["rmse"]) for p in fit]
                mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
                xs = [min(lx), max(lx)]
                ax.plot([math.exp(x) for x in xs], [math.exp(my + order * (x - mx)) for x in xs], c=colour,
                        ls=":", lw=1)
            ex = sorted([p for p in c["points"] if positive(p.get("exact_rmse"))], key=lambda p: p["spacing_mm"])
            if ex:
                eo = c.get("order_vs_exact")
                ax.plot([p["spacing_mm"] for p in ex], [p["exact_rmse"] for p in ex], marker=marker, c=colour,
                        ls="--", alpha=0.6, mfc="none",
                        label=c["method"] + " vs exact" + (" (order %.2f)" % eo if eo is not None else ""))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("sampling spacing along the rays, mm (step, or slice spacing of the central view)")
        ax.set_ylabel("RMSE")
        label = {"ct-head": "CT head", "phantom": "Shepp-Logan phantom"}.get(scene, scene)
        ax.set_title("%s: against the reference (solid)%s;\norder fitted from 2x the reference step (dotted)" % (
            label, ", the exact integrals (dashed)" if scene == "phantom" else ""), fontsize=8.5)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=7)
    save(fig, out, "convergence.png")


def orders(record, out):
    o = record.get("orders", {})
    series = o.get("series", [])
    if not series:
        return
    scenes = []
    for s in series:
        if s["scene"] not in scenes:
            scenes.append(s["scene"])
    dashes = {"pre-integrated": "-", "post-classified": "--", "fixed step": ":"}
    fig, axes = plt.subplots(1, len(scenes), figsize=(6.0 * len(scenes), 4.6), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        for s in [s for s in series if s["scene"] == scene]:
            pts = sorted([p for p in s["points"] if positive(p["rmse"])], key=lambda p: p["step_voxels"])
            if not pts:
                continue
            colour, marker = style(s["series"])
            ls = next((v for k, v in dashes.items() if k in s["series"]), "-")
            order = s.get("order")
            lab = s["series"] + (" (order %.2f)" % order if order is not None else "")
            ax.plot([p["step_voxels"] for p in pts], [p["rmse"] for p in pts], marker=marker, c=colour, ls=ls,
                    mfc="none" if "post" in s["series"] else colour, label=lab)
        ax.axhline(o.get("fit_floor_rmse", 1e-4), c="#999999", lw=0.8, ls=":")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("step, voxels (the volume's smallest spacing)")
        ax.set_ylabel("RMSE against the converged reference")
        label = {"ct-head": "CT head", "phantom": "Shepp-Logan phantom"}.get(scene, scene)
        ax.set_title("%s, %d hybrid views of %d x %d\norder fitted above the dotted floor (10x the reference's "
                     "tolerance)" % (label, o.get("views", 0), o.get("size_px", 0), o.get("size_px", 0)), fontsize=8.5)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=7)
    save(fig, out, "orders.png")


def antialias(record, out):
    rows = record.get("antialias", [])
    bars = [r for r in rows if r["scene"] == "bars"]
    if not bars:
        return
    depths = sorted({r["depth_mm"] for r in bars})
    fig, axes = plt.subplots(1, 3, figsize=(16.0, 4.6))
    cmap = plt.get_cmap("coolwarm")
    for i, z in enumerate(depths):
        pts = sorted([r for r in bars if r["depth_mm"] == z], key=lambda r: r["strength"])
        c = cmap(i / max(1, len(depths) - 1))
        s = [r["strength"] for r in pts]
        axes[0].plot(s, [r["rmse_ratio"] for r in pts], "o-", c=c, label="z = %g mm" % z)
        axes[1].plot(s, [r["seam_step"] for r in pts], "o-", c=c, label="z = %g mm" % z)
    axes[0].axhline(1.0 / math.sqrt(2.0), c="#555555", ls=":", lw=1, label="1/sqrt(2): bound for content far above the cut-off")
    axes[0].axhline(0.7, c="#aa0000", ls="--", lw=1, label="target: 30% lower")
    axes[0].set_xlabel("strength S (1 = the footprint between adjacent views)")
    axes[0].set_ylabel("RMSE against the ideal view / RMSE at S = 0")
    axes[0].set_title("Bars in a 2 mm slab at depth z: perceived view against the ideal view", fontsize=9)
    axes[1].set_xlabel("strength S")
    axes[1].set_ylabel("luminance step across seams (RMS over rows, mean over seams)")
    axes[1].set_title("Bars: the break at seams", fontsize=9)
    at1 = sorted([r for r in bars if r["strength"] == 1.0], key=lambda r: r["depth_mm"])
    at0 = sorted([r for r in bars if r["strength"] == 0.0], key=lambda r: r["depth_mm"])
    axes[2].plot([r["depth_mm"] for r in at0], [r["rmse"] for r in at0], "o-", c="#444444", label="bars, S = 0")
    axes[2].plot([r["depth_mm"] for r in at1], [r["rmse"] for r in at1], "o-", c="#1f77b4", label="bars, S = 1")
    head = [r for r in rows if r["scene"] == "ct-head"]
    for r in head:
        axes[2].plot([r["depth_mm"]], [r["rmse"]], "s", c="#d62728" if r["strength"] > 0 else "#444444", mfc="none",
                     ms=9, label="CT head 100 mm behind, S = %g" % r["strength"])
    axes[2].set_xlabel("depth z, mm (< 0 behind the screen)")
    axes[2].set_ylabel("RMSE against the ideal view")
    axes[2].set_title("RMSE against depth", fontsize=9)
    for ax in axes:
        ax.grid(True, alpha=0.25)
        ax.legend(fontsize=7)
    save(fig, out, "antialias.png")


def sweep_chart(record, out, key, xkey, xlabel, title, name, logx=False, invert=False):
    sw = record.get("sweeps", {}).get(key)
    if not sw or not sw.get("rows"):
        return
    rows = sw["rows"]
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    series = []
    for r in rows:
        k = (r["method"], r["config"])
        if k not in series:
            series.append(k)
    used = {}
    styles = ["-", "--", ":", "-."]
    for m, cfg in series:
        pts = sorted([r for r in rows if r["method"] == m and r["config"] == cfg], key=lambda r: r[xkey])
        colour, marker = style(m)
        ls = styles[used.get(m, 0) % len(styles)]
        used[m] = used.get(m, 0) + 1
        ax.plot([r[xkey] for r in pts], [max(FLOOR, r["rmse"] or FLOOR) for r in pts], marker=marker, ms=4,
                c=colour, ls=ls, label="%s, %s" % (m, cfg))
    ax.set_yscale("log")
    if logx:
        ax.set_xscale("log")
        xs = sorted(set(r[xkey] for r in rows))
        ax.set_xticks(xs)
        ax.set_xticklabels(["%g" % x for x in xs])
        ax.minorticks_off()
    if invert:
        ax.invert_xaxis()
    ax.set_xlabel(xlabel)
    ax.set_ylabel("RMSE against the reference (RGBA)")
    ax.axhline(2.0 / 255.0, c="k", ls=":", lw=0.8)
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7, loc="best")
    save(fig, out, name)


def sweep_slits(record, out):
    sw = record.get("sweeps", {}).get("slits")
    if not sw or not sw.get("rows"):
        return
    rows = sw["rows"]
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.3))
    nd = sw.get("slits_for_distance", 48)
    d0 = sw.get("default_shutter_distance_mm", 100)
    for ax, varies, xkey, xlabel in ((axes[0], "slits", "slits", "slit count n (D = %g mm)" % d0),
                                     (axes[1], "shutter_distance", "shutter_distance_mm",
                                      "shutter distance D, mm (n = %d)" % nd)):
        vr = [r for r in rows if r["varies"] == varies]
        # (n, D = 100 mm) belongs to both series
        extra = [r for r in rows if r["varies"] == "slits" and r["slits"] == nd] if varies == "shutter_distance" else []
        vr = vr + extra
        methods = []
        for r in vr:
            if r["method"] not in methods:
                methods.append(r["method"])
        for m in methods:
            pts = sorted([r for r in vr if r["method"] == m], key=lambda r: r[xkey])
            colour, marker = style(m)
            ax.plot([r[xkey] for r in pts], [r["offset_mean_px"] if r["offset_mean_px"] is not None else float("nan")
                                            for r in pts], marker=marker, c=colour, label="%s: seam offset, mean" % m)
            ax.plot([r[xkey] for r in pts], [r["ideal_jump_mean_px"] if r["ideal_jump_mean_px"] is not None
                                            else float("nan") for r in pts], marker=marker, c=colour, ls="--",
                    mfc="none", label="%s: jump against the ideal view, mean" % m)
        if vr:
            pts = sorted([r for r in vr if r["method"] == methods[0]], key=lambda r: r[xkey])
            ax.plot([r[xkey] for r in pts], [max(r["expected_offset_front_px"], r["expected_offset_back_px"])
                                            for r in pts], c="k", ls=":", lw=1,
                    label="p|z|/(D - z) at the deepest content")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("screen pixels")
        ax.set_xscale("log")
        xs = sorted(set(r[xkey] for r in vr))
        ax.set_xticks(xs)
        ax.set_xticklabels(["%g" % x for x in xs])
        ax.minorticks_off()
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=6.5)
    fig.suptitle("Tearing at the design eye, CT head across the screen plane (%s, %d x %d px)" % (
        sw.get("model", "hybrid"), sw["size_px"][0], sw["size_px"][1]), fontsize=9)
    save(fig, out, "sweep_slits.png")


def vtk_chart(record, out):
    v = record.get("vtk", {})
    if v.get("status") != "ok":
        return
    labels, times, errs, colours = [], [], [], []
    for r in v["slitview"]:
        labels.append("%s\n%s" % (r["renderer"].replace("slitview ", ""), r["config"]))
        times.append(r["frame_median_s"])
        errs.append(r["error_vs_reference"]["rmse"] or 0.0)
        colours.append(style(r["renderer"].replace("slitview ", ""))[0])
    box_errs = [None] * len(errs)
    for name, m in v["mappers"].items():
        labels.append("VTK\n%s" % name.replace("_", "-"))
        times.append(m["frame_median_s"])
        errs.append(m["error_vs_reference"]["rmse"] or 0.0)
        box_errs.append((m.get("error_vs_reference_on_vtk_box") or {}).get("rmse"))
        colours.append(COLOURS["vtk"])
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2))
    axes[0].bar(range(len(times)), times, color=colours)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("wall time per %d-view frame, s" % v["views"])
    axes[1].bar(range(len(errs)), [max(FLOOR, e) for e in errs], color=colours)
    bx = [i for i, e in enumerate(box_errs) if positive(e)]
    if bx:
        axes[1].bar(bx, [box_errs[i] for i in bx], width=0.4, color="none", edgecolor="k", hatch="///",
                    label="VTK against the reference cropped to VTK's box")
        axes[1].legend(fontsize=7)
    axes[1].set_yscale("log")
    axes[1].set_ylabel("RMSE against slitview's reference")
    axes[1].axhline(2.0 / 255.0, c="k", ls=":", lw=0.8)
    for ax in axes:
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, fontsize=6.5, rotation=35, ha="right")
        ax.grid(True, axis="y", which="both", alpha=0.25)
    fig.suptitle("slitview and VTK %s on the same %d pinhole views of %d x %d (CT head)" % (
        v.get("vtk_version", ""), v["views"], v["size_px"][0], v["size_px"][1]), fontsize=9)
    save(fig, out, "vtk.png")


def fmt_s(v):
    return "-" if v is None else ("%.2f" % v if v >= 0.1 else "%.3f" % v)


def fmt_e(v):
    if v is None:
        return "-"
    return "0" if v == 0 else ("%.2e" % v if v < 1e-3 else "%.4f" % v)


def fmt_255(v):
    return "-" if v is None else "%.1f" % (255.0 * v)


def summary(record, base):
    lines = []
    m = record.get("machine", {})
    lines += ["## Machine", "", "| | |", "|---|---|"]
    for k in ("cpu", "cores", "os", "compiler", "gl_backend", "gl_renderer", "gl_version", "load_average_start",
              "load_average_end"):
        if k in m:
            lines.append("| %s | %s |" % (k.replace("_", " "), m[k]))
    t = record.get("timings_s", {})
    lines.append("| run time | %s |" % ", ".join("%s %.0f s" % (k, v) for k, v in t.items()))
    lines.append("")
    head = record.get("headline", {})
    main = record.get("main", {})
    if head:
        lines += ["## Pareto-best configuration per method", "",
                  "Per scene and method, the fastest configuration on the method's Pareto front whose every "
                  "channel is within 2/255 of the reference, else the front's most accurate one. Times per "
                  "%d-view frame (median); errors over RGBA against the reference (max in 1/255)." %
                  main.get("views", 16), "",
                  "| scene | method | configuration | rule | s / frame | s / view | samples / s | RMSE | max (x1/255) "
                  "| PSNR dB | exact RMSE |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for scene, h in head.items():
            for method, b in h.get("pareto_best_per_method", {}).items():
                r = b["row"]
                e = r["error_vs_reference"]
                x = r.get("error_vs_exact")
                sps = r.get("samples_per_s")
                lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
                    scene, method, r["config"], "within 2/255" if "within" in b["rule"] else "most accurate",
                    fmt_s(r["frame_median_s"]), fmt_s(r["view_median_s"]),
                    "-" if sps is None else "%.3g" % sps, fmt_e(e["rmse"]), fmt_255(e["max_abs"]),
                    "-" if e["psnr_db"] is None else "%.1f" % e["psnr_db"],
                    fmt_e(x["rmse"]) if x else "-"))
        lines.append("")
        lines += ["## Headline", "", "| scene | criterion | configuration | s / frame | RMSE | max (x1/255) |",
                  "|---|---|---|---|---|---|"]
        for scene, h in head.items():
            for key, crit in (("fastest_within_2_255_max_abs", "every channel within 2/255"),
                              ("fastest_within_2_255_rmse", "RMSE within 2/255"),
                              ("fastest_gl_within_2_255_max_abs", "GL methods: every channel within 2/255"),
                              ("fastest_gl_within_2_255_rmse", "GL methods: RMSE within 2/255")):
                r = h.get(key)
                if r:
                    lines.append("| %s | %s | %s %s | %s | %s | %s |" % (
                        scene, crit, r["method"], r["config"], fmt_s(r["frame_median_s"]),
                        fmt_e(r["error_vs_reference"]["rmse"]), fmt_255(r["error_vs_reference"]["max_abs"])))
                else:
                    lines.append("| %s | %s | none | - | - | - |" % (scene, crit))
        lines.append("")
    conv = record.get("convergence", [])
    if conv:
        lines += ["## Convergence orders", "", "| scene | method | order against the reference | against the exact "
                  "integrals |", "|---|---|---|---|"]
        for c in conv:
            o, x = c.get("order_vs_reference"), c.get("order_vs_exact")
            lines.append("| %s | %s | %s | %s |" % (c["scene"], c["method"], "-" if o is None else "%.2f" % o,
                                                    "-" if x is None else "%.2f" % x))
        lines.append("")
    o = record.get("orders", {})
    if o.get("series"):
        lines += ["## Observed orders (the orders part)", "", "%d hybrid views of %d x %d against the converged "
                  "reference (tolerance %g); the step halved from 2 voxels until the RMSE reaches %g." % (
                      o["views"], o["size_px"], o["size_px"], o["reference_tolerance"], o["fit_floor_rmse"]), "",
                  "| scene | series | order | steps fitted (voxels) | RMSE at 1 voxel |", "|---|---|---|---|---|"]
        for s in o["series"]:
            fit = [p for p in s["points"] if p["fitted"]]
            one = [p for p in s["points"] if abs(p["step_voxels"] - 1.0) < 1e-6]
            lines.append("| %s | %s | %s | %s | %s |" % (
                s["scene"], s["series"], "-" if s.get("order") is None else "%.2f" % s["order"],
                ("%g to %g" % (fit[-1]["step_voxels"], fit[0]["step_voxels"])) if fit else "-",
                fmt_e(one[0]["rmse"]) if one else "-"))
        lines.append("")
    v = record.get("vtk", {})
    if v.get("status") == "ok":
        lines += ["## VTK", "", "%d %s views of %d x %d, CT head, VTK %s. Ratio = slitview time / VTK time per "
                  "frame (below 1: slitview is faster)." % (v["views"], v["model"].split(" ")[0], v["size_px"][0],
                                                           v["size_px"][1], v.get("vtk_version", "")), "",
                  "| renderer | configuration | s / frame | RMSE vs reference | max (x1/255) | / VTK GPU | "
                  "/ VTK fixed-point |", "|---|---|---|---|---|---|---|"]
        for r in v["slitview"]:
            g, fp = r.get("ratio_to_vtk_gpu"), r.get("ratio_to_vtk_fixed_point")
            lines.append("| %s | %s | %s | %s | %s | %s | %s |" % (
                r["renderer"], r["config"], fmt_s(r["frame_median_s"]), fmt_e(r["error_vs_reference"]["rmse"]),
                fmt_255(r["error_vs_reference"]["max_abs"]), "-" if g is None else "%.2f" % g,
                "-" if fp is None else "%.2f" % fp))
        for name, mm in v["mappers"].items():
            e = mm["error_vs_reference"]
            rgb = mm.get("rgb_error_vs_reference", {})
            box = mm.get("error_vs_reference_on_vtk_box", {})
            lines.append("| VTK %s | sample distance %.3g mm | %s | %s (RGB %s; on VTK's box %s, max %s) | %s | | |" % (
                name, v["sample_distance_mm"], fmt_s(mm["frame_median_s"]), fmt_e(e["rmse"]),
                fmt_e(rgb.get("rmse")), fmt_e(box.get("rmse")), fmt_255(box.get("max_abs")), fmt_255(e["max_abs"])))
        lines.append("")
        fastest = min(v["mappers"].items(), key=lambda kv: kv[1]["frame_median_s"]) if v["mappers"] else None
        for key in ("fastest_within_2_255_max_abs", "fastest_within_2_255_rmse", "fastest_gl_within_2_255_max_abs",
                    "fastest_gl_within_2_255_rmse"):
            hl = record.get("headline", {}).get("ct-head", {}).get(key)
            if not hl or not fastest:
                continue
            for r in v["slitview"]:
                if r["renderer"] == "slitview " + hl["method"] and r["config"] == hl["config"]:
                    lines += ["%s on the peer's views: slitview %s %s takes %s s per frame, VTK's fastest "
                              "mapper (%s) %s s: a ratio of %.2f." % (
                                  key, hl["method"], hl["config"], fmt_s(r["frame_median_s"]), fastest[0],
                                  fmt_s(fastest[1]["frame_median_s"]),
                                  r["frame_median_s"] / fastest[1]["frame_median_s"]), ""]
    elif v:
        lines += ["## VTK", "", "not run: %s" % v.get("reason", v.get("status")), ""]
    with open(os.path.join(base, "summary.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote", os.path.join(base, "summary.md"))


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    base = sys.argv[1]
    with open(os.path.join(base, "bench.json")) as f:
        record = json.load(f)
    out = os.path.join(base, "charts")
    os.makedirs(out, exist_ok=True)
    time_vs_error(record, out)
    convergence(record, out)
    orders(record, out)
    antialias(record, out)
    sweep_chart(record, out, "angle", "angle_deg", "rotation of the volume about the vertical axis, degrees",
                "Error against view angle: CT head, one pinhole view from the design eye", "sweep_angle.png")
    sweep_chart(record, out, "tf", "peak_width_hu",
                "width of the opacity peak at 500 HU, HU (sharper to the right)",
                "Error against transfer-function sharpness: CT head, one triangular opacity peak",
                "sweep_tf.png", logx=True, invert=True)
    sweep_chart(record, out, "distance", "distance_ratio",
                "camera distance / bounding-sphere radius (closer to the right)",
                "Error against camera distance: CT head, orbit pinhole filling the view",
                "sweep_distance.png", logx=True, invert=True)
    sweep_slits(record, out)
    vtk_chart(record, out)
    summary(record, base)


if __name__ == "__main__":
    main()
