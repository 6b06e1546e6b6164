#!/usr/bin/python3
"""Renders the study figures of docs/studies.md from the results of real runs.

  aga run examples/sweep_window_earth_mars.json > window.json
  aga run examples/corridor_chart_mars.json > chart.json
  /usr/bin/python3 scripts/plot_study.py window window.json docs/images/window_earth_mars.png
  /usr/bin/python3 scripts/plot_study.py chart chart.json docs/images/corridor_chart_mars.png

Uses Debian's python3-matplotlib (Agg backend, no display needed).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def window(result, out):
    t = result["table"]
    col = {c: i for i, c in enumerate(t["columns"])}
    deps = sorted({r[col["arrival.departure_epoch"]] for r in t["rows"]})
    arrs = sorted({r[col["arrival.epoch"]] for r in t["rows"]})
    grid = {(r[col["arrival.departure_epoch"]], r[col["arrival.epoch"]]): r for r in t["rows"]}

    def field(name):
        return [[grid[(d, a)][col[name]] if grid[(d, a)][col[name]] is not None else float("nan") for d in deps]
                for a in arrs]

    x = range(len(deps))
    y = range(len(arrs))
    fig, ax = plt.subplots(figsize=(8, 6))
    m = ax.contourf(x, y, field("summary.window.aga_benefit_mps"), levels=14, cmap="viridis")
    fig.colorbar(m, ax=ax, label="AGA benefit over the GA, heliocentric speed change (m/s)")
    c = ax.contour(x, y, field("summary.window.departure_c3_km2_s2"), colors="white", linewidths=0.8)
    ax.clabel(c, fmt="C3 %.0f", fontsize=7)
    step = max(1, len(deps) // 5)
    ax.set_xticks(list(x)[::step], [d[:10] for d in deps][::step], rotation=20)
    ax.set_yticks(list(y)[::step], [a[:10] for a in arrs][::step])
    ax.set_xlabel("Earth departure (TDB)")
    ax.set_ylabel("Mars arrival (TDB)")
    ax.set_title("Earth-Mars window: AGA benefit (colour) and departure C3 km$^2$/s$^2$ (white)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def chart(result, out):
    t = result["table"]
    rows = [r for r in t["rows"] if r[1] is not None]
    v = [r[0] / 1000.0 for r in rows]
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.fill_between(v, [r[1] for r in rows], [r[2] for r in rows], alpha=0.35, label="feasible band")
    ax.plot(v, [r[1] for r in rows], "o-", label="steep boundary")
    ax.plot(v, [r[2] for r in rows], "s-", label="shallow boundary")
    for c in result["summary"]["corridors"]:
        at = {}
        for b in c["boundaries"]:  # one label per angle: "g, impact, q"
            at.setdefault(round(b["flight_path_angle_deg"], 3), []).append(b["cause"])
        for fpa, causes in at.items():
            ax.annotate(", ".join(sorted(causes)), (c["v_inf_mps"] / 1000.0, fpa), fontsize=7,
                        xytext=(4, -10), textcoords="offset points")
    ax.set_xlabel("V-infinity (km/s)")
    ax.set_ylabel("entry flight-path angle (deg)")
    ax.set_title("Mars AGA corridor (waverider, lift down, 20 g, 500 W/cm$^2$)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    kind, path, out = sys.argv[1:4]
    with open(path) as f:
        doc = json.load(f)
    {"window": window, "chart": chart}[kind](doc, out)
