#!/usr/bin/python3
"""Writes the issue-12 front studies of docs/validation.md: one `sweep` per Table 7.2/7.3 row whose
base is an `optimize` maximising the velocity bending delta under `min_v_inf_out_mps`, the
constraint swept over a few values of V-infinity-out including the seed's (one planner run per
point). Run from the repository root:

  /usr/bin/python3 examples/studies/make_fronts.py        # (re)writes examples/studies/front_*.json
  nice -n 15 build/tools/aga run examples/studies/front_mars_9kms.json > front_mars_9kms.out.json

The seed's values (Tables 7.2, 7.3) are typed in ROWS; the budgets are stated in each spec.
"""
import copy
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

# row: (file, base example, V0 m/s, seed V_inf+ km/s, seed delta deg, swept V_inf+ floors km/s,
# flight-path-angle bounds deg). Jupiter: from the angle where the pass (atmosphere off) grazes the
# 1-bar level of the mean-radius sphere to ~400 km above it; the Table 7.3 GA angles (-13.32 to
# -14.11 deg) pass 861-969 km above it, where the exponential atmosphere is ~1e-16 of its 1-bar value.
ROWS = [
    ("front_mars_8kms", "mars", 8000.0, 0.61, 154.39, [0.61, 2.0, 4.0, 5.5], [-15.0, -9.0]),
    ("front_mars_9kms", "mars", 9000.0, 3.96, 178.53, [1.0, 3.96, 5.5, 7.0], [-15.0, -9.0]),
    ("front_mars_10kms", "mars", 10000.0, 5.06, 140.57, [2.0, 5.06, 7.0, 8.5], [-15.0, -9.0]),
    ("front_mars_11kms", "mars", 11000.0, 6.00, 116.31, [3.0, 6.0, 8.0, 9.5], [-15.0, -9.0]),
    ("front_jupiter_68kms", "jupiter", 68000.0, 32.53, 125.1, [10.0, 32.53, 40.0, 46.0], [-16.0, -14.8]),
    ("front_jupiter_72kms", "jupiter", 72000.0, 43.21, 90.86, [20.0, 43.21, 50.0], [-16.3, -15.0]),
    ("front_jupiter_76kms", "jupiter", 76000.0, 52.84, 81.43, [40.0, 52.84, 57.0], [-16.5, -15.2]),
    ("front_jupiter_80kms", "jupiter", 80000.0, 64.90, 38.06, [55.0, 64.9], [-16.7, -15.4]),
]

BUDGET = {"population": 40, "neighbourhood": 8, "generations": 30, "seeds": [1, 2]}

OUTPUTS = [
    "summary.feasible", "summary.velocity_bending_deg", "summary.v_inf_out_mps",
    "summary.atmospheric_bending_deg", "summary.inclination_out_deg", "summary.flight_path_angle_deg",
    "summary.max_g_load", "summary.max_heat_flux_w_cm2", "summary.min_altitude_m",
    "summary.exit_reason", "control.altitude_m", "control.angle_of_attack_deg",
    "summary.evaluations", "summary.wall_s",
]


def base(kind, v0, fpa_bounds):
    src = "optimize_mars_9kms_waverider_hold.json" if kind == "mars" else "optimize_jupiter_72kms_waverider_hold.json"
    with open(os.path.join(ROOT, "examples", src)) as f:
        job = json.load(f)
    spec = copy.deepcopy(job["spec"])
    if kind == "jupiter":
        # Table 7.3's GA columns are reproduced 3200 km above the mean radius (docs/validation.md).
        spec["body"] = {"name": "Jupiter", "altitude_reference": "mean"}
    spec["initial_state"]["velocity_mps"] = v0
    spec["initial_state"]["flight_path_angle_deg"] = 0.5 * (fpa_bounds[0] + fpa_bounds[1])
    spec["flight_path_angle_bounds_deg"] = fpa_bounds
    spec["objectives"] = ["max_velocity_bending", "min_inclination_error"]
    spec["constraints"]["min_v_inf_out_mps"] = 1000.0  # swept
    spec.update(copy.deepcopy(BUDGET))
    return spec


def main():
    for name, kind, v0, seed_vinf, seed_delta, floors, fpa in ROWS:
        job = {
            "type": "sweep",
            "name": (f"Issue 12 front, {kind.capitalize()} {v0 / 1000:.0f} km/s: max delta with V_inf+ >= each value "
                     f"(seed: delta {seed_delta} deg at V_inf+ {seed_vinf} km/s); population "
                     f"{BUDGET['population']}, {BUDGET['generations']} generations, seeds 1-2 per point"),
            "spec": {
                "base": {"type": "optimize", "spec": base(kind, v0, fpa)},
                "axes": [{"path": "constraints.min_v_inf_out_mps", "values": [round(x * 1000.0, 3) for x in floors]}],
                "combine": "grid",
                "outputs": OUTPUTS,
            },
        }
        with open(os.path.join(HERE, name + ".json"), "w") as f:
            json.dump(job, f, indent=1)
            f.write("\n")
    # The Mars 9 km/s row at the seed's V_inf+ with geodetic altitudes over Mars' ellipsoid
    # (docs/validation.md, "The ellipsoid").
    spec = base("mars", 9000.0, [-15.0, -9.0])
    spec["body"] = {"name": "Mars", "altitude_reference": "ellipsoid"}
    job = {"type": "sweep",
           "name": "Issue 12: Mars 9 km/s at the seed's V_inf+ over the ellipsoid; population 40, 30 generations, seeds 1-2",
           "spec": {"base": {"type": "optimize", "spec": spec},
                    "axes": [{"path": "constraints.min_v_inf_out_mps", "values": [3960.0]}],
                    "combine": "grid", "outputs": OUTPUTS}}
    with open(os.path.join(HERE, "front_mars_9kms_ellipsoid.json"), "w") as f:
        json.dump(job, f, indent=1)
        f.write("\n")


# Jupiter 68 km/s at the seed's V_inf+ with longer runs (docs/validation.md, "Jupiter 68 km/s:
# convergence"): the front's point swept over the number of generations, the rest as the front.
# One MOEA/D generation per step from the same seeds, so each run is the first generations of the
# longer ones; 400 on one thread, 200 + 100 + 50 on the other.
CONVERGE_GENERATIONS = [400, 200, 100, 50]


def write_convergence():
    spec = base("jupiter", 68000.0, [-16.0, -14.8])
    spec["constraints"]["min_v_inf_out_mps"] = 32530.0
    job = {"type": "sweep",
           "name": ("Issue 12: Jupiter 68 km/s, max delta with V_inf+ >= 32.53 km/s (the seed's), population 40, "
                    "seeds 1-2, generations swept"),
           "spec": {"base": {"type": "optimize", "spec": spec},
                    "axes": [{"path": "generations", "values": CONVERGE_GENERATIONS}],
                    "combine": "grid", "outputs": OUTPUTS}}
    with open(os.path.join(HERE, "converge_jupiter_68kms.json"), "w") as f:
        json.dump(job, f, indent=1)
        f.write("\n")


def write_front_68_longer():
    """The 68 km/s front's other floors with 100 generations (the convergence study's middle budget)."""
    spec = base("jupiter", 68000.0, [-16.0, -14.8])
    spec["generations"] = 100
    job = {"type": "sweep",
           "name": ("Issue 12 front, Jupiter 68 km/s, population 40, 100 generations, seeds 1-2 per point "
                    "(the seed's floor is converge_jupiter_68kms.json's 100-generation case)"),
           "spec": {"base": {"type": "optimize", "spec": spec},
                    "axes": [{"path": "constraints.min_v_inf_out_mps", "values": [10000.0, 25000.0, 40000.0, 46000.0]}],
                    "combine": "grid", "outputs": OUTPUTS}}
    with open(os.path.join(HERE, "front_jupiter_68kms_g100.json"), "w") as f:
        json.dump(job, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    write_convergence()
    write_front_68_longer()
    main()
