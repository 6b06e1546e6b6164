#!/usr/bin/env python3
"""Generates the bad-input corpus (docs/reliability.md, "Bad-input corpus") once; the cases are
committed under cases/.

Every case is invalid by construction, so the expected outcome does not come from agad:
  * type confusion: a number replaced by a string, a string by an object, a boolean by a string,
    an array by a string, an object by a number, at every leaf of every example's spec;
  * an unknown key added to every object of the spec;
  * known attacks on a daemon and hand-written bodies (malformed JSON, deep nesting, server paths,
    meaningless magnitudes, unbounded counts).
Each file holds one request body; run_corpus.py posts them to a real agad and checks each is
answered 4xx with an error that names a field (malformed_* cases: 400 malformed_json, no field).

    python3 tests/badinput/generate.py   # rewrites tests/badinput/cases/
"""
import glob
import json
import os
import random
import re
import shutil

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
OUT = os.path.join(HERE, "cases")

# Free-text strings: any string is valid there, so an object replaces them (still invalid) but
# nothing else is derived from their values.
FREE_TEXT = {"name"}


def leaves(node, path=()):
    """(path, value) for every leaf and every object (objects also yield themselves)."""
    if isinstance(node, dict):
        yield path, node
        for k, v in node.items():
            yield from leaves(v, path + (k,))
    elif isinstance(node, list):
        if node and all(not isinstance(x, (dict, list)) for x in node):
            yield path, node  # a list of scalars is one leaf (replaced whole)
        else:
            for i, v in enumerate(node):
                yield from leaves(v, path + (i,))
    else:
        yield path, node


def set_at(doc, path, value):
    d = doc
    for p in path[:-1]:
        d = d[p]
    d[path[-1]] = value


def slug(path):
    return re.sub(r"[^A-Za-z0-9]+", "_", ".".join(str(p) for p in path)).strip("_")[:60] or "root"


def main():
    rnd = random.Random(13)
    cases = []  # (name, body text)
    examples = sorted(glob.glob(os.path.join(ROOT, "examples", "*.json")))
    by_type = {}
    for f in examples:
        job = json.load(open(f))
        by_type.setdefault(job["type"], []).append((os.path.basename(f)[:-5], job))
    # No example is an aerodb job: a small one, for its key families.
    by_type["aerodb"] = [("small", {"type": "aerodb", "spec": {
        "geometry": {"type": "waverider", "width_m": 2.0, "length_m": 5.0, "n": 0.5, "wedge_angle_deg": 5.0,
                     "shock_angle_deg": 9.0},
        "grids": {"alpha_deg": [0, 5, 10], "mach": [2, 10], "speed_ratio": [1, 10]},
        "mesh": {"streamwise_stations": 12, "spanwise_intervals": 8},
        "continuum": {"gamma": 1.4}, "free_molecular": {"sigma_n": 1.0, "sigma_t": 1.0}}}), ]
    for jtype, jobs in sorted(by_type.items()):
        for stem, job in jobs[:1]:  # one example per type: every key family, a bounded corpus
            for path, value in leaves(job["spec"], ("spec",)):
                if jtype == "corridor" and path[-1] == "flight_path_angle_deg":
                    continue  # the corridor replaces the base spec's angle in every case
                doc = json.loads(json.dumps(job))
                if isinstance(value, bool):
                    bad, how = "yes", "bool_as_string"
                elif isinstance(value, (int, float)):
                    bad, how = "not a number", "number_as_string"
                elif isinstance(value, str):
                    bad, how = {"not": "a string"}, "string_as_object"
                elif isinstance(value, list):
                    bad, how = "not an array", "array_as_string"
                elif isinstance(value, dict):
                    # The object itself: an unknown key in it, and (not for the spec) a number.
                    doc2 = json.loads(json.dumps(job))
                    if path == ("spec",):
                        doc2["spec"]["zz_unknown_key"] = 1
                    else:
                        d = doc2
                        for p in path:
                            d = d[p]
                        d["zz_unknown_key"] = 1
                    cases.append((f"{jtype}_{stem}_{slug(path)}_unknown_key", json.dumps(doc2)))
                    if path == ("spec",):
                        continue
                    bad, how = "not an object", "object_as_string"
                else:
                    continue
                set_at(doc, path, bad)
                cases.append((f"{jtype}_{stem}_{slug(path)}_{how}", json.dumps(doc)))

    simulate = json.load(open(os.path.join(ROOT, "examples", "mars_long_pass.json")))

    def sim(mut):
        d = json.loads(json.dumps(simulate))
        mut(d["spec"])
        return json.dumps(d)

    # Meaningless magnitudes, which would make a run never end (docs/service.md, "Runs that never
    # end"), at every state and vehicle number.
    for key in ["altitude_m", "velocity_mps", "latitude_deg", "longitude_deg", "flight_path_angle_deg",
                "heading_deg"]:
        for v in [5e-324, 1e308, -1e308, 1e-300]:
            if key in ("latitude_deg", "longitude_deg", "flight_path_angle_deg", "heading_deg") and abs(v) < 1:
                continue  # tiny angles are valid
            cases.append((f"simulate_initial_state_{key}_{v:g}",
                          sim(lambda s, key=key, v=v: s["initial_state"].__setitem__(key, v))))
    for key in ["mass_kg", "reference_area_m2", "nose_radius_m"]:
        for v in [5e-324, 1e308, -1.0, 0.0]:
            cases.append((f"simulate_vehicle_{key}_{v:g}", sim(lambda s, key=key, v=v: s["vehicle"].__setitem__(key, v))))
    for key, v in [("max_time_s", 1e300), ("output_interval_s", 1e-300), ("guidance_interval_s", 1e-9),
                   ("max_time_s", -1.0), ("output_interval_s", 0.0)]:
        cases.append((f"simulate_integrator_{key}_{v:g}",
                      sim(lambda s, key=key, v=v: s.setdefault("integrator", {}).__setitem__(key, v))))
    # Server files named by a spec (docs/service.md, "Files named by a spec"), each key family.
    for path in ["/dev/zero", "/etc/passwd", "/proc/self/maps", "../../etc/shadow", "/tmp"]:
        cases.append((f"simulate_aero_table_file_{slug((path,))}",
                      sim(lambda s, path=path: s["vehicle"].__setitem__("aerodynamics", {"model": "table", "file": path}))))
        cases.append((f"simulate_atmosphere_file_{slug((path,))}",
                      sim(lambda s, path=path: s.__setitem__("atmosphere", {"model": "tabulated", "file": path}))))
        cases.append((f"aerodb_mesh_path_{slug((path,))}", json.dumps(
            {"type": "aerodb", "spec": {"geometry": {"type": "mesh", "path": path, "reference_area_m2": 1, "length_m": 1}}})))
    # Unbounded counts (docs/service.md, "Work per job").
    mc = json.load(open(os.path.join(ROOT, "examples", "montecarlo_mars_steep_entry.json")))
    for v in [10**6, 10**9, -5, 0]:
        d = json.loads(json.dumps(mc)); d["spec"]["samples"] = v
        cases.append((f"montecarlo_samples_{v}", json.dumps(d)))
    # A Monte Carlo's density-profile folder (server paths; over HTTP without --data-dir no folder
    # is read), bad inline profiles, bad altitude bands and bad success criteria.
    for path in ["/etc", "../..", "/proc/self", "."]:
        d = json.loads(json.dumps(mc)); d["spec"]["dispersions"] = {"density_profiles": {"folder": path}}
        cases.append((f"montecarlo_density_profiles_folder_{slug((path,))}", json.dumps(d)))
    for name, prof in [("decreasing_altitude", {"altitude_m": [0, 2000, 1000], "density_kg_m3": [1e-2, 8e-3, 9e-3]}),
                       ("negative_density", {"altitude_m": [0, 1000], "density_kg_m3": [1e-2, -1]}),
                       ("one_row", {"altitude_m": [0], "density_kg_m3": [1e-2]}),
                       ("lengths_differ", {"altitude_m": [0, 1000, 2000], "density_kg_m3": [1e-2, 1e-3]})]:
        d = json.loads(json.dumps(mc)); d["spec"]["dispersions"] = {"density_profiles": {"profiles": [prof]}}
        cases.append((f"montecarlo_density_profiles_{name}", json.dumps(d)))
    for name, bands in [("tops_decreasing", [{"top_altitude_m": 5e4, "sigma": 0.1, "correlation_length_m": 5e3},
                                             {"top_altitude_m": 4e4, "sigma": 0.1, "correlation_length_m": 5e3}]),
                        ("empty", []), ("sigma_above_one", [{"top_altitude_m": 5e4, "sigma": 2, "correlation_length_m": 5e3}])]:
        d = json.loads(json.dumps(mc)); d["spec"]["dispersions"] = {"density_perturbation": {"bands": bands}}
        cases.append((f"montecarlo_density_perturbation_bands_{name}", json.dumps(d)))
    for key, v in [("bending_tolerance_deg", -1), ("inclination_tolerance_deg", 0), ("max_heat_flux_w_cm2", -5),
                   ("target_bending_deg", 200), ("reference", {"type": "nodes", "bank_deg": [400, 10]})]:
        d = json.loads(json.dumps(mc)); d["spec"]["success"] = {key: v}
        cases.append((f"montecarlo_success_{key}_bad", json.dumps(d)))
    opt = json.load(open(os.path.join(ROOT, "examples", "optimize_mars_9kms.json")))
    for key, v in [("population", 10**7), ("generations", 10**9), ("population", 0), ("generations", -1)]:
        d = json.loads(json.dumps(opt)); d["spec"][key] = v
        cases.append((f"optimize_{key}_{v}", json.dumps(d)))
    tour = json.load(open(os.path.join(ROOT, "examples", "tour_emj_aga.json")))
    for key, v in [("v_inf_points", 10**6), ("exit_theta_points", 10**6), ("exit_theta_points", 0),
                   ("v_inf_points", 1)]:
        d = json.loads(json.dumps(tour)); d["spec"]["sequence"][1]["capability_grid"][key] = v
        cases.append((f"tour_capability_{key}_{v}", json.dumps(d)))
    d = json.loads(json.dumps(tour)); del d["spec"]["sequence"][1]["vehicle"]
    cases.append(("tour_capability_without_vehicle", json.dumps(d)))
    grid = [1.0 + i for i in range(1000)]
    alpha = [-45.0 + 0.09 * i for i in range(1000)]
    cases.append(("aerodb_grid_1000_cubed", json.dumps({"type": "aerodb", "spec": {
        "geometry": {"type": "waverider", "width_m": 2, "length_m": 5, "n": 0.5, "wedge_angle_deg": 5,
                     "shock_angle_deg": 9},
        "grids": {"alpha_deg": alpha, "mach": grid, "speed_ratio": grid}}})))
    # The envelope.
    cases += [
        ("envelope_array_body", "[]"),
        ("envelope_string_body", '"simulate"'),
        ("envelope_missing_type", json.dumps({"spec": simulate["spec"]})),
        ("envelope_unknown_type", json.dumps({"type": "teleport", "spec": {}})),
        ("envelope_type_number", json.dumps({"type": 7, "spec": {}})),
        ("envelope_missing_spec", json.dumps({"type": "simulate"})),
        ("envelope_spec_array", json.dumps({"type": "simulate", "spec": []})),
        ("envelope_unknown_key", json.dumps({"type": "sleep", "spec": {"seconds": 0}, "priority": 9})),
        ("envelope_name_number", json.dumps({"type": "sleep", "spec": {"seconds": 0}, "name": 5})),
        ("envelope_name_too_long", json.dumps({"type": "sleep", "spec": {"seconds": 0}, "name": "n" * 300})),
        ("sleep_seconds_negative", json.dumps({"type": "sleep", "spec": {"seconds": -1}})),
        ("sleep_seconds_huge", json.dumps({"type": "sleep", "spec": {"seconds": 1e9}})),
        ("malformed_empty", ""),
        ("malformed_truncated", json.dumps(simulate)[:-7]),
        ("malformed_trailing_comma", '{"type": "sleep", "spec": {"seconds": 0},}'),
        ("malformed_nan_literal", '{"type": "sleep", "spec": {"seconds": NaN}}'),
        ("malformed_overflow_number", '{"type": "sleep", "spec": {"seconds": 1e999}}'),
        ("malformed_deep_arrays", "[" * 50000 + "]" * 50000),
        ("malformed_deep_objects", '{"a":' * 5000 + "1" + "}" * 5000),
        ("malformed_invalid_utf8", b'{"type": "sleep", "name": "\xff\xfe", "spec": {"seconds": 0}}'),
        ("malformed_single_quotes", "{'type': 'sleep'}"),
    ]
    # Deterministic, bounded: keep every hand-written case and sample the generated ones.
    names = set()
    if os.path.isdir(OUT):
        shutil.rmtree(OUT)
    os.makedirs(OUT)
    for i, (name, body) in enumerate(cases):
        base = f"{i:04d}_{name}"
        assert base not in names
        names.add(base)
        with open(os.path.join(OUT, base + ".body"), "wb") as f:
            f.write(body if isinstance(body, bytes) else body.encode("utf-8"))
    print(f"{len(cases)} cases in {OUT}")


if __name__ == "__main__":
    main()
