#!/usr/bin/env python3
"""The repository stands alone: a clone with nothing beside it must build, test and be read.

- No user-facing file (README, docs, examples, kernels/, clients, api/, scripts, CI) names a path
  outside the repository (a sibling folder of the clone, a machine's /work/... folder) or a
  contract document that is not in the repository (docs/api.md and api/openapi.yaml are the
  reference); the pattern `outside` below lists them.
- No test reads AGA_SHARED_DIR (a folder outside the repository).
- Every kernel fixture in tests/data/kernels has the md5 its README and md5sums.txt give.
"""
import hashlib
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
failures = []

outside = re.compile(r"\.\./shared|CONTRACT\.md|/work/")
user_facing = ["README.md", "docs", "examples", "kernels", "clients", "api/openapi.yaml", "scripts", ".ci"]
text_ext = (".md", ".json", ".yaml", ".yml", ".py", ".sh", ".tm", ".template", ".txt", "")
for entry in user_facing:
    path = os.path.join(root, entry)
    files = [path] if os.path.isfile(path) else [
        os.path.join(d, f) for d, _, fs in os.walk(path) for f in fs if os.path.splitext(f)[1] in text_ext]
    for f in files:
        if "__pycache__" in f:
            continue
        with open(f, encoding="utf-8", errors="replace") as fh:
            for n, line in enumerate(fh, 1):
                if outside.search(line):
                    failures.append("%s:%d points outside the repository: %s" % (os.path.relpath(f, root), n, line.strip()))

for d, _, fs in os.walk(os.path.join(root, "tests")):
    for f in fs:
        if f.endswith((".cpp", ".hpp", ".txt", ".py")) and f != os.path.basename(__file__):
            with open(os.path.join(d, f), encoding="utf-8", errors="replace") as fh:
                if "AGA_SHARED_DIR" in fh.read():
                    failures.append("%s still reads AGA_SHARED_DIR" % os.path.relpath(os.path.join(d, f), root))

kernels = os.path.join(root, "tests", "data", "kernels")
with open(os.path.join(kernels, "README.md"), encoding="utf-8") as fh:
    readme = dict((name, md5) for md5, name in re.findall(r"^([0-9a-f]{32})  (\S+)$", fh.read(), re.M))
with open(os.path.join(kernels, "md5sums.txt"), encoding="utf-8") as fh:
    listed = dict((name, md5) for md5, name in re.findall(r"^([0-9a-f]{32})  (\S+)$", fh.read(), re.M))
present = sorted(f for f in os.listdir(kernels) if f not in ("README.md", "md5sums.txt"))
if sorted(readme) != present or sorted(listed) != present:
    failures.append("tests/data/kernels: files %s, README lists %s, md5sums.txt lists %s" % (present, sorted(readme), sorted(listed)))
for name in present:
    with open(os.path.join(kernels, name), "rb") as fh:
        md5 = hashlib.md5(fh.read()).hexdigest()
    for what, table in (("README.md", readme), ("md5sums.txt", listed)):
        if table.get(name) != md5:
            failures.append("tests/data/kernels/%s: md5 %s, %s says %s" % (name, md5, what, table.get(name)))

for f in failures:
    print(f)
print("standalone: %d kernel fixtures checked, %d problems" % (len(present), len(failures)))
sys.exit(1 if failures else 0)
