#!/usr/bin/python3
"""Writes examples/studies/corridor_mc_mars_9kms.json (docs/validation.md, issue 12): the guided
AGA of examples/montecarlo_mars_hold_tracking.json (drag tracking of the Table 7.2 9 km/s
altitude-hold reference) flown from entry flight-path angles around the reference's, each a
Monte Carlo run with +-30 % (3 sigma) density and +-10 % (3 sigma) C_L and C_D. The reference keeps
its own entry state, so only the flown entry moves. A `sweep` over the angle of `montecarlo` runs;
the corridor is tabulated by examples/studies/tabulate.py.

  /usr/bin/python3 examples/studies/make_corridor_mc.py
  nice -n 15 build/tools/aga run examples/studies/corridor_mc_mars_9kms.json > corridor_mc.out.json
"""
import copy
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

SAMPLES = 100
SEED = 1
ANGLES = [round(-15.9 + 0.1 * k, 2) for k in range(31)]  # -15.9 ... -12.9 deg


# The band where the pass is an AGA (mean delta >= 165 deg at 100 samples), with 500 samples per
# angle: the binomial confidence interval of the fraction within the limits resolves 91-99 %. The
# samples are seeded by index, so the first 100 of each angle are those of the 100-sample run.
DENSE = ("corridor_mc_mars_9kms_500", 500, [round(-15.6 + 0.1 * k, 2) for k in range(15)])


def main():
    write("corridor_mc_mars_9kms", SAMPLES, ANGLES)
    write(*DENSE)


def write(name, samples, angles):
    with open(os.path.join(ROOT, "examples", "montecarlo_mars_hold_tracking.json")) as f:
        job = json.load(f)
    spec = copy.deepcopy(job["spec"])
    # The reference's own entry angle (its other keys are the flown spec's).
    spec["control"]["reference"]["initial_state"] = {
        "flight_path_angle_deg": spec["initial_state"]["flight_path_angle_deg"]}
    spec["samples"] = samples
    spec["seed"] = SEED
    spec["threads"] = 1
    spec["keep_samples"] = True
    # 3 sigma = 30 % density, 10 % C_L and C_D; no entry-angle dispersion: the angle is the axis.
    spec["dispersions"] = {"density_scale": 0.1, "cl_scale": 0.1 / 3.0, "cd_scale": 0.1 / 3.0}
    out = {
        "type": "sweep",
        "name": (f"Issue 12: Mars 9 km/s guided AGA corridor under dispersions, {samples} samples per angle, "
                 f"seed {SEED}"),
        "spec": {
            "base": {"type": "montecarlo", "spec": spec},
            "axes": [{"path": "initial_state.flight_path_angle_deg", "values": angles}],
            "combine": "grid",
            "outputs": ["summary.exit_reasons", "summary.max_g_load", "summary.max_heat_flux_w_cm2",
                        "summary.velocity_bending_deg", "summary.v_inf_out_mps", "samples"],
        },
    }
    with open(os.path.join(HERE, name + ".json"), "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
