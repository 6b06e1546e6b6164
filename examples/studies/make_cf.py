#!/usr/bin/python3
"""Writes the skin-friction studies of docs/validation.md (issue 12): the Table 7.2 altitude-hold
optimisations (examples/optimize_mars_9kms_waverider_hold.json, its objectives max theta and min
|delta i|, 15 g, 500 W/cm2) re-optimised with the waverider's continuum skin-friction coefficient
C_f = 0.001 and 0.002 (the seed's method has none), one planner run per case.

  /usr/bin/python3 examples/studies/make_cf.py
  nice -n 15 build/tools/aga run examples/studies/cf_mars_9kms.json > cf_mars_9kms.out.json

and the same for Table 7.3's Jupiter rows (cf_jupiter_rows.json, cf_seed_vinf_jupiter_rows.json).
"""
import copy
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
BUDGET = {"population": 40, "neighbourhood": 8, "generations": 30, "seeds": [1, 2]}
OUTPUTS = [
    "summary.feasible", "summary.velocity_bending_deg", "summary.v_inf_out_mps",
    "summary.atmospheric_bending_deg", "summary.inclination_out_deg", "summary.flight_path_angle_deg",
    "summary.max_g_load", "summary.max_heat_flux_w_cm2", "summary.min_altitude_m", "summary.exit_reason",
    "control.altitude_m", "control.angle_of_attack_deg", "summary.evaluations", "summary.wall_s",
]


def sweep(name, velocities, cfs, seed_vinf_mps=None):
    with open(os.path.join(ROOT, "examples", "optimize_mars_9kms_waverider_hold.json")) as f:
        spec = copy.deepcopy(json.load(f)["spec"])
    spec["vehicle"]["aerodynamics"]["continuum"] = {"skin_friction_coefficient": 0.001}  # swept
    spec.update(copy.deepcopy(BUDGET))
    what = "re-optimised with skin friction"
    if seed_vinf_mps:
        # Like for like with Table 7.2: the largest delta keeping the seed's V_inf+.
        spec["objectives"] = ["max_velocity_bending", "min_inclination_error"]
        spec["constraints"]["min_v_inf_out_mps"] = seed_vinf_mps
        what += f", max delta with V_inf+ >= {seed_vinf_mps / 1000} km/s"
    job = {
        "type": "sweep",
        "name": (f"Issue 12: Table 7.2 altitude-hold rows {what}; population "
                 f"{BUDGET['population']}, {BUDGET['generations']} generations, seeds 1-2 per case"),
        "spec": {
            "base": {"type": "optimize", "spec": spec},
            "axes": [{"path": "initial_state.velocity_mps", "values": velocities},
                     {"path": "vehicle.aerodynamics.continuum.skin_friction_coefficient", "values": cfs}],
            "combine": "grid",
            "outputs": OUTPUTS,
        },
    }
    with open(os.path.join(HERE, name + ".json"), "w") as f:
        json.dump(job, f, indent=1)
        f.write("\n")


# Table 7.3's rows as the fronts fly them (examples/studies/make_fronts.py): 3200 km above Jupiter's
# mean radius, the entry angle searched where the pass reaches the atmosphere, 15 g, 6000 W/cm2.
# (V0 m/s, seed V_inf+ m/s, flight-path-angle bounds deg)
JUPITER_ROWS = [(68000.0, 32530.0, [-16.0, -14.8]), (72000.0, 43210.0, [-16.3, -15.0]),
                (76000.0, 52840.0, [-16.5, -15.2]), (80000.0, 64900.0, [-16.7, -15.4])]


def jupiter_sweep(name, cfs, seed_vinf):
    """The Jupiter rows with C_f swept: the Table 7.3 optimisation (max theta, min |delta i|) or,
    with seed_vinf, max delta with V_inf+ >= the row's seed value. The cases are zipped (each row
    its own velocity, entry-angle bounds and V_inf+ floor), C_f fastest."""
    with open(os.path.join(ROOT, "examples", "optimize_jupiter_72kms_waverider_hold.json")) as f:
        spec = copy.deepcopy(json.load(f)["spec"])
    spec["body"] = {"name": "Jupiter", "altitude_reference": "mean"}
    spec["initial_state"]["flight_path_angle_deg"] = -15.4  # inside every row's bounds
    spec["flight_path_angle_bounds_deg"] = [-16.0, -14.8]  # swept with the row
    spec["vehicle"]["aerodynamics"]["continuum"] = {"skin_friction_coefficient": 0.001}  # swept
    spec.update(copy.deepcopy(BUDGET))
    what = "Table 7.3 altitude-hold optimisation (max theta, min |delta i|)"
    if seed_vinf:
        spec["objectives"] = ["max_velocity_bending", "min_inclination_error"]
        spec["constraints"]["min_v_inf_out_mps"] = 1000.0  # swept with the row
        what = "max delta with V_inf+ >= the row's seed value"
    rows = [(v0, vinf, fpa, cf) for v0, vinf, fpa in JUPITER_ROWS for cf in cfs]
    axes = [{"path": "initial_state.velocity_mps", "values": [r[0] for r in rows]},
            {"path": "flight_path_angle_bounds_deg.0", "values": [r[2][0] for r in rows]},
            {"path": "flight_path_angle_bounds_deg.1", "values": [r[2][1] for r in rows]},
            {"path": "vehicle.aerodynamics.continuum.skin_friction_coefficient", "values": [r[3] for r in rows]}]
    if seed_vinf:
        axes.append({"path": "constraints.min_v_inf_out_mps", "values": [r[1] for r in rows]})
    job = {
        "type": "sweep",
        "name": (f"Issue 12: Table 7.3 rows above the mean radius, {what}, with skin friction; population "
                 f"{BUDGET['population']}, {BUDGET['generations']} generations, seeds 1-2 per case"),
        "spec": {"base": {"type": "optimize", "spec": spec}, "axes": axes, "combine": "zip", "outputs": OUTPUTS},
    }
    with open(os.path.join(HERE, name + ".json"), "w") as f:
        json.dump(job, f, indent=1)
        f.write("\n")


def main():
    sweep("cf_mars_9kms", [9000.0], [0.0, 0.001, 0.002])
    sweep("cf_seed_vinf_mars_9kms", [9000.0], [0.001, 0.002], seed_vinf_mps=3960.0)
    sweep("cf_mars_8_10_11kms", [8000.0, 10000.0, 11000.0], [0.001, 0.002])
    jupiter_sweep("cf_jupiter_rows", [0.0, 0.001, 0.002], seed_vinf=False)
    jupiter_sweep("cf_seed_vinf_jupiter_rows", [0.001, 0.002], seed_vinf=True)


if __name__ == "__main__":
    main()
