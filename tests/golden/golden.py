#!/usr/bin/env python3
"""Golden-document test: run one example with `aga run` and compare its result document with the
recorded one (tests/golden/documents/NAME.json).

Numbers are compared exactly (moving code between layers must not change a result) unless the
manifest gives the example a `rel_tol` (where the order of evaluation legitimately changes). Keys
listed in EXCLUDED hold values that differ from run to run or machine to machine and are not
results.

  golden.py check  --aga AGA --examples DIR --documents DIR --manifest FILE --kernel-dir DIR NAME
  golden.py record --aga AGA --examples DIR --documents DIR --manifest FILE --kernel-dir DIR [NAME...]
  golden.py complete --examples DIR --documents DIR --manifest FILE
  golden.py diff   --aga AGA --examples DIR --documents DIR --manifest FILE --kernel-dir DIR [NAME...]
      (every difference between the recorded document and a new run, without a limit: keys whose
      value changed, keys removed and keys added, listed separately; for reviewing a re-recording.
      --out FILE also writes each new document to FILE/NAME.json)
"""
import argparse
import json
import math
import os
import subprocess
import sys

# wall_s: the wall-clock time of a montecarlo or optimize run (varies with load).
# threads: montecarlo's worker count, min(spec, hardware threads): it depends on the machine; the
#          samples do not (each sample's draw is seeded by its index).
# evaluations_per_s: an optimisation's evaluations over its wall time (varies with load as wall_s).
EXCLUDED = {"wall_s", "threads", "evaluations_per_s"}


def load_manifest(path):
    with open(path) as f:
        return json.load(f)["examples"]


def run_example(args, name, entry):
    cmd = [args.aga]
    for k in entry.get("kernels", []):
        cmd += ["--kernels", os.path.join(args.kernel_dir, k)]
    cmd += ["run", os.path.join(args.examples, name + ".json"), "--quiet"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stderr}")
    return json.loads(p.stdout)


def compare(a, b, rel_tol, path, diffs, added=None):
    """Differences of b (new) from a (recorded) into diffs; with `added` a list, keys only in the
    new document go there instead (an entry recorded before keys were added: every recorded
    value must still be identical)."""
    if len(diffs) >= 20:
        return
    if isinstance(a, dict) and isinstance(b, dict):
        ka = {k for k in a if k not in EXCLUDED}
        kb = {k for k in b if k not in EXCLUDED}
        for k in sorted(ka ^ kb):
            if k in kb and added is not None:
                added.append(f"{path}/{k}")
            else:
                diffs.append(f"{path}/{k}: only in {'recorded' if k in ka else 'new'} document")
        for k in sorted(ka & kb):
            compare(a[k], b[k], rel_tol, f"{path}/{k}", diffs, added)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            diffs.append(f"{path}: {len(a)} recorded items, {len(b)} new")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            compare(x, y, rel_tol, f"{path}/{i}", diffs, added)
    elif isinstance(a, bool) or isinstance(b, bool) or not (
            isinstance(a, (int, float)) and isinstance(b, (int, float))):
        if type(a) is not type(b) or a != b:
            diffs.append(f"{path}: recorded {json.dumps(a)[:80]}, new {json.dumps(b)[:80]}")
    else:
        if isinstance(a, int) and isinstance(b, int):
            same = a == b
        elif rel_tol == 0.0:
            same = a == b and type(a) is type(b)
        else:
            same = type(a) is type(b) and math.isclose(a, b, rel_tol=rel_tol, abs_tol=0.0)
        if not same:
            diffs.append(f"{path}: recorded {a!r}, new {b!r}")


def walk(a, b, path, changed, removed, added):
    """Every difference between a (recorded) and b (new), no limit; EXCLUDED keys skipped."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in EXCLUDED:
                continue
            if k not in b:
                removed.append(f"{path}/{k}")
            elif k not in a:
                added.append(f"{path}/{k}")
            else:
                walk(a[k], b[k], f"{path}/{k}", changed, removed, added)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            walk(x, y, f"{path}/{i}", changed, removed, added)
    elif type(a) is not type(b) or a != b:
        changed.append(f"{path}: recorded {json.dumps(a)[:100]}, new {json.dumps(b)[:100]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["check", "record", "complete", "diff"])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--aga")
    ap.add_argument("--examples", required=True)
    ap.add_argument("--documents", required=True)
    ap.add_argument("--manifest", required=True)
    ap.add_argument("--kernel-dir", default="")
    ap.add_argument("--out", default="", help="diff: also write each new document to this folder")
    args = ap.parse_args()
    manifest = load_manifest(args.manifest)

    if args.mode == "complete":
        # Every example has a manifest entry and a recorded document, and nothing is left over.
        examples = {f[:-5] for f in os.listdir(args.examples) if f.endswith(".json")}
        documents = {f[:-5] for f in os.listdir(args.documents) if f.endswith(".json")}
        bad = [f"{n}: example without a manifest entry" for n in sorted(examples - set(manifest))]
        bad += [f"{n}: manifest entry without an example" for n in sorted(set(manifest) - examples)]
        bad += [f"{n}: example without a recorded document" for n in sorted(examples - documents)]
        bad += [f"{n}: recorded document without an example" for n in sorted(documents - examples)]
        if bad:
            sys.exit("\n".join(bad))
        print(f"{len(examples)} examples, each with a manifest entry and a recorded document")
        return

    names = args.names or sorted(manifest)
    for name in names:
        entry = manifest[name]
        doc = run_example(args, name, entry)
        path = os.path.join(args.documents, name + ".json")
        if args.mode == "record":
            with open(path, "w") as f:
                json.dump(doc, f, indent=1, sort_keys=True)
                f.write("\n")
            print(f"recorded {path}")
            continue
        if args.mode == "diff":
            if args.out:
                os.makedirs(args.out, exist_ok=True)
                with open(os.path.join(args.out, name + ".json"), "w") as f:
                    json.dump(doc, f, indent=1, sort_keys=True)
                    f.write("\n")
            if not os.path.exists(path):
                print(f"== {name}: no recorded document (new example)")
                continue
            with open(path) as f:
                recorded = json.load(f)
            changed, removed, added = [], [], []
            walk(recorded, doc, "", changed, removed, added)
            print(f"== {name}: {len(changed)} changed, {len(removed)} removed, {len(added)} added")
            for title, rows in (("changed", changed), ("removed", removed), ("added", added)):
                for r in rows:
                    print(f"  {title} {r}")
            continue
        with open(path) as f:
            recorded = json.load(f)
        rel_tol = float(entry.get("rel_tol", 0.0))
        diffs = []
        # added_keys_pending: the document was recorded before keys were added to the results (see
        # the entry's reason); the new keys are listed, every recorded one must match.
        pending = entry.get("added_keys_pending")
        added = [] if pending else None
        compare(recorded, doc, rel_tol, "", diffs, added)
        if added:
            print(f"{name}: NOT re-recorded ({pending}); {len(added)} keys only in the new document "
                  "(not checked): " + ", ".join(added[:40]))
        if diffs:
            sys.exit(f"{name}: the result document differs from {path} "
                     f"({'identical' if rel_tol == 0 else f'rel_tol {rel_tol}'} required):\n  "
                     + "\n  ".join(diffs))
        print(f"{name}: " + ("every recorded value identical" if added else "identical to the recorded document")
              + ("" if rel_tol == 0 else f" within {rel_tol} relative"))


if __name__ == "__main__":
    main()
