#!/usr/bin/env python3
# %% [markdown]
# # GA against AGA at Mars, then a small sweep of the entry speed
#
# A notebook-style walk through the Python client (each `# %%` is a cell in Jupyter or VS Code;
# as a script it runs top to bottom). It needs a running agad:
#
#     build/server/agad --listen 127.0.0.1:8470 &
#     AGA_URL=http://127.0.0.1:8470 python3 clients/python/examples/ga_aga_study.py --out /tmp/study
#
# The test `clients/python/tests/test_example.py` runs it against a fresh agad.

# %%
import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))  # the package beside this folder, when not installed

from aga_client import Client, describe_progress  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--url", default=os.environ.get("AGA_URL", "http://127.0.0.1:8470"))
ap.add_argument("--token", default=os.environ.get("AGA_TOKEN"))
ap.add_argument("--examples", default=os.path.join(HERE, "..", "..", "..", "examples"))
ap.add_argument("--out", default=None, help="folder for the plots (PNG) and the sweep table (CSV)")
args = ap.parse_args()
out = args.out
if out:
    os.makedirs(out, exist_ok=True)
client = Client(args.url, token=args.token)

# %% [markdown]
# ## 1. One arrival, flown twice: without atmosphere (GA) and through it (AGA)
# `examples/mars_9kms.json` is a `compare` job: the seed's benchmark pass at Mars, 9 km/s.

# %%
with open(os.path.join(args.examples, "mars_9kms.json")) as f:
    compare = json.load(f)
job_id = client.submit(compare, name="study: mars 9 km/s")
client.wait(job_id, timeout=600, progress=False)
summary = client.result(job_id)["summary"]
print("velocity bending   GA %7.2f deg   AGA %7.2f deg" % (summary["velocity_bending_ga_deg"],
                                                          summary["velocity_bending_aga_deg"]))
print("V-infinity out     GA %7.0f m/s   AGA %7.0f m/s" % (summary["v_inf_out_ga_mps"], summary["v_inf_out_aga_mps"]))
assert summary["velocity_bending_aga_deg"] > summary["velocity_bending_ga_deg"], "the atmosphere bends more"

# %% [markdown]
# ## 2. A sweep: the same pass at three entry speeds
# One job fans out into cases; the table has one row per case with the outputs asked for.

# %%
sweep = {"type": "sweep", "name": "study: entry speed", "spec": {
    "base": compare,
    "axes": [{"path": "initial_state.velocity_mps", "values": [8600, 9000, 9400]}],
    "outputs": ["summary.velocity_bending_ga_deg", "summary.velocity_bending_aga_deg", "summary.max_g_load"]}}
sweep_id = client.submit(sweep)
st = client.wait(sweep_id, timeout=600, progress=False)
assert st["status"] == "succeeded", st
table = client.table(sweep_id)
print(table.columns)
for row in table:
    print(row)
assert len(table) == 3
if out:
    with open(os.path.join(out, "sweep.csv"), "w") as f:
        f.write(table.to_csv())

# %% [markdown]
# ## 3. The results again, as a pipeline reads them: every page, with the inputs it varied

# %%
rows = list(client.iter_results(name_prefix="study:", inputs=["initial_state.velocity_mps"]))
for r in rows:
    print(r["type"], r["name"], r["inputs"])

# %% [markdown]
# ## 4. Plots, when matplotlib is installed

# %%
try:
    import matplotlib

    matplotlib.use("Agg")
except ImportError:
    matplotlib = None
if matplotlib is not None and out:
    from aga_client import plot_passes, plot_table

    plot_passes(client, job_id).savefig(os.path.join(out, "passes.png"), dpi=80)
    fig = plot_table(table, "initial_state.velocity_mps", "summary.velocity_bending_aga_deg")
    fig.savefig(os.path.join(out, "sweep.png"), dpi=80)
    print("plots in", out)
client.close()
