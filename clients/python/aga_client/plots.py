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
