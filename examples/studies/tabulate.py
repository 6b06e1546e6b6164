#!/usr/bin/python3
"""Tabulates the issue-12 studies of docs/validation.md from their `aga run` result documents.

  /usr/bin/python3 examples/studies/tabulate.py front RESULT.json [SEED_VINF_KMS SEED_DELTA_DEG]
  /usr/bin/python3 examples/studies/tabulate.py cf RESULT.json
  /usr/bin/python3 examples/studies/tabulate.py corridor RESULT.json [MAX_G MAX_Q_W_CM2 FRACTION]
  /usr/bin/python3 examples/studies/tabulate.py converge RESULT.json...   (a sweep over generations,
                                                  or optimize results, one per budget)
"""
import json
import sys


def rows(result):
    t = result["table"]
    return [dict(zip(t["columns"], r)) for r in t["rows"]]


def fmt(v, f="{:.2f}"):
    return "—" if v is None else f.format(v)


def front(result, seed_vinf=None, seed_delta=None):
    print("| V∞⁺ floor (km/s) | feasible | δ (deg) | V∞⁺ (km/s) | θ (deg) | i (deg) | γ0 (deg) | hold (km) "
          "| α (deg) | peak g | peak q (W/cm²) | evaluations |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    best_at_seed = None
    for r in rows(result):
        if r["status"] != "succeeded":
            print(f"| {r['constraints.min_v_inf_out_mps'] / 1000:.2f} | failed: {r['error']} |")
            continue
        floor = r["constraints.min_v_inf_out_mps"] / 1000
        alt = r["control.altitude_m"]
        print(f"| {floor:.2f} | {r['summary.feasible']} | {fmt(r['summary.velocity_bending_deg'])} "
              f"| {fmt(r['summary.v_inf_out_mps'] and r['summary.v_inf_out_mps'] / 1000, '{:.3f}')} "
              f"| {fmt(r['summary.atmospheric_bending_deg'], '{:.1f}')} | {fmt(r['summary.inclination_out_deg'])} "
              f"| {fmt(r['summary.flight_path_angle_deg'], '{:.3f}')} | {fmt(alt and alt / 1000, '{:.1f}')} "
              f"| {fmt(r['control.angle_of_attack_deg'])} | {fmt(r['summary.max_g_load'])} "
              f"| {fmt(r['summary.max_heat_flux_w_cm2'], '{:.0f}')} | {r['summary.evaluations']} |")
        if seed_vinf is not None and r["summary.feasible"] and r["summary.v_inf_out_mps"] >= seed_vinf * 1000 - 0.5:
            d = r["summary.velocity_bending_deg"]
            best_at_seed = d if best_at_seed is None else max(best_at_seed, d)
    if seed_vinf is not None:
        verdict = ("no feasible point at or above the seed's V∞⁺" if best_at_seed is None else
                   f"best feasible δ at V∞⁺ ≥ {seed_vinf} km/s: {best_at_seed:.2f}° against the seed's "
                   f"{seed_delta}° — the seed's point is {'dominated' if best_at_seed > seed_delta else 'not dominated'}")
        print(f"\n{verdict}")


def cf(result):
    print("| V0 (km/s) | C_f | feasible | δ (deg) | V∞⁺ (km/s) | θ (deg) | γ0 (deg) | hold (km) | α (deg) | peak g "
          "| peak q (W/cm²) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows(result):
        if r["status"] != "succeeded":
            print(f"| failed: {r['error']} |")
            continue
        alt = r["control.altitude_m"]
        v = r["summary.v_inf_out_mps"]
        print(f"| {r['initial_state.velocity_mps'] / 1000:.0f} "
              f"| {r['vehicle.aerodynamics.continuum.skin_friction_coefficient']} | {r['summary.feasible']} "
              f"| {fmt(r['summary.velocity_bending_deg'])} | {fmt(v and v / 1000, '{:.3f}')} "
              f"| {fmt(r['summary.atmospheric_bending_deg'], '{:.1f}')} | {fmt(r['summary.flight_path_angle_deg'], '{:.3f}')} "
              f"| {fmt(alt and alt / 1000, '{:.1f}')} | {fmt(r['control.angle_of_attack_deg'])} "
              f"| {fmt(r['summary.max_g_load'])} | {fmt(r['summary.max_heat_flux_w_cm2'], '{:.0f}')} |")


def clopper_pearson(k, n, level=0.95):
    """The exact (Clopper-Pearson) binomial confidence interval of k successes in n trials."""
    from scipy.stats import beta
    a = 1.0 - level
    lo = 0.0 if k == 0 else beta.ppf(a / 2, k, n - k + 1)
    hi = 1.0 if k == n else beta.ppf(1 - a / 2, k + 1, n - k)
    return lo, hi


def corridor(result, max_g=15.0, max_q=500.0, fraction=0.99):
    print("| γ0 (deg) | samples | exited | within 15 g and 500 W/cm² (exited) | fraction | 95 % interval "
          "| δ mean (deg) | V∞⁺ mean (km/s) | peak g max | peak q max (W/cm²) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    fractions, intervals = [], []
    for r in rows(result):
        fpa = r["initial_state.flight_path_angle_deg"]
        if r["status"] != "succeeded":
            print(f"| {fpa} | failed: {r['error']} |")
            continue
        s = r["samples"]
        n = len(s)
        exited = [x for x in s if x["exit_reason"] == "exited_atmosphere" and x.get("v_inf_out_mps") is not None]
        ok = [x for x in exited if x["max_g_load"] <= max_g and x["max_heat_flux_w_cm2"] <= max_q]
        frac = len(ok) / n
        fractions.append((fpa, frac))
        intervals.append((fpa, *clopper_pearson(len(ok), n)))
        d = r["summary.velocity_bending_deg"] or {}
        v = r["summary.v_inf_out_mps"] or {}
        g = r["summary.max_g_load"] or {}
        q = r["summary.max_heat_flux_w_cm2"] or {}
        lo, hi = clopper_pearson(len(ok), n)
        print(f"| {fpa:.2f} | {n} | {len(exited)} | {len(ok)} | {frac:.3f} | {lo:.3f}-{hi:.3f} | {fmt(d.get('mean'))} "
              f"| {fmt(v.get('mean') and v.get('mean') / 1000, '{:.3f}')} | {fmt(g.get('max'))} | {fmt(q.get('max'), '{:.0f}')} |")
    for frac_min in sorted({fraction, 0.95, 0.90}, reverse=True):
        bands, cur = [], []
        for fpa, frac in fractions:
            if frac >= frac_min:
                cur.append(fpa)
            elif cur:
                bands.append(cur)
                cur = []
        if cur:
            bands.append(cur)
        text = ", ".join(f"{b[0]:.2f}° to {b[-1]:.2f}°" if len(b) > 1 else f"{b[0]:.2f}° alone" for b in bands)
        print(f"\nγ0 with ≥ {frac_min:.0%} of the samples exiting within the limits: {text or 'none'}")
    for frac_min in sorted({fraction, 0.95, 0.90}, reverse=True):
        above = [f"{fpa:.2f}" for fpa, lo, hi in intervals if lo >= frac_min]
        below = [f"{fpa:.2f}" for fpa, lo, hi in intervals if hi < frac_min]
        print(f"\n{frac_min:.0%} at 95 % confidence: above at {', '.join(above) or 'none'}; "
              f"below at {', '.join(below) or 'none'}")


def converge(paths):
    """Best feasible delta against the number of generations: the rows of a sweep over
    `generations`, or one optimize result per budget."""
    print("| generations | evaluations | feasible | δ (deg) | V∞⁺ (km/s) | θ (deg) | i (deg) | γ0 (deg) | hold (km) "
          "| α (deg) | peak g | peak q (W/cm²) | islands' best δ (deg) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    out = []
    for path in paths:
        with open(path) as f:
            result = json.load(f)
        if "table" in result:
            out += [(r["generations"], r) for r in rows(result)]
            continue
        s, c = result["summary"], result["control"]
        r = {"status": "succeeded", "summary.evaluations": s["evaluations"], "summary.feasible": s["feasible"],
             "control.altitude_m": c.get("altitude_m"), "control.angle_of_attack_deg": c.get("angle_of_attack_deg")}
        for k in ["velocity_bending_deg", "v_inf_out_mps", "atmospheric_bending_deg", "inclination_out_deg",
                  "flight_path_angle_deg", "max_g_load", "max_heat_flux_w_cm2"]:
            r["summary." + k] = s.get(k)
        r["islands"] = ", ".join(fmt(i.get("best_objectives", {}).get("max_velocity_bending")) for i in result["islands"])
        out.append((result["spec"]["generations"], r))
    for g, r in sorted(out, key=lambda x: x[0]):
        if r["status"] != "succeeded":
            print(f"| {g} | failed: {r['error']} |")
            continue
        alt = r["control.altitude_m"]
        v = r["summary.v_inf_out_mps"]
        print(f"| {g} | {r['summary.evaluations']} | {r['summary.feasible']} | {fmt(r['summary.velocity_bending_deg'])} "
              f"| {fmt(v and v / 1000, '{:.3f}')} | {fmt(r['summary.atmospheric_bending_deg'], '{:.1f}')} "
              f"| {fmt(r['summary.inclination_out_deg'])} | {fmt(r['summary.flight_path_angle_deg'], '{:.3f}')} "
              f"| {fmt(alt and alt / 1000, '{:.1f}')} | {fmt(r['control.angle_of_attack_deg'])} "
              f"| {fmt(r['summary.max_g_load'])} | {fmt(r['summary.max_heat_flux_w_cm2'], '{:.0f}')} "
              f"| {r.get('islands', '—')} |")


def main():
    kind = sys.argv[1]
    if kind == "converge":
        converge(sys.argv[2:])
        return
    path = sys.argv[2]
    with open(path) as f:
        result = json.load(f)
    extra = [float(x) for x in sys.argv[3:]]
    {"front": front, "cf": cf, "corridor": corridor}[kind](result, *extra)


if __name__ == "__main__":
    main()
