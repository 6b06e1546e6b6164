#!/usr/bin/python3
"""agad resolves a montecarlo's drag-tracking reference given as an optimize job id (node and altitude-hold laws)."""
import json, sys, tempfile, time, urllib.error, urllib.request

from agad_process import Agad

agad, optimize_file, montecarlo_file = sys.argv[1:4]


def post(url, doc):
    req = urllib.request.Request(url + "/v1/jobs", data=json.dumps(doc).encode(),
                                 headers={"Content-Type": "application/json"}, method="POST")
    try:
        return 202, json.load(urllib.request.urlopen(req))
    except urllib.error.HTTPError as e:
        return e.code, json.load(e)


def wait(url, job_id):
    for _ in range(2400):
        st = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{job_id}"))
        if st["status"] in ("succeeded", "failed", "cancelled"):
            return st
        time.sleep(0.05)
    raise AssertionError("job did not finish")


with tempfile.TemporaryDirectory() as d:
    with Agad(agad, d) as daemon:
        url = daemon.url
        opt = json.load(open(optimize_file))
        opt["spec"].update({"population": 12, "generations": 3, "nodes": 4, "neighbourhood": 3})
        opt["spec"].pop("seeds", None)
        opt["spec"]["seed"] = 7
        code, doc = post(url, opt)
        assert code == 202, doc
        opt_id = doc["id"]
        mc = json.load(open(montecarlo_file))
        mc["spec"]["samples"] = 4
        mc["spec"]["control"]["reference"] = {"job": opt_id}
        code, doc = post(url, mc)  # the optimize job is not finished yet (or just finished)
        if code == 400:
            assert doc["error"]["field"] == "spec.control.reference.job", doc
        assert wait(url, opt_id)["status"] == "succeeded"
        code, doc = post(url, mc)
        assert code == 202, doc
        st = wait(url, doc["id"])
        assert st["status"] == "succeeded", st
        stored = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{doc['id']}/result"))
        ref = stored["spec"]["control"]["reference"]
        opt_result = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{opt_id}/result"))
        assert ref["bank_deg"] == opt_result["control"]["bank_deg"], (ref, opt_result["control"])
        for bad, why in (("nope", "no job"), (doc["id"], "not an optimize job")):
            mc["spec"]["control"]["reference"] = {"job": bad}
            code, err = post(url, mc)
            assert code == 400 and err["error"]["field"] == "spec.control.reference.job", err
            assert why in err["error"]["message"], err
        # The altitude-hold law: the optimize job's `altitude_hold` control becomes the reference.
        hold = dict(opt)
        hold["spec"] = dict(opt["spec"])
        hold["spec"].update({"law": "altitude_hold", "altitude_bounds_m": [50000.0, 70000.0],
                             "exit_theta_bounds_deg": [20.0, 60.0], "population": 8, "generations": 2})
        hold["spec"]["vehicle"] = dict(hold["spec"]["vehicle"])
        hold["spec"]["vehicle"]["aerodynamics"] = {"model": "constant", "cl": 0.25, "cd": 0.05}
        code, doc = post(url, hold)
        assert code == 202, doc
        hold_id = doc["id"]
        assert wait(url, hold_id)["status"] == "succeeded"
        mc = json.load(open(montecarlo_file))
        mc["spec"]["samples"] = 2
        mc["spec"]["vehicle"] = hold["spec"]["vehicle"]
        mc["spec"]["control"]["reference"] = {"job": hold_id}
        code, doc = post(url, mc)
        assert code == 202, doc
        assert wait(url, doc["id"])["status"] == "succeeded"
        stored = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{doc['id']}/result"))
        hold_result = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{hold_id}/result"))
        ref = stored["spec"]["control"]["reference"]
        assert ref["type"] == "altitude_hold", ref
        assert ref["altitude_m"] == hold_result["control"]["altitude_m"], (ref, hold_result["control"])
        print("2 passed, 0 failed")
