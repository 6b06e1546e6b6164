#!/usr/bin/python3
"""agad resolves a montecarlo's drag-tracking reference given as an optimize job id."""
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
        print("1 passed, 0 failed")
