#!/usr/bin/env python3
"""The layering and habits of docs/architecture.md ("Layers", "Contexts"), checked on the sources:

- core/ includes no JSON, no ephemeris and no file I/O (it parses streams its callers open);
- server/ includes no job type's settings or result shape (the simulate spec and summary, the
  controls, the aerodynamics JSON, the job factories), only the job model;
- api/src/jobs/patch.cpp is under 400 lines;
- no function in api/ or core/ is over 150 lines (Universal Ctags' `end:` field);
- threads are started only by core's executor and agad's worker pool, HTTP poller and signal
  waiter (THREAD_OWNERS);
- no `thread_local` in api/ or server/: what a reader, a runner or a request needs is an argument
  (docs/architecture.md, "Contexts");
- the job interface is typed: no member of JobDef or JobType (api/include/aga/api/job.hpp) is a
  function from a JSON spec to JSON (a type reads its spec into settings once, and runs those);
- no history in the code: no tracker numbers, working-branch names or a contract document that is
  not in the repository (comments say why; history belongs in commit messages, and the
  user-facing reference is docs/api.md).

Usage: check_architecture.py SOURCE_DIR [--ctags PATH]. Prints every violation and exits 1 if any.
"""
import argparse
import pathlib
import re
import shutil
import subprocess
import sys

CXX = {".cpp", ".hpp", ".h", ".cc"}
MAX_FUNCTION_LINES = 150
MAX_PATCH_LINES = 399

# What core may not use: a JSON library, the ephemeris, or anything that opens a file.
CORE_FORBIDDEN = [
    (re.compile(r'#\s*include\s*[<"](nlohmann/|json)'), "a JSON header"),
    (re.compile(r"\bnlohmann::"), "JSON"),
    (re.compile(r'#\s*include\s*[<"]aga/ephemeris/'), "an ephemeris header"),
    (re.compile(r"\bephemeris::"), "the ephemeris"),
    (re.compile(r"#\s*include\s*<(fstream|filesystem)>"), "a file I/O header"),
    (re.compile(r"\bstd::(i|o)?fstream\b|\bstd::filesystem::"), "file I/O"),
    (re.compile(r"\b(fopen|freopen|fread|fwrite|fprintf|fputs|fgets)\s*\("), "C file I/O"),
    (re.compile(r"(^|[^\w.>])::?open\s*\(|\bmmap\s*\("), "POSIX file I/O"),
]

# The api headers that carry a job type's settings or result document.
RESULT_SHAPE_HEADERS = ["simulate_spec.hpp", "control_spec.hpp", "aero_json.hpp", "jobs.hpp"]
SERVER_FORBIDDEN = [
    (re.compile(r'#\s*include\s*"aga/api/(' + "|".join(map(re.escape, RESULT_SHAPE_HEADERS)) + ')"'),
     "a job type's settings or result header"),
    (re.compile(r'#\s*include\s*"[^"]*api/src/'), "an api source"),
    (re.compile(r"\b(summary_json|PassSummary|SimulateSpec|SimulationResult)\b"), "a job type's result type"),
]


# State carried past the argument lists (the job layer's contexts, the HTTP layer's requests).
THREAD_LOCAL = [(re.compile(r"\bthread_local\b"), "thread_local state (pass a context instead)")]

# History instead of reasons: tracker numbers (the word for a tracker entry followed by its number),
# the names of working branches, and a contract document that is not in the repository. The
# patterns are assembled from parts so that this file does not match them itself.
_TRACKER = "[Ii]" + "ssues?"
_OUTSIDE_DOC = "CON" + "TRACT"
HISTORY = re.compile(r"\b" + _TRACKER + r" \d+|\b" + _OUTSIDE_DOC + r"(\.md)?\b|\bh-(studies|perf|store|stepper|exec|comments|lead)\b")
HISTORY_FOLDERS = ["core", "ephemeris", "api", "server", "tools", "tests", "bench", "fuzz", "clients",
                   "scripts", "web", "kernels", "cmake"]
HISTORY_SUFFIXES = CXX | {".py", ".sh", ".txt", ".cmake", ".js", ".mjs", ".html", ".css", ".yaml"}
# The standalone test's own pattern names the paths it forbids.
HISTORY_EXEMPT = {"tests/standalone/test_standalone.py"}


def history_references(root, problems):
    files = [root / "CMakeLists.txt", root / ".ci" / "run"]
    for folder in HISTORY_FOLDERS:
        base = root / folder
        if base.is_dir():
            files += [p for p in base.rglob("*")
                      if p.is_file() and p.suffix in HISTORY_SUFFIXES and "node_modules" not in p.parts]
    for path in sorted(set(files)):
        rel = str(path.relative_to(root))
        if not path.is_file() or rel in HISTORY_EXEMPT:
            continue
        for no, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if HISTORY.search(line):
                problems.append(f"{rel}:{no}: history in the code (say why, cite docs/api.md): {line.strip()}")


def sources(root, folder):
    base = root / folder
    return sorted(p for p in base.rglob("*") if p.is_file() and p.suffix in CXX)


def strip_comments(text):
    # Line comments only (enough for these patterns; a block comment would need a real lexer).
    return [re.sub(r"//.*$", "", line) for line in text.splitlines()]


def scan(root, folder, rules, problems):
    for path in sources(root, folder):
        for no, line in enumerate(strip_comments(path.read_text(errors="replace")), 1):
            for pattern, what in rules:
                if pattern.search(line):
                    problems.append(f"{path.relative_to(root)}:{no}: {folder}/ uses {what}: {line.strip()}")


# Threads are started in one place for computations, aga::parallel_for (core/src/executor.cpp), so
# that work distribution, failures and cancellation follow one rule (aga/executor.hpp). The
# services with threads of their own: agad's worker pool (its workers and lease heartbeat), the
# HTTP poller, and agad's signal waiter (server/main.cpp: one thread blocked in sigwait() for the
# daemon's life and woken through its native handle with pthread_kill, not work to distribute),
# agad's Slurm hand-over thread (server/src/slurm_executor.cpp: sbatch and scancel, one at a time)
# and `aga task`'s signal waiter (tools/aga_task.cpp, as agad's).
# Tests, benchmarks and fuzzers drive threads of their own to exercise concurrency.
THREAD_FOLDERS = ["core", "api", "ephemeris", "server", "tools"]
THREAD_OWNERS = {
    "core/src/executor.cpp",
    "server/src/worker_pool.cpp",
    "server/include/aga/server/worker_pool.hpp",
    "server/src/guarded_http.cpp",
    "server/src/guarded_http.hpp",
    "server/main.cpp",
    "server/src/slurm_executor.cpp",
    "server/include/aga/server/slurm_executor.hpp",
    "tools/aga_task.cpp",
}
# A thread object or a thread started otherwise; std::thread's static hardware_concurrency() and
# its id type start nothing.
THREAD_START = re.compile(
    r"\bstd::j?thread\b(?!::(hardware_concurrency|id)\b)|\bstd::async\s*\(|\bpthread_create\s*\(")


def thread_starts(root, problems):
    for folder in THREAD_FOLDERS:
        for path in sources(root, folder):
            rel = path.relative_to(root).as_posix()
            if rel in THREAD_OWNERS:
                continue
            for no, line in enumerate(strip_comments(path.read_text(errors="replace")), 1):
                if THREAD_START.search(line):
                    problems.append(f"{rel}:{no}: starts a thread outside aga::parallel_for "
                                    f"(core/src/executor.cpp): {line.strip()}")


# A job type reads its spec into typed settings (JobDef<Spec>::read) and works on those; a member
# from JSON to JSON would let a type re-read its spec wherever it goes.
JSON_TO_JSON = re.compile(r"std::function<\s*(nlohmann::)?json\s*\(\s*const\s+(nlohmann::)?json\s*&")


def job_interface(root, problems):
    path = root / "api/include/aga/api/job.hpp"
    text = "\n".join(strip_comments(path.read_text()))
    found = 0
    for name in ("JobDef", "JobType"):
        m = re.search(r"\bstruct " + name + r" \{(.*?)\n\};", text, re.S)
        if not m:
            problems.append(f"api/include/aga/api/job.hpp: struct {name} not found")
            continue
        found += 1
        for line in m.group(1).splitlines():
            if JSON_TO_JSON.search(line):
                problems.append(f"api/include/aga/api/job.hpp: {name} has a JSON-to-JSON member: {line.strip()}")
    return found


def long_functions(root, ctags):
    out = subprocess.run(
        [ctags, "--languages=C++", "--map-C++=+.hpp", "--kinds-C++=f", "--fields=+ne", "-o", "-", "-R", "api", "core"],
        cwd=root, check=True, capture_output=True, text=True).stdout
    found, total = [], 0
    for row in out.splitlines():
        cols = row.split("\t")
        fields = dict(c.split(":", 1) for c in cols[3:] if ":" in c)
        if "line" not in fields or "end" not in fields:
            continue
        total += 1
        n = int(fields["end"]) - int(fields["line"]) + 1
        if n > MAX_FUNCTION_LINES:
            found.append(f"{cols[1]}:{fields['line']}: {cols[0]} is {n} lines (at most {MAX_FUNCTION_LINES})")
    return found, total


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("source_dir")
    ap.add_argument("--ctags", default=shutil.which("ctags") or "ctags")
    args = ap.parse_args()
    root = pathlib.Path(args.source_dir).resolve()
    problems = []
    scan(root, "core", CORE_FORBIDDEN, problems)
    scan(root, "server", SERVER_FORBIDDEN, problems)
    scan(root, "api", THREAD_LOCAL, problems)
    scan(root, "server", THREAD_LOCAL, problems)
    history_references(root, problems)
    thread_starts(root, problems)
    job_interface(root, problems)
    patch = root / "api/src/jobs/patch.cpp"
    n = len(patch.read_text().splitlines())
    if n > MAX_PATCH_LINES:
        problems.append(f"api/src/jobs/patch.cpp is {n} lines (under 400 asked)")
    if not shutil.which(args.ctags):
        problems.append(f"'{args.ctags}' not found: install universal-ctags (scripts/setup.sh)")
    else:
        found, total = long_functions(root, args.ctags)
        if total < 100:  # ctags that reads nothing would pass every function
            problems.append(f"ctags found only {total} functions with an end line in api/ and core/")
        problems += found
    for p in problems:
        print(p)
    print(f"architecture: {len(problems)} violation(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
