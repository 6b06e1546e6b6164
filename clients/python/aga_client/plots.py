"""Plots of results with matplotlib, when it is installed (an optional extra: the client itself
needs only the standard library). Each helper returns the matplotlib Figure; nothing is shown or
saved unless the caller does so (fig.savefig(...))."""
from typing import Any, Optional, Sequence


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use(matplotlib.get_backend() or "Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the machine
        raise ImportError("plot_* need matplotlib (Debian: apt-get install python3-matplotlib; "
                          "pip: pip install 'aga_client[plot]')") from e
    return plt


def plot_passes(client: Any, job_id: str, columns: Sequence[str] = ("altitude_m", "airspeed_mps",
                                                                      "flight_path_angle_deg", "g_load")) -> Any:
    """The GA and AGA passes of a compare, optimize or patch job overlaid, one panel per column
    against time_s (a simulate job: its one pass)."""
    plt = _pyplot()
    passes = {"AGA": client.trajectory(job_id, format="table")}
    try:
        passes["GA"] = client.trajectory(job_id, format="table", pass_name="ga")
    except Exception:  # noqa: BLE001 - a job type without a GA pass (simulate)
        pass
    fig, axes = plt.subplots(len(columns), 1, figsize=(7, 2.2 * len(columns)), sharex=True, squeeze=False)
    for ax, col in zip(axes[:, 0], columns):
        for label, t in passes.items():
            if col not in t["columns"]:
                continue
            i, k = t["columns"].index("time_s"), t["columns"].index(col)
            ax.plot([r[i] for r in t["rows"]], [r[k] for r in t["rows"]], label=label)
        ax.set_ylabel(col)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend()
    axes[-1, 0].set_xlabel("time_s")
    fig.suptitle("job %s" % job_id)
    fig.tight_layout()
    return fig


def plot_table(table: Any, x: str, y: str, group: Optional[str] = None) -> Any:
    """A sweep's or corridor's result table (Client.table): `y` against `x`, one line per value
    of `group` when given."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    rows = list(table)
    groups = sorted({r[group] for r in rows}, key=str) if group else [None]
    for g in groups:
        sel = sorted((r for r in rows if group is None or r[group] == g), key=lambda r: r[x])
        ax.plot([r[x] for r in sel], [r[y] for r in sel], marker="o", label=None if g is None else "%s = %s" % (group, g))
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.grid(True, alpha=0.3)
    if group:
        ax.legend()
    fig.tight_layout()
    return fig


# The Sun's GM as the tour job uses it (IAU 2009 / DE405, m^3/s^2) and the astronomical unit
# (IAU 2012 Resolution B2).
MU_SUN = 1.3271244004193938e20
AU_M = 1.495978707e11


def _stumpff(z: float) -> Any:
    import math

    if z > 1e-8:
        s = math.sqrt(z)
        return (1 - math.cos(s)) / z, (s - math.sin(s)) / (s * s * s)
    if z < -1e-8:
        s = math.sqrt(-z)
        return (math.cosh(s) - 1) / -z, (math.sinh(s) - s) / (s * s * s)
    return 0.5 - z / 24, 1 / 6 - z / 120


def kepler_propagate(r0: Sequence[float], v0: Sequence[float], dt: float, mu: float = MU_SUN) -> Any:
    """The two-body state (r, v) a time dt after (r0, v0): the universal-variable formulation
    (Curtis, Orbital Mechanics for Engineering Students, Algorithm 3.3 and Eqs. 3.69), Newton on
    the universal anomaly. Any conic; dt may be negative."""
    import math

    rn = math.sqrt(sum(x * x for x in r0))
    vr = sum(a * b for a, b in zip(r0, v0)) / rn
    alpha = 2 / rn - sum(x * x for x in v0) / mu  # 1/a
    sq = math.sqrt(mu)
    chi = sq * abs(alpha) * dt if alpha > 1e-12 else sq * dt / (10 * rn)
    for _ in range(200):
        z = alpha * chi * chi
        c, s = _stumpff(z)
        f = rn * vr / sq * chi * chi * c + (1 - alpha * rn) * chi ** 3 * s + rn * chi - sq * dt
        df = rn * vr / sq * chi * (1 - z * s) + (1 - alpha * rn) * chi * chi * c + rn
        step = f / df
        chi -= step
        if abs(step) <= 1e-12 * max(1.0, abs(chi)):
            break
    z = alpha * chi * chi
    c, s = _stumpff(z)
    f = 1 - chi * chi / rn * c
    g = dt - chi ** 3 / sq * s
    r = [f * a + g * b for a, b in zip(r0, v0)]
    r1 = math.sqrt(sum(x * x for x in r))
    fdot = sq / (r1 * rn) * (alpha * chi ** 3 * s - chi)
    gdot = 1 - chi * chi / r1 * c
    v = [fdot * a + gdot * b for a, b in zip(r0, v0)]
    return r, v


def plot_tour(client: Any, job_id_or_result: Any, samples: int = 200) -> Any:
    """A tour job in the ecliptic of J2000: each leg propagated from its departure state (two-body
    about the Sun), the bodies' osculating orbits at their encounters, the flybys marked GA or AGA.
    Axes in AU."""
    import math

    plt = _pyplot()
    legs = list(client.tour_legs(job_id_or_result))
    flybys = list(client.tour_flybys(job_id_or_result))
    fig, ax = plt.subplots(figsize=(7, 7))
    drawn = set()
    ends = [(leg["from"], leg["departure_position_m"], leg["departure_velocity_mps"], leg["v_inf_departure_mps"])
            for leg in legs]
    ends.append((legs[-1]["to"], legs[-1]["arrival_position_m"], legs[-1]["arrival_velocity_mps"],
                 legs[-1]["v_inf_arrival_mps"]))
    for name, r, v, vinf in ends:
        if name in drawn:
            continue
        drawn.add(name)
        vb = [a - b for a, b in zip(v, vinf)]
        energy = sum(x * x for x in vb) / 2 - MU_SUN / math.sqrt(sum(x * x for x in r))
        period = 2 * math.pi * math.sqrt((-MU_SUN / (2 * energy)) ** 3 / MU_SUN)
        pts = [kepler_propagate(r, vb, period * k / samples)[0] for k in range(samples + 1)]
        ax.plot([p[0] / AU_M for p in pts], [p[1] / AU_M for p in pts], color="0.8", lw=0.8)
    for i, leg in enumerate(legs):
        tof = leg["arrival_tdb_s"] - leg["departure_tdb_s"]
        pts = [kepler_propagate(leg["departure_position_m"], leg["departure_velocity_mps"], tof * k / samples)[0]
               for k in range(samples + 1)]
        ax.plot([p[0] / AU_M for p in pts], [p[1] / AU_M for p in pts], lw=1.6,
                label="leg %d: %s-%s" % (i + 1, leg["from"], leg["to"]))
    for k, f in enumerate(flybys):
        r = legs[k]["arrival_position_m"]
        aga = f.get("model") == "aga"
        ax.plot(r[0] / AU_M, r[1] / AU_M, "D" if aga else "o", color="#d9480f" if aga else "#7f8c9d")
        ax.annotate(f.get("body", ""), (r[0] / AU_M, r[1] / AU_M), textcoords="offset points", xytext=(4, 4),
                    fontsize=8)
    ax.plot(0, 0, "o", color="#f59f00", ms=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x, ecliptic J2000 [AU]")
    ax.set_ylabel("y, ecliptic J2000 [AU]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig
