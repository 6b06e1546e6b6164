#!/usr/bin/python3
"""Writes the skin-friction studies of docs/validation.md (issue 12): the Table 7.2 altitude-hold
optimisations (examples/optimize_mars_9kms_waverider_hold.json, its objectives max theta and min
|delta i|, 15 g, 500 W/cm2) re-optimised with the waverider's continuum skin-friction coefficient
C_f = 0.001 and 0.002 (the seed's method has none), one planner run per case.

  /usr/bin/python3 examples/studies/make_cf.py
  nice -n 15 build/tools/aga run examples/studies/cf_mars_9kms.json > cf_mars_9kms.out.json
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


def main():
    sweep("cf_mars_9kms", [9000.0], [0.0, 0.001, 0.002])
    sweep("cf_seed_vinf_mars_9kms", [9000.0], [0.001, 0.002], seed_vinf_mps=3960.0)
    sweep("cf_mars_8_10_11kms", [8000.0, 10000.0, 11000.0], [0.001, 0.002])


if __name__ == "__main__":
    main()
