"""Command line: python3 -m aga_client [--url URL] [--token TOKEN] COMMAND ...

    python3 -m aga_client submit examples/mars_9kms.json --wait
    python3 -m aga_client list --status running
    python3 -m aga_client trajectory ID --format csv > t.csv

The URL and token default to $AGA_URL (else http://127.0.0.1:8470) and $AGA_TOKEN. Exit
status: 0 success, 1 a job that failed or was cancelled (or a timeout), 2 a request the daemon
rejected, 3 the daemon could not be reached.
"""
import argparse
import json
import os
import sys

from .client import DEFAULT_URL, AgaError, Client


def _print(doc):
    json.dump(doc, sys.stdout, indent=2, sort_keys=True)
    sys.stdout.write("\n")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="aga-client", description="Client for agad, the AGA job daemon.")
    ap.add_argument("--url", default=os.environ.get("AGA_URL", DEFAULT_URL))
    ap.add_argument("--token", default=os.environ.get("AGA_TOKEN"))
    sub = ap.add_subparsers(dest="command", required=True)

    s = sub.add_parser("submit", help="submit a job file (JSON); prints the id, or the result with --wait")
    s.add_argument("file", help="job file {type, name, spec}, or - for stdin")
    s.add_argument("--wait", action="store_true", help="wait and print the result document")
    s.add_argument("--name")
    s.add_argument("--idempotency-key")
    s.add_argument("--timeout", type=float)
    s.add_argument("--no-progress", action="store_true")

    for cmd in ("status", "result", "cancel", "delete"):
        sub.add_parser(cmd).add_argument("id")
    w = sub.add_parser("wait")
    w.add_argument("id")
    w.add_argument("--timeout", type=float)
    w.add_argument("--no-progress", action="store_true")
    t = sub.add_parser("trajectory")
    t.add_argument("id")
    t.add_argument("--format", choices=("json", "csv"), default="json")
    ls = sub.add_parser("list")
    ls.add_argument("--status")
    ls.add_argument("--type")
    ls.add_argument("--limit", type=int)
    rs = sub.add_parser("results")
    rs.add_argument("--type")
    rs.add_argument("--body")
    rs.add_argument("--name")
    rs.add_argument("--exit-reason")
    rs.add_argument("--limit", type=int)
    sub.add_parser("health")
    sub.add_parser("version")

    args = ap.parse_args(argv)
    client = Client(args.url, token=args.token)
    try:
        if args.command == "submit":
            if args.file == "-":
                job = json.load(sys.stdin)
            else:
                with open(args.file, encoding="utf-8") as f:
                    job = json.load(f)
            job_id = client.submit(job, name=args.name, idempotency_key=args.idempotency_key)
            if not args.wait:
                _print({"id": job_id, "status": "queued"})
                return 0
            st = client.wait(job_id, timeout=args.timeout, progress=not args.no_progress)
            if st["status"] != "succeeded":
                _print(st)
                return 1
            _print(client.result(job_id))
        elif args.command == "wait":
            st = client.wait(args.id, timeout=args.timeout, progress=not args.no_progress)
            _print(st)
            return 0 if st["status"] == "succeeded" else 1
        elif args.command == "trajectory":
            out = client.trajectory(args.id, format=args.format)
            if args.format == "csv":
                sys.stdout.write(out)
            else:
                _print(out)
        elif args.command == "list":
            _print(client.list(status=args.status, type=args.type, limit=args.limit))
        elif args.command == "results":
            _print(client.results(type=args.type, body=args.body, name=args.name,
                                  exit_reason=args.exit_reason, limit=args.limit))
        else:
            fn = {"status": client.status, "result": client.result, "cancel": client.cancel,
                  "delete": client.delete}.get(args.command)
            _print(fn(args.id) if fn else getattr(client, args.command)())
        return 0
    except AgaError as e:
        sys.stderr.write("aga_client: %s\n" % e)
        return 3 if e.status == 0 else 2
    except TimeoutError as e:
        sys.stderr.write("aga_client: %s\n" % e)
        return 1
    except (OSError, ValueError) as e:
        sys.stderr.write("aga_client: %s\n" % e)
        return 2


if __name__ == "__main__":
    sys.exit(main())
