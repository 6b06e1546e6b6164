"""The HTTP client. Every call maps to one route of docs/service.md."""
import http.client
import json
import math
import socket
import sys
import threading
import time
import urllib.parse
import uuid
import warnings
from typing import Any, Dict, Iterator, List, Optional, Tuple

DEFAULT_URL = "http://127.0.0.1:8470"
FINISHED = ("succeeded", "failed", "cancelled")


class AgaError(Exception):
    """An error answered by agad (or the failure to reach it).

    `status` is the HTTP status (0 when no answer came), `document` the server's error
    document {"error": {"code", "message", "field"?}}; `code`, `message` and `field` are
    shortcuts into it.
    """

    def __init__(self, status, document):
        self.status = status
        self.document = document
        err = document.get("error", {}) if isinstance(document, dict) else {}
        self.code = err.get("code", "unknown")
        self.message = err.get("message", "")
        self.field = err.get("field")
        self.retry_after = None  # seconds, from a Retry-After header
        where = " (field %s)" % self.field if self.field else ""
        super().__init__("HTTP %s %s: %s%s" % (status, self.code, self.message, where))


class InvalidJob(AgaError):
    """400: the daemon refused a job or a parameter; `field` names the key (e.g.
    "spec.initial_state.velocity_mps") and `message` the allowed range."""


class Unauthorized(AgaError):
    """401: no token or the wrong one (Client(token=...))."""


class NotFound(AgaError):
    """404: no such job, case, route or example."""


class Conflict(AgaError):
    """409: the job is not in a state for this (not finished, failed, cancelled, an
    idempotency key reused for another job)."""


class StoreUnavailable(AgaError):
    """503 store_unavailable: agad cannot reach or write its job store (PostgreSQL down, the
    SQLite file gone, a full disk) and the retries of `Client(retry_for=...)` ran out. Nothing is
    wrong with the request; GET /v1/ready says what agad knows of the outage."""


class AgaWarning(UserWarning):
    """An input agad accepted but that is almost surely not meant (a speed in km/s typed as m/s),
    or an outcome a result must not be read without (docs/api.md, "Warnings")."""



def warn_of(warnings_list, stacklevel=2) -> None:
    """Raises each warning of a 202 or a result document as an AgaWarning; `stacklevel` names the
    frame to blame as warnings.warn counts it from here (1: warn_of, 2: its caller, ...), so that
    the user's line is shown."""
    for w in warnings_list or []:
        field = w.get("field") or ""
        warnings.warn("%s: %s%s" % (w.get("code", "warning"), w.get("message", ""),
                                    " [" + field + "]" if field else ""), AgaWarning, stacklevel=stacklevel)


def _number(v) -> str:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return "n/a" if v is None else str(v)
    if isinstance(v, int):
        return str(v)
    return "%.6g" % v


def format_summary(result) -> str:
    """A result document's warnings and headline as lines of text (Client.summary)."""
    lines = []
    for w in result.get("warnings") or []:
        field = w.get("field") or ""
        lines.append("warning: " + w.get("message", "") + (" [" + field + "]" if field else ""))
    for h in result.get("headline") or []:
        unit = (h.get("unit") or "").replace("^2", "²").replace("^3", "³")
        text = _number(h.get("value"))
        if unit and h.get("value") is not None and unit != "fraction":
            text += " " + unit
        if "limit" in h:
            text += " (limit %s%s)" % (_number(h["limit"]), " " + unit if unit else "")
        lines.append("%s: %s" % (h.get("label", h.get("name", "")), text))
    return "\n".join(lines)


def _error_for(status: int, document: Any) -> AgaError:
    cls = {400: InvalidJob, 401: Unauthorized, 404: NotFound, 409: Conflict}.get(status, AgaError)
    if status == 503 and _error_code(document) == "store_unavailable":
        cls = StoreUnavailable
    return cls(status, document)


def _error_code(document) -> str:
    if isinstance(document, dict) and isinstance(document.get("error"), dict):
        return str(document["error"].get("code", ""))
    return ""


def _reject_non_finite(value):
    # json.dumps would write NaN/Infinity, which is not JSON and which agad refuses; fail here
    # with the same meaning instead of a round trip.
    raise ValueError("job contains a non-finite number %r; JSON has no NaN or Infinity" % value)


class Client:
    """A connection to one agad. `token` is sent as "Authorization: Bearer TOKEN".

    One HTTP/1.1 connection is kept open and reused by every call (re-opened when the daemon
    closed it); use the client as a context manager, or call close(), to release it::

        with Client("http://127.0.0.1:8470") as c:
            c.wait(c.submit(job))
    """

    def __init__(self, url: str = DEFAULT_URL, token: Optional[str] = None, timeout: float = 30.0,
                 retry_for: float = 60.0):
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout
        # How long a call keeps retrying while agad answers 503 store_unavailable (an outage of
        # its job store), waiting Retry-After between tries, before it raises StoreUnavailable;
        # 0 raises at once. A POST is retried only with an Idempotency-Key, which submit() and
        # submit_many() always send, so a submission whose commit was cut off is stored once.
        self.retry_for = retry_for
        self.store_retries = 0  # how many 503 store_unavailable answers were retried
        parts = urllib.parse.urlsplit(self.url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError("url must be http://HOST[:PORT] or https://..., got %r" % url)
        self._scheme, self._host, self._port = parts.scheme, parts.hostname, parts.port
        self._prefix = parts.path.rstrip("/")
        self._conn: Optional[http.client.HTTPConnection] = None
        self._lock = threading.Lock()  # one request at a time on the shared connection
        self.connections_opened = 0    # how many times a connection was opened (reuse shows)

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:
        conn = getattr(self, "_conn", None)
        if conn is not None:
            conn.close()

    def close(self) -> None:
        """Closes the kept connection (the next call opens a new one)."""
        with self._lock:
            if self._conn is not None:
                self._conn.close()
                self._conn = None

    # -- plumbing ---------------------------------------------------------------------------
    def _connection(self) -> http.client.HTTPConnection:
        if self._conn is None:
            cls = http.client.HTTPSConnection if self._scheme == "https" else http.client.HTTPConnection
            self._conn = cls(self._host, self._port, timeout=self.timeout)
            self.connections_opened += 1
        return self._conn

    def _request(self, method: str, path: str, body: Any = None, headers: Optional[Dict[str, str]] = None,
                 query: Optional[Dict[str, Any]] = None) -> Tuple[int, Any, bytes]:
        # A POST only with its key (submit_many's batch carries one per entry).
        retryable = method != "POST" or bool(headers and headers.get("Idempotency-Key")) or \
            path == "/v1/jobs:batch"
        deadline = time.monotonic() + self.retry_for
        delay = 0.5
        while True:
            try:
                return self._request_once(method, path, body, headers, query)
            except StoreUnavailable as e:
                left = deadline - time.monotonic()
                if not retryable or left <= 0:
                    raise
                # Retry-After when agad gave one, else exponential backoff; never past the budget.
                wait = e.retry_after if e.retry_after is not None else delay
                time.sleep(max(0.0, min(wait, left)))
                delay = min(delay * 2, 8.0)
                self.store_retries += 1

    def _request_once(self, method: str, path: str, body: Any = None, headers: Optional[Dict[str, str]] = None,
                      query: Optional[Dict[str, Any]] = None) -> Tuple[int, Any, bytes]:
        target = self._prefix + path
        if query:
            params = {k: v for k, v in query.items() if v is not None}
            if params:
                target += "?" + urllib.parse.urlencode(params)
        data = None
        hdrs = {"Accept": "application/json"}
        if body is not None:
            data = json.dumps(body, allow_nan=False).encode("utf-8") if not isinstance(body, bytes) else body
            hdrs["Content-Type"] = "application/json"
        if self.token:
            hdrs["Authorization"] = "Bearer " + self.token
        hdrs.update(headers or {})
        with self._lock:
            for attempt in (0, 1):
                reused = self._conn is not None
                conn = self._connection()
                try:
                    conn.request(method, target, body=data, headers=hdrs)
                    resp = conn.getresponse()
                    raw = resp.read()
                    status, resp_headers = resp.status, resp.headers
                    if resp.will_close:
                        conn.close()
                        self._conn = None
                    break
                except (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError,
                        http.client.CannotSendRequest, http.client.BadStatusLine) as e:
                    # The daemon closed the kept connection (idle timeout, restart): once more
                    # on a new one. Any request may be repeated: a POST carries its
                    # Idempotency-Key when the caller gave one.
                    conn.close()
                    self._conn = None
                    if attempt == 1 or not reused:
                        raise AgaError(0, {"error": {"code": "connection_failed",
                                                     "message": "cannot reach %s: %s" % (self.url, e)}}) from None
                except (OSError, socket.timeout) as e:
                    conn.close()
                    self._conn = None
                    raise AgaError(0, {"error": {"code": "connection_failed",
                                                 "message": "cannot reach %s: %s" % (self.url, e)}}) from None
        if status >= 400:
            try:
                doc = json.loads(raw.decode("utf-8"))
            except ValueError:
                doc = {"error": {"code": "http_error", "message": raw.decode("utf-8", "replace")[:500]}}
            err = _error_for(status, doc)
            retry_after = resp_headers.get("Retry-After")
            err.retry_after = float(retry_after) if retry_after and retry_after.isdigit() else None
            raise err
        return status, resp_headers, raw

    def _json(self, method, path, **kw):
        _, _, raw = self._request(method, path, **kw)
        return json.loads(raw.decode("utf-8"))

    # -- routes -----------------------------------------------------------------------------
    def health(self):
        return self._json("GET", "/v1/health")

    def ready(self):
        """GET /v1/ready: {"status": "ready", "store": ...} when agad can take jobs; raises
        StoreUnavailable (after the retry budget) while its job store is down."""
        return self._json("GET", "/v1/ready")

    def version(self):
        return self._json("GET", "/v1/version")

    def submit(self, job, spec=None, name=None, idempotency_key=None):
        """Submits a job and returns its id.

        `job` is either a whole job document {"type", "name"?, "spec"} or a type name, in
        which case `spec` (and `name`) complete it. With `idempotency_key`, a retry of the same
        submission returns the first job's id instead of creating a second one.

        The input's warnings (docs/api.md, "Warnings") are raised as AgaWarning.
        """
        return self._submit(job, spec, name, idempotency_key)["id"]

    def _submit(self, job, spec=None, name=None, idempotency_key=None, stacklevel=4):
        """submit, returning the 202 document {"id", "status", "warnings"}."""
        if isinstance(job, str):
            if spec is None:
                raise ValueError("submit(type, spec): spec is missing")
            doc = {"type": job, "spec": spec}
        else:
            doc = dict(job)
            if spec is not None:
                doc["spec"] = spec
        if name is not None:
            doc["name"] = name
        try:
            body = json.dumps(doc, allow_nan=False).encode("utf-8")
        except ValueError:
            _reject_non_finite(_first_non_finite(doc))
        # A key of its own when the caller gave none, so that a retry after a store outage or a
        # lost answer cannot store the job twice.
        headers = {"Idempotency-Key": idempotency_key or "py-" + uuid.uuid4().hex}
        _, _, raw = self._request("POST", "/v1/jobs", body=body, headers=headers)
        accepted = json.loads(raw.decode("utf-8"))
        warn_of(accepted.get("warnings"), stacklevel)
        return accepted

    def status(self, job_id):
        return self._json("GET", "/v1/jobs/" + _quote(job_id))

    def wait(self, job_id, timeout=None, progress=True, poll_interval=0.1, stream=None):
        """Polls until the job has finished and returns its status document.

        Raises TimeoutError after `timeout` seconds (None: no limit). With `progress`, draws a
        progress bar on `stream` (stderr by default) when it is a terminal.
        """
        stream = stream or sys.stderr
        bar = progress and hasattr(stream, "isatty") and stream.isatty()
        deadline = None if timeout is None else time.monotonic() + timeout
        interval = poll_interval
        try:
            while True:
                st = self.status(job_id)
                if bar:
                    _draw_bar(stream, st)
                if st["status"] in FINISHED:
                    return st
                if deadline is not None and time.monotonic() >= deadline:
                    raise TimeoutError("job %s still %s after %s s" % (job_id, st["status"], timeout))
                time.sleep(interval)
                interval = min(interval * 1.5, 2.0)  # quick for short jobs, gentle for long ones
        finally:
            if bar:
                stream.write("\n")
                stream.flush()

    def result(self, job_id):
        """The result document; AgaError 409 while the job has not succeeded."""
        return self._json("GET", "/v1/jobs/" + _quote(job_id) + "/result")

    def summary(self, job_id):
        """What the job answers, as text for a person: its warnings first, then its headline
        (docs/api.md, "Warnings" and "Headline"), one line each with units. AgaError 409 while the
        job has not succeeded."""
        return format_summary(self.result(job_id))

    def trajectory(self, job_id, format="json", pass_name=None):
        """The trajectory: a list of {column: value} dicts ("json"), {"columns", "rows"} in
        column order ("table") or the CSV text ("csv"). `pass_name` "ga" is the gravity-assist
        pass of compare, optimize and patch jobs (default: the job's own, "aga")."""
        if format not in ("json", "csv", "table"):
            raise ValueError("format must be 'json', 'table' or 'csv'")
        _, _, raw = self._request("GET", "/v1/jobs/" + _quote(job_id) + "/trajectory",
                                  query={"format": format, "pass": pass_name})
        text = raw.decode("utf-8")
        return text if format == "csv" else json.loads(text)

    def cancel(self, job_id):
        """Cancels a queued or running job; returns {"id", "status": "cancelled"}."""
        return self._json("DELETE", "/v1/jobs/" + _quote(job_id))

    def delete(self, job_id):
        """Deletes a job with its result and trajectory (cancelling it first if needed)."""
        return self._json("DELETE", "/v1/jobs/" + _quote(job_id), query={"purge": "1"})

    def list(self, status=None, type=None, limit=None):
        """Jobs, newest first."""
        return self._json("GET", "/v1/jobs", query={"status": status, "type": type, "limit": limit})["jobs"]

    def results(self, type=None, body=None, name=None, exit_reason=None, limit=None, name_prefix=None,
                outcome=None, inputs=None, cursor=None):
        """Finished results with their summary columns, newest first (one page of at most
        `limit`). `inputs` (spec paths such as "initial_state.velocity_mps") adds each row's
        "inputs": {path: value}. iter_results follows the pages."""
        q = {"type": type, "body": body, "name": name, "exit_reason": exit_reason, "limit": limit,
             "name_prefix": name_prefix, "outcome": outcome, "cursor": cursor,
             "inputs": ",".join(inputs) if inputs else None}
        return self._json("GET", "/v1/results", query=q)["results"]

    def iter_results(self, page_size=200, **filters):
        """Every matching result row, newest first, fetched `page_size` at a time through the
        daemon's cursor (a row finished during the iteration is not repeated or skipped)."""
        inputs = filters.pop("inputs", None)
        q = dict(filters, limit=page_size, inputs=",".join(inputs) if inputs else None)
        while True:
            doc = self._json("GET", "/v1/results", query=q)
            for row in doc["results"]:
                yield row
            if not doc.get("next_cursor"):
                return
            q["cursor"] = doc["next_cursor"]

    def run(self, job, spec=None, name=None, timeout=None, progress=False):
        """Submit, wait, and return the result document; AgaError when the job did not succeed."""
        accepted = self._submit(job, spec=spec, name=name)
        self.wait(accepted["id"], timeout=timeout, progress=progress)
        result = self.result(accepted["id"])
        # A result lists the input's warnings first (docs/api.md): those were raised at submission;
        # what follows is the run's own (the time limit, a table left).
        warn_of((result.get("warnings") or [])[len(accepted.get("warnings") or []):], 3)
        return result

    # -- studies (docs/studies.md): many jobs at once, tables ------------------------------
    def submit_many(self, jobs, idempotency_keys=None):
        """Submits a list of job documents in one request (POST /v1/jobs:batch) and returns
        their ids in order. All are validated first: one invalid job is an AgaError 400 whose
        field starts with its index ("[3].job.spec...") and none is accepted. `idempotency_keys`
        (a list as long as `jobs`, entries may be None) makes a retry return the same ids."""
        jobs = list(jobs)
        keys = list(idempotency_keys) if idempotency_keys is not None else [None] * len(jobs)
        if len(keys) != len(jobs):
            raise ValueError("idempotency_keys must have one entry per job")
        body = []
        for job, key in zip(jobs, keys):
            # As submit(): a key for every entry, so the batch may be retried as a whole.
            body.append({"job": job, "idempotency_key": key if key is not None else "py-" + uuid.uuid4().hex})
        try:
            data = json.dumps(body, allow_nan=False).encode("utf-8")
        except ValueError:
            _reject_non_finite(_first_non_finite(body))
        _, _, raw = self._request("POST", "/v1/jobs:batch", body=data)
        return [j["id"] for j in json.loads(raw.decode("utf-8"))["jobs"]]

    def wait_many(self, job_ids, timeout=None, progress=True, poll_interval=0.2, stream=None):
        """Waits for every job; one progress bar (the mean progress) on `stream` when it is a
        terminal. Returns the status documents in order."""
        stream = stream or sys.stderr
        bar = progress and hasattr(stream, "isatty") and stream.isatty()
        deadline = None if timeout is None else time.monotonic() + timeout
        ids = list(job_ids)
        done = {}
        try:
            while True:
                for i in ids:
                    if i not in done:
                        st = self.status(i)
                        if st["status"] in FINISHED:
                            done[i] = st
                        elif bar:
                            done.pop(i, None)
                if bar:
                    total = sum(1.0 if i in done else float(self.status(i).get("progress") or 0.0) for i in ids)
                    _draw_bar(stream, {"progress": total / max(1, len(ids)), "status": "%d/%d" % (len(done), len(ids)),
                                       "id": "jobs"})
                if len(done) == len(ids):
                    return [done[i] for i in ids]
                if deadline is not None and time.monotonic() >= deadline:
                    raise TimeoutError("%d of %d jobs still unfinished after %s s" % (len(ids) - len(done), len(ids), timeout))
                time.sleep(poll_interval)
        finally:
            if bar:
                stream.write("\n")
                stream.flush()

    def table(self, job_id):
        """The result table of a sweep or corridor as a Table (rows, dict rows, CSV, pandas)."""
        doc = self._json("GET", "/v1/jobs/" + _quote(job_id) + "/table")
        return Table(doc["columns"], doc["rows"])

    def table_csv(self, job_id):
        """The result table as the daemon's CSV text."""
        _, _, raw = self._request("GET", "/v1/jobs/" + _quote(job_id) + "/table", query={"format": "csv"})
        return raw.decode("utf-8")

    def cases(self, job_id):
        """The cases of a sweep: [{"index", "status", "attempt", ...}]."""
        return self._json("GET", "/v1/jobs/" + _quote(job_id) + "/cases")["cases"]

    def case_result(self, job_id, k):
        """The full result document of case k of a sweep."""
        return self._json("GET", "/v1/jobs/%s/cases/%d/result" % (_quote(job_id), int(k)))

    def tour_legs(self, job_id_or_result):
        """The legs of a tour job as a Table: from, to, departure, arrival (ISO, TDB),
        departure_tdb_s, arrival_tdb_s, time_of_flight_days, |V∞| at both ends (m/s), and the
        vectors and end states as they are in the result (ecliptic J2000, docs/api.md "tour")."""
        legs = self._tour_part(job_id_or_result, "legs")
        columns = ["from", "to", "departure", "arrival", "departure_tdb_s", "arrival_tdb_s", "time_of_flight_days",
                   "v_inf_departure_norm_mps", "v_inf_arrival_norm_mps", "v_inf_departure_mps", "v_inf_arrival_mps",
                   "departure_position_m", "arrival_position_m", "departure_velocity_mps", "arrival_velocity_mps"]
        rows = []
        for leg in legs:
            row = dict(leg)
            for end in ("departure", "arrival"):
                v = leg.get("v_inf_%s_mps" % end)
                row["v_inf_%s_norm_mps" % end] = math.sqrt(sum(x * x for x in v)) if isinstance(v, list) else None
            rows.append([row.get(c) for c in columns])
        return Table(columns, rows)

    def tour_flybys(self, job_id_or_result):
        """The flybys of a tour job as a Table, one row per intermediate body (body, model, dv_mps,
        periapsis_radius_km, turn_deg, ...; the columns are the union of the flybys' keys)."""
        flybys = self._tour_part(job_id_or_result, "flybys")
        columns = []
        for f in flybys:
            columns += [k for k in f if k not in columns]
        return Table(columns, [[f.get(c) for c in columns] for f in flybys])

    def _tour_part(self, job_id_or_result, key):
        result = job_id_or_result if isinstance(job_id_or_result, dict) else self.result(job_id_or_result)
        if not isinstance(result.get(key), list):
            raise ValueError("not a tour result: it has no '%s' list" % key)
        return result[key]


class Table:
    """A result table: `columns`, `rows` (lists); iterating gives one dict per row."""

    def __init__(self, columns, rows):
        self.columns = list(columns)
        self.rows = [list(r) for r in rows]

    def __iter__(self):
        for r in self.rows:
            yield dict(zip(self.columns, r))

    def __len__(self):
        return len(self.rows)

    def to_csv(self):
        import csv
        import io

        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(self.columns)
        for r in self.rows:
            w.writerow(["" if v is None else (json.dumps(v) if isinstance(v, (dict, list, bool)) else v) for v in r])
        return out.getvalue()

    def to_pandas(self):
        """A pandas DataFrame; ImportError with a hint when pandas is not installed."""
        try:
            import pandas
        except ImportError:
            raise ImportError("to_pandas() needs pandas (apt-get install python3-pandas); "
                              "the rows are also available as lists or dicts") from None
        return pandas.DataFrame(self.rows, columns=self.columns)


def _quote(job_id):
    return urllib.parse.quote(str(job_id), safe="")


def _first_non_finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return value
    if isinstance(value, dict):
        value = list(value.values())
    if isinstance(value, (list, tuple)):
        for v in value:
            found = _first_non_finite(v)
            if found is not None:
                return found
    return None


def describe_progress(detail):
    """A job status's `progress_detail` in a few words ("gen 12/300  best -40.05  evals 3600
    ETA 42 s"); "" for None. The keys are those of docs/api.md ("progress_detail")."""
    if not isinstance(detail, dict):
        return ""
    parts = []

    def count(label, done, total):
        if isinstance(detail.get(done), (int, float)):
            parts.append("%s %s%s" % (label, detail[done], "/%s" % detail[total] if detail.get(total) is not None else ""))

    count("gen", "generation", "generations")
    if isinstance(detail.get("best"), (int, float)):
        parts.append("best %.4g" % detail["best"])
    count("evals", "evaluations", "evaluations_total")
    count("samples", "samples_done", "samples")
    count("cases", "cases_done", "cases")
    count("step", "step", "steps")
    if isinstance(detail.get("eta_s"), (int, float)):
        parts.append("ETA %d s" % round(detail["eta_s"]))
    return "  ".join(parts)


def _draw_bar(stream, st, width=30):
    p = max(0.0, min(1.0, float(st.get("progress") or 0.0)))
    filled = int(round(p * width))
    extra = describe_progress(st.get("progress_detail"))
    stream.write("\r[%s%s] %5.1f%% %-9s %s%s\033[K" % ("#" * filled, "." * (width - filled), 100 * p, st["status"],
                                                     st["id"], "  " + extra if extra else ""))
    stream.flush()
