// The agad viewer: a jobs list at / and a job page at /jobs/{id}. Plain browser JavaScript with
// plotly.js (web/package.json); no build step. The token (agad --token) is kept in this tab's
// sessionStorage and sent as a bearer header, never in a URL.
"use strict";

const state = { token: sessionStorage.getItem("agad-token"), tokenPrompt: null, authRequired: false };
window.aga = { plots: {}, ready: false };

// ---------------------------------------------------------------- API and the token

function askToken(message) {
  if (state.tokenPrompt) return state.tokenPrompt;
  const dialog = document.getElementById("token-dialog");
  document.getElementById("token-error").textContent = message || "";
  state.tokenPrompt = new Promise(resolve => {
    const form = document.getElementById("token-form");
    const onSubmit = ev => {
      ev.preventDefault();
      const value = document.getElementById("token-input").value.trim();
      if (!value) return;
      state.token = value;
      sessionStorage.setItem("agad-token", value);
      form.removeEventListener("submit", onSubmit);
      dialog.close();
      state.tokenPrompt = null;
      document.getElementById("forget-token").hidden = false;
      resolve();
    };
    form.addEventListener("submit", onSubmit);
  });
  if (!dialog.open) dialog.showModal();
  return state.tokenPrompt;
}

async function api(path, options = {}) {
  for (;;) {
    if (state.authRequired && !state.token) await askToken("");
    const headers = Object.assign({}, options.headers || {});
    if (state.token) headers["Authorization"] = "Bearer " + state.token;
    const res = await fetch(path, Object.assign({}, options, { headers }));
    if (res.status !== 401) return res;
    state.token = null;
    sessionStorage.removeItem("agad-token");
    await askToken("That token was refused; try again.");
  }
}

async function apiJson(path, options) {
  const res = await api(path, options);
  const text = await res.text();
  let body = null;
  try { body = text ? JSON.parse(text) : null; } catch (e) { body = { error: { message: text } }; }
  return { ok: res.ok, status: res.status, body };
}

function errorText(body) {
  if (!body || !body.error) return "unknown error";
  return body.error.message + (body.error.field ? " (field " + body.error.field + ")" : "");
}

// ---------------------------------------------------------------- formatting

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v; else if (k === "text") e.textContent = v; else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function fmt(v) {
  if (v === null || v === undefined) return "—";
  if (typeof v === "number") {
    if (Number.isInteger(v)) return String(v);
    const a = Math.abs(v);
    return (a !== 0 && (a >= 1e6 || a < 1e-3)) ? v.toExponential(4) : String(Number(v.toPrecision(6)));
  }
  if (typeof v === "boolean") return v ? "yes" : "no";
  if (Array.isArray(v)) return v.map(fmt).join(", ");
  if (typeof v === "object") return Object.keys(v).length + " fields";
  return String(v);
}

function age(iso) {
  const s = Math.max(0, (Date.now() - Date.parse(iso)) / 1000);
  if (s < 60) return Math.round(s) + " s";
  if (s < 3600) return Math.round(s / 60) + " min";
  if (s < 86400) return (s / 3600).toFixed(1) + " h";
  return (s / 86400).toFixed(1) + " d";
}

function progressDetail(job) {
  const d = job.progress_detail;
  if (!d || typeof d !== "object") return "";
  const parts = [];
  if (d.generation !== undefined) parts.push("gen " + d.generation + (d.generations ? "/" + d.generations : ""));
  if (d.best !== undefined && d.best !== null) parts.push("best " + fmt(d.best));
  if (d.evaluations !== undefined)
    parts.push(fmt(d.evaluations) + (d.evaluations_total ? "/" + fmt(d.evaluations_total) : "") + " evals");
  if (d.samples_done !== undefined) parts.push("samples " + d.samples_done + (d.samples ? "/" + d.samples : ""));
  if (d.cases_done !== undefined) parts.push("cases " + d.cases_done + (d.cases ? "/" + d.cases : ""));
  if (d.eta_s !== undefined && d.eta_s !== null) parts.push("ETA " + Math.round(d.eta_s) + " s");
  return parts.join(" · ");
}

function progressCell(job) {
  const pct = Math.round(100 * (job.progress || 0));
  const bar = el("span", { class: "bar", title: pct + " %" }, el("div"));
  bar.firstChild.style.width = pct + "%";
  const cell = el("span", {}, bar, el("span", { class: "detail", text: pct + " %" }));
  const detail = progressDetail(job);
  if (detail) cell.append(el("span", { class: "detail", text: detail }));
  return cell;
}

// ---------------------------------------------------------------- jobs list

async function listView() {
  document.getElementById("list-view").hidden = false;
  const version = await apiJson("/v1/version");
  if (version.ok) {
    const typeSelect = document.getElementById("filter-type");
    for (const t of version.body.job_types || []) typeSelect.append(el("option", { text: t }));
  }
  const examples = await apiJson("/v1/examples");
  const exSelect = document.getElementById("example-select");
  if (examples.ok) {
    for (const e of examples.body.examples || [])
      exSelect.append(el("option", { value: e.name, text: e.name + " (" + e.type + ")" + (e.title ? ": " + e.title : "") }));
  }
  const exButton = document.getElementById("submit-example");
  exSelect.addEventListener("change", () => { exButton.disabled = !exSelect.value; });
  exButton.addEventListener("click", async () => {
    const ex = await api("/v1/examples/" + encodeURIComponent(exSelect.value));
    await submitText(await ex.text(), exSelect.value);
  });
  document.getElementById("submit-file").addEventListener("change", async ev => {
    const file = ev.target.files[0];
    if (file) await submitText(await file.text(), file.name);
    ev.target.value = "";
  });
  for (const id of ["filter-status", "filter-type", "filter-name"])
    document.getElementById(id).addEventListener("input", refreshJobs);
  await refreshJobs();
  setInterval(refreshJobs, 1500);
}

async function submitText(text, label) {
  const msg = document.getElementById("submit-message");
  let body;
  try { body = JSON.parse(text); } catch (e) {
    msg.className = "error"; msg.textContent = label + " is not JSON: " + e.message; return;
  }
  const r = await apiJson("/v1/jobs", { method: "POST", headers: { "Content-Type": "application/json" },
                                        body: JSON.stringify(body) });
  msg.replaceChildren();
  if (!r.ok) { msg.className = "error"; msg.textContent = label + ": " + errorText(r.body); return; }
  msg.className = "";
  msg.append("Submitted " + label + " as ", el("a", { href: "/jobs/" + r.body.id, id: "submitted-link", text: r.body.id }));
  await refreshJobs();
}

let refreshing = false;
async function refreshJobs() {
  if (refreshing) return;
  refreshing = true;
  try {
    const q = new URLSearchParams({ limit: "200" });
    const status = document.getElementById("filter-status").value;
    const type = document.getElementById("filter-type").value;
    if (status) q.set("status", status);
    if (type) q.set("type", type);
    const r = await apiJson("/v1/jobs?" + q);
    if (!r.ok) return;
    const needle = document.getElementById("filter-name").value.trim().toLowerCase();
    const jobs = r.body.jobs.filter(j => !needle || (j.name || "").toLowerCase().includes(needle));
    const tbody = document.querySelector("#jobs-table tbody");
    tbody.replaceChildren(...jobs.map(jobRow));
    document.getElementById("jobs-empty").hidden = jobs.length > 0;
  } finally {
    refreshing = false;
  }
}

function jobRow(job) {
  const link = el("a", { href: "/jobs/" + job.id, text: job.name || "(unnamed " + job.type + ")" });
  const actions = el("td");
  if (job.status === "queued" || job.status === "running") {
    const b = el("button", { class: "cancel", text: "Cancel" });
    b.addEventListener("click", async () => { b.disabled = true; await api("/v1/jobs/" + job.id, { method: "DELETE" }); refreshJobs(); });
    actions.append(b);
  }
  const status = el("td", {}, el("span", { class: "status " + job.status, text: job.status }));
  if (job.error && job.status === "failed") status.append(el("div", { class: "detail error", text: job.error.message }));
  return el("tr", { "data-id": job.id, "data-status": job.status },
    el("td", {}, link), el("td", { text: job.type }), status, el("td", {}, progressCell(job)),
    el("td", { text: age(job.created_at) }), el("td", {}, el("code", { text: job.id.slice(0, 8) })), actions);
}

// ---------------------------------------------------------------- one job

async function jobView(id) {
  document.getElementById("job-view").hidden = false;
  window.aga.jobId = id;
  for (;;) {
    const r = await apiJson("/v1/jobs/" + id);
    if (!r.ok) { document.getElementById("job-title").textContent = errorText(r.body); return finish(); }
    const job = r.body;
    document.title = (job.name || job.id) + " — agad";
    document.getElementById("job-title").textContent = job.name || "(unnamed " + job.type + " job)";
    const meta = document.getElementById("job-meta");
    meta.replaceChildren(el("span", { class: "status " + job.status, id: "job-status", text: job.status }),
      " " + job.type + " · created " + job.created_at + (job.finished_at ? " · finished " + job.finished_at : "") +
      " · ", el("code", { text: job.id }));
    // A fan-out job run by a Slurm job array (agad --executor slurm; docs/scale.md): its array's id.
    if (job.executor && job.executor.kind === "slurm")
      meta.append(" · Slurm job ", el("code", { id: "job-slurm", text: job.executor.slurm_job_id || "(being submitted)" }));
    const prog = document.getElementById("job-progress");
    if (job.status === "queued" || job.status === "running") {
      prog.replaceChildren(progressCell(job));
      await new Promise(res => setTimeout(res, 1000));
      continue;
    }
    prog.replaceChildren();
    if (job.status === "failed") prog.append(el("p", { class: "error", text: "Failed: " + (job.error ? job.error.message : "") }));
    if (job.status !== "succeeded") return finish();
    const res = await apiJson("/v1/jobs/" + id + "/result");
    if (!res.ok) { prog.append(el("p", { class: "error", text: errorText(res.body) })); return finish(); }
    await renderResult(job, res.body);
    return finish();
  }
}

function finish() {
  window.aga.ready = true;
  document.body.dataset.ready = "1";
}

function outcomeBanner(summary) {
  const box = document.getElementById("job-outcome");
  const o = summary && summary.outcome;
  if (!o) return;
  const passes = typeof o === "string" ? { pass: o } : Object.fromEntries(["ga", "aga"].filter(k => k in o).map(k => [k, o[k]]));
  const words = { flyby: "left the body on a hyperbola (flyby)", captured: "was CAPTURED (bound to the body)",
                  impact: "hit the GROUND", time_limit: "reached the time limit before leaving" };
  const bad = Object.values(passes).some(v => v !== "flyby");
  const text = Object.entries(passes).map(([k, v]) => (k === "pass" ? "The pass" : k.toUpperCase() + " pass") + " " + (words[v] || v));
  box.replaceChildren(el("div", { class: "outcome " + (bad ? "warn" : "ok"), id: "outcome-banner", text: text.join("; ") + "." }));
}

// The result's warnings (docs/api.md, "Warnings"): first on the page, one line each, the field named.
function warningsBlock(result) {
  const box = document.getElementById("job-warnings");
  const list = (result && Array.isArray(result.warnings)) ? result.warnings : [];
  if (!box || !list.length) return;
  const items = list.map(w => el("li", { class: "warning", text: w.message + (w.field ? " (" + w.field + ")" : "") }));
  box.replaceChildren(el("div", { class: "outcome warn", id: "warnings-banner" },
    el("div", { text: list.length === 1 ? "1 warning" : list.length + " warnings" }), el("ul", {}, ...items)));
}

// The result's headline (docs/api.md, "Headline"): the few numbers the job answers, with units,
// and the limit where the spec set one.
function headlineBlock(result) {
  const box = document.getElementById("job-headline");
  const items = (result && Array.isArray(result.headline)) ? result.headline : [];
  if (!box || !items.length) return;
  // A fraction reads as a percentage; "g0" is the load factor's g.
  const shown = (v, unit) => (unit === "fraction" && typeof v === "number" ? fmt(Number((v * 100).toPrecision(6))) : fmt(v));
  const unitText = unit => (unit === "fraction" ? "%" : unit === "g0" ? "g" : (unit || "").replace("^2", "²").replace("^3", "³"));
  const rows = items.map(h => el("tr", { "data-name": h.name },
    el("th", { text: h.label }),
    el("td", { class: "num", text: shown(h.value, h.unit) + (h.unit && h.value !== null ? " " + unitText(h.unit) : "") }),
    el("td", { class: "limit", text: h.limit === undefined ? "" : "limit " + shown(h.limit, h.unit) + (h.unit ? " " + unitText(h.unit) : "") })));
  box.replaceChildren(el("table", { id: "headline", class: "headline" }, el("tbody", {}, ...rows)));
}

// ---------------------------------------------------------------- the summary as a report
// Every value is shown in the unit and with the label of web/src/quantities.js; nested objects
// become tables, lists of records become tables with a column per key, never JSON text.

const isTableDoc = v => v && typeof v === "object" && Array.isArray(v.columns) && Array.isArray(v.rows) &&
                        v.rows.every(Array.isArray);
const isPlain = v => v && typeof v === "object" && !Array.isArray(v) && !isTableDoc(v);
const isRecords = v => Array.isArray(v) && v.length > 0 && v.every(isPlain);
const isScalarLike = v => !isPlain(v) && !isTableDoc(v) && !isRecords(v) &&
                          !(Array.isArray(v) && v.some(x => x && typeof x === "object"));
const MAX_RECORD_ROWS = 200;

function keyHeader(key, path) {
  return el("th", { text: AgaQuantities.label(key), title: path || key });
}

function valueCell(key, v, path, depth) {
  const td = el("td", { class: typeof v === "number" || (Array.isArray(v) && typeof v[0] === "number") ? "num" : "" });
  td.append(valueNode(key, v, path, depth));
  return td;
}

// A value as a node: a scalar or a list of numbers as text in the key's unit, an object as a
// nested key/value table, a list of records as a table.
function valueNode(key, v, path, depth = 0) {
  if (isTableDoc(v)) return tableDoc(v, path);
  if (isPlain(v)) return Object.keys(v).length ? kvTable(v, path, depth + 1) : document.createTextNode("—");
  if (isRecords(v)) return recordsTable(v, path, depth + 1);
  if (Array.isArray(v) && !isScalarLike(v)) return document.createTextNode(v.length + " entries");
  if (Array.isArray(v) && !v.length) return document.createTextNode("none");
  return document.createTextNode(AgaQuantities.value(key, v));
}

// A {"columns", "rows"} table inside a result (a corridor's scan): folded, a column per name.
function tableDoc(doc, path) {
  const t = el("table", { class: "records nested" });
  t.append(el("thead", {}, el("tr", {}, ...doc.columns.map(c => keyHeader(c, path + ".columns")))));
  const body = el("tbody");
  doc.rows.slice(0, MAX_RECORD_ROWS).forEach(r =>
    body.append(el("tr", {}, ...doc.columns.map((c, i) => valueCell(c, r[i], path, 2)))));
  t.append(body);
  return el("details", { class: "table-doc" }, el("summary", { text: doc.rows.length + " rows" }), t);
}

function kvTable(obj, path, depth = 0, cls = "kv nested") {
  const body = el("tbody");
  for (const [k, v] of Object.entries(obj)) {
    const full = path ? path + "." + k : k;
    body.append(el("tr", { "data-key": full }, keyHeader(k, full), valueCell(k, v, full, depth)));
  }
  return el("table", { class: cls }, body);
}

function recordsTable(list, path, depth = 0) {
  const cols = [...new Set(list.flatMap(o => Object.keys(o)))];
  const t = el("table", { class: "records nested" });
  t.append(el("thead", {}, el("tr", {}, ...cols.map(c => keyHeader(c, path + "[]." + c)))));
  const body = el("tbody");
  list.slice(0, MAX_RECORD_ROWS).forEach((o, i) =>
    body.append(el("tr", {}, ...cols.map(c => valueCell(c, o[c], path + "[" + i + "]." + c, depth)))));
  t.append(body);
  if (list.length > MAX_RECORD_ROWS)
    t.append(el("caption", { text: "first " + MAX_RECORD_ROWS + " of " + list.length + " (the full list is in the result document)" }));
  return t;
}

// Objects of scalars sharing their keys (a heliocentric orbit before and after, Monte Carlo
// statistics mean/std/min/max): one matrix, a column per object.
function isFamily(objs) {
  if (objs.length < 2 || !objs.every(([, v]) => isPlain(v) && Object.values(v).every(isScalarLike))) return false;
  const keys = objs.map(([, v]) => new Set(Object.keys(v)));
  const first = keys[0];
  return keys.every(k => [...k].filter(x => first.has(x)).length >= Math.min(k.size, first.size) / 2);
}

function matrixTable(objs, path, id) {
  const rows = [...new Set(objs.flatMap(([, v]) => Object.keys(v)))];
  const t = el("table", { class: "matrix" });
  if (id) t.id = id;
  t.append(el("thead", {}, el("tr", {}, el("th", { text: "" }), ...objs.map(([k]) => el("th", { class: "num", text: AgaQuantities.title(k), title: path ? path + "." + k : k })))));
  const body = el("tbody");
  for (const r of rows)
    body.append(el("tr", { "data-key": (path ? path + "." : "") + r }, keyHeader(r, r),
      ...objs.map(([k, v]) => valueCell(r, v[r], (path ? path + "." : "") + k + "." + r, 1))));
  t.append(body);
  return t;
}

// A section of the summary for an object: its scalars, then families of sub-objects as
// matrices, then other sub-objects as their own tables, then lists of records.
function section(key, obj, path) {
  const box = el("section", { class: "sub", id: "section-" + path.replace(/[^A-Za-z0-9_-]/g, "-") },
                 el("h3", { text: AgaQuantities.title(key), title: path }));
  const entries = Object.entries(obj);
  const scalars = entries.filter(([, v]) => isScalarLike(v));
  const objects = entries.filter(([, v]) => isPlain(v));
  const records = entries.filter(([, v]) => isRecords(v));
  const tables = entries.filter(([, v]) => isTableDoc(v));
  if (scalars.length) box.append(kvTable(Object.fromEntries(scalars), path, 1, "kv"));
  for (const [k, v] of tables) box.append(el("h4", { text: AgaQuantities.title(k) }), tableDoc(v, path + "." + k));
  if (isFamily(objects)) box.append(matrixTable(objects, path));
  else for (const [k, v] of objects) box.append(section(k, v, path + "." + k));
  for (const [k, v] of records) box.append(el("h4", { text: AgaQuantities.title(k) }), recordsTable(v, path + "." + k, 1));
  return box;
}

function renderSummary(job, result) {
  const panel = document.getElementById("summary-panel");
  const table = document.getElementById("summary-table");
  panel.hidden = false;
  const pair = result.ga && result.aga ? [result.ga, result.aga] : result.compare ? [result.compare.ga, result.compare.aga] : null;
  if (pair) {
    const keys = [...new Set([...Object.keys(pair[0]), ...Object.keys(pair[1])])];
    table.append(el("thead", {}, el("tr", {}, el("th", { text: "" }), el("th", { text: "GA (no atmosphere)" }), el("th", { text: "AGA" }))));
    const body = el("tbody");
    for (const k of keys)
      body.append(el("tr", { "data-key": k }, keyHeader(k, k), valueCell(k, pair[0][k], "ga." + k, 0), valueCell(k, pair[1][k], "aga." + k, 0)));
    table.append(body);
  }
  const summary = result.summary || {};
  const skip = new Set(pair ? ["outcome", "ga", "aga", "compare"] : []);
  const entries = Object.entries(summary).filter(([k]) => !skip.has(k));
  const scalars = entries.filter(([, v]) => isScalarLike(v));
  const objects = entries.filter(([, v]) => isPlain(v));
  const records = entries.filter(([, v]) => isRecords(v));
  const target = pair ? document.getElementById("summary-extra") : table;
  target.hidden = false;
  const rest = el("tbody");
  for (const [k, v] of scalars) rest.append(el("tr", { "data-key": k }, keyHeader(k, k), valueCell(k, v, k, 0)));
  target.append(el("thead", {}, el("tr", {}, el("th", { text: pair ? "Job summary" : "" }), el("th", { text: "" }))), rest);
  // Statistics of several quantities (Monte Carlo: mean, std, min, max, ...) as one matrix with a
  // row per quantity; any other object as a section of its own.
  const stats = objects.filter(([k, v]) => Object.values(v).every(isScalarLike) && Object.keys(v).length > 1 &&
                                          !["outcome", "exit_reasons", "outcomes"].includes(k));
  const statNames = new Set(stats.map(([k]) => k));
  if (stats.length && isFamily(stats)) {
    const cols = [...new Set(stats.flatMap(([, v]) => Object.keys(v)))];
    const m = el("table", { id: "summary-matrix", class: "matrix" });
    // A column with a unit of its own (difference_pct) keeps it, a count is a count, and every
    // other statistic is in its row's quantity.
    const own = c => c === "count" || AgaQuantities.meta(c).unit !== null;
    m.append(el("thead", {}, el("tr", {}, el("th", { text: "" }),
      ...cols.map(c => el("th", { class: "num", text: own(c) && c !== "count" ? AgaQuantities.label(c) : AgaQuantities.title(c), title: c })))));
    const body = el("tbody");
    for (const [n, v] of stats)
      body.append(el("tr", { "data-key": n }, keyHeader(n, n), ...cols.map(c => valueCell(own(c) ? c : n, v[c], n + "." + c, 1))));
    m.append(body);
    panel.append(m);
  } else stats.forEach(([k]) => statNames.delete(k));
  for (const [k, v] of objects) if (!statNames.has(k)) panel.append(section(k, v, k));
  for (const [k, v] of records) panel.append(el("section", { class: "sub", id: "section-" + k },
                                                el("h3", { text: AgaQuantities.title(k) }), recordsTable(v, k, 1)));
  // A tour's legs (the V∞ vectors as magnitudes; the vectors are in the result document) and flybys.
  if (job.type === "tour" && isRecords(result.legs)) {
    const legs = result.legs.map(l => ({ from: l.from, to: l.to, departure: l.departure, arrival: l.arrival,
                                         time_of_flight_days: l.time_of_flight_days,
                                         departure_v_inf_mps: Array.isArray(l.v_inf_departure_mps) ? vnorm(l.v_inf_departure_mps) : null,
                                         arrival_v_inf_mps: Array.isArray(l.v_inf_arrival_mps) ? vnorm(l.v_inf_arrival_mps) : null }));
    panel.append(el("section", { class: "sub", id: "section-legs" }, el("h3", { text: "Legs" }), recordsTable(legs, "legs", 1)));
    if (isRecords(result.flybys))
      panel.append(el("section", { class: "sub", id: "section-flybys" }, el("h3", { text: "Flybys" }), recordsTable(result.flybys, "flybys", 1)));
  }
  // A sweep's or a corridor's table: its rows, folded (the CSV is at /v1/jobs/{id}/table).
  if (isTableDoc(result.table))
    panel.append(el("section", { class: "sub", id: "section-table" }, el("h3", { text: "Table" }), tableDoc(result.table, "table")));
}

async function fetchTable(id, pass) {
  const r = await apiJson("/v1/jobs/" + id + "/trajectory?format=table&pass=" + pass);
  return r.ok ? r.body : null;
}

function column(table, name, scale = 1) {
  const i = table.columns.indexOf(name);
  return i < 0 ? null : table.rows.map(r => (r[i] === null ? null : r[i] * scale));
}

async function addCard(grid, id, title, traces, layout, base, wide = false) {
  const card = await AgaPlots.card(grid, id, title, traces, layout, base, wide);
  window.aga.plots[id] = AgaPlots.describe(card.querySelector(".plot"));
  return card;
}

async function renderResult(job, result) {
  warningsBlock(result);
  outcomeBanner(result.summary);
  headlineBlock(result);
  renderSummary(job, result);
  const grid = el("div", { class: "plot-grid" });
  document.getElementById("plots").append(grid);
  const base = "agad-" + job.id.slice(0, 8);
  if (job.type === "optimize" && Array.isArray(result.pareto) && result.pareto.length) await paretoPlot(result, grid, base);
  if (["simulate", "compare", "optimize", "patch"].includes(job.type)) await trajectoryPlots(job, result, grid, base);
  if (Array.isArray(result.samples) && result.samples.length) await monteCarloPlots(result, grid, base);
  const helio = result.summary && result.summary.heliocentric;
  if (job.type === "patch" && helio && helio.before && helio.after_aga) await heliocentricPlot(result.summary, grid, base);
  if (job.type === "tour" && Array.isArray(result.legs) && result.legs.length) await tourPlots(result, grid, base);
  if (job.type === "corridor" && result.summary && Array.isArray(result.summary.corridors)) await corridorPlot(result.summary.corridors, grid, base);
  const scan = job.type === "corridor" && !Array.isArray((result.summary || {}).corridors) ? result.table : null;
  if (scan && Array.isArray(scan.rows)) await corridorScanPlot(result, scan, grid, base);
  else if (result.table && Array.isArray(result.table.columns) && Array.isArray(result.table.rows)) await tablePlot(result.table, grid, base, result);
}

// ---------------------------------------------------------------- patch: heliocentric orbits

const AU_M = 1.495978707e11;          // IAU 2012 Resolution B2
const MU_SUN = 1.32712440018e20;      // m^3/s^2 (DE405)
const OBLIQUITY_J2000 = 84381.448 / 3600 * Math.PI / 180;  // IAU 1976, J2000 ecliptic vs equator

const vsub = (a, b) => a.map((x, i) => x - b[i]);
const vdot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const vcross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const vnorm = a => Math.sqrt(vdot(a, a));
const vscale = (a, k) => a.map(x => x * k);

// J2000 equatorial -> ECLIPJ2000 (a rotation about x by the obliquity).
function toEcliptic(v) {
  const c = Math.cos(OBLIQUITY_J2000), s = Math.sin(OBLIQUITY_J2000);
  return [v[0], c * v[1] + s * v[2], -s * v[1] + c * v[2]];
}

// The two-body conic through (r, v) about the Sun, sampled in true anomaly: the whole ellipse,
// or a hyperbola's branch out to `rmax`. Points in AU (ecliptic x, y).
function conicPoints(r, v, rmax = 12 * AU_M, n = 361) {
  const h = vcross(r, v), hn = vnorm(h);
  const ev = vsub(vscale(vcross(v, h), 1 / MU_SUN), vscale(r, 1 / vnorm(r)));
  const e = vnorm(ev), p = hn * hn / MU_SUN;
  const P = e > 1e-9 ? vscale(ev, 1 / e) : vscale(r, 1 / vnorm(r));
  const Q = vcross(vscale(h, 1 / hn), P);
  let lo = -Math.PI, hi = Math.PI;
  if (e >= 1) {  // r(nu) = p / (1 + e cos nu) <= rmax
    const lim = Math.acos(Math.max(-1, Math.min(1, (p / rmax - 1) / e)));
    lo = -lim; hi = lim;
  }
  const xs = [], ys = [];
  for (let k = 0; k < n; k++) {
    const nu = lo + (hi - lo) * k / (n - 1);
    const rr = p / (1 + e * Math.cos(nu));
    const q = [0, 1, 2].map(j => rr * (Math.cos(nu) * P[j] + Math.sin(nu) * Q[j]));
    xs.push(q[0] / AU_M); ys.push(q[1] / AU_M);
  }
  return { x: xs, y: ys };
}

async function heliocentricPlot(summary, grid, base) {
  const h = summary.heliocentric;
  // The planet: at the patch point, at the spacecraft's position, with the spacecraft's velocity
  // before the encounter less the incoming V-infinity (J2000, rotated into the ecliptic).
  const r = h.before.position_m, vBefore = h.before.velocity_mps;
  const traces = [];
  if (Array.isArray(summary.v_inf_in_vector_j2000_mps)) {
    const vPlanet = vsub(vBefore, toEcliptic(summary.v_inf_in_vector_j2000_mps));
    traces.push(Object.assign({ type: "scatter", mode: "lines", name: (summary.body || "planet") + " orbit",
                                line: { color: "#adb5bd", width: 1 } }, conicPoints(r, vPlanet)));
  }
  const arcs = [["before", h.before, "#1f6feb", "solid"], ["after GA", h.after_ga, AgaPlots.palette.ga, "dash"],
                ["after AGA", h.after_aga, AgaPlots.palette.aga, "solid"]];
  for (const [name, o, color, dash] of arcs)
    if (o && o.position_m && o.velocity_mps)
      traces.push(Object.assign({ type: "scatter", mode: "lines", name, line: { color, dash } }, conicPoints(o.position_m, o.velocity_mps)));
  traces.push({ type: "scatter", mode: "markers", name: "Sun", x: [0], y: [0], marker: { color: "#f59f00", size: 12 } });
  traces.push({ type: "scatter", mode: "markers", name: "encounter", x: [r[0] / AU_M], y: [r[1] / AU_M],
                marker: { color: "#1d2330", size: 8, symbol: "x" } });
  await addCard(grid, "heliocentric", "Heliocentric orbits before and after (ecliptic J2000, two-body)", traces,
                { xaxis: { title: { text: "x [AU]" } }, yaxis: { title: { text: "y [AU]" }, scaleanchor: "x", scaleratio: 1 },
                  legend: { orientation: "h", y: -0.28 }, margin: { l: 64, r: 16, t: 10, b: 96 } }, base);
}

// ---------------------------------------------------------------- tour: the legs in the ecliptic

const J2000_UTC_MS = Date.UTC(2000, 0, 1, 12);  // J2000 = 2000-01-01T12:00 TDB; drawn as if UTC (69 s off)

// A two-body arc about the Sun from (r1, v1) at t1 to the position r2 reached on it, sampled in
// true anomaly (prograde, less than one revolution: the tour's Lambert arcs), with each sample's
// time from Kepler's equation (no iteration: ν gives E or F, and E or F the mean anomaly).
function arcSamples(r1, v1, t1, r2, n = 181) {
  const h = vcross(r1, v1), hn = vnorm(h);
  const ev = vsub(vscale(vcross(v1, h), 1 / MU_SUN), vscale(r1, 1 / vnorm(r1)));
  const e = vnorm(ev), p = hn * hn / MU_SUN;
  const P = e > 1e-9 ? vscale(ev, 1 / e) : vscale(r1, 1 / vnorm(r1));
  const Q = vcross(vscale(h, 1 / hn), P);
  const nuOf = r => Math.atan2(vdot(r, Q), vdot(r, P));
  const nu1 = nuOf(r1);
  let nu2 = nuOf(r2);
  while (nu2 <= nu1) nu2 += 2 * Math.PI;
  const a = p / (1 - e * e), meanMotion = Math.sqrt(MU_SUN / Math.pow(Math.abs(a), 3));
  const out = { x: [], y: [], r: [], t: [] };
  let prevE = null, offset = 0, M1 = null;
  for (let k = 0; k < n; k++) {
    const nu = nu1 + (nu2 - nu1) * k / (n - 1);
    const rr = p / (1 + e * Math.cos(nu));
    const q = [0, 1, 2].map(j => rr * (Math.cos(nu) * P[j] + Math.sin(nu) * Q[j]));
    let M;
    if (e < 1) {
      // E grows with ν; 2 atan2(.., ..) is continuous on (−2π, 2π) and jumps by −4π where ν
      // passes 2π (a near-full revolution from ν₁ > 0), so unwrap it there.
      const E = 2 * Math.atan2(Math.sqrt(1 - e) * Math.sin(nu / 2), Math.sqrt(1 + e) * Math.cos(nu / 2));
      if (prevE !== null && E < prevE - Math.PI) offset += 4 * Math.PI;
      prevE = E;
      M = E + offset - e * Math.sin(E);
    } else {
      const F = 2 * Math.atanh(Math.sqrt((e - 1) / (e + 1)) * Math.tan(nu / 2));
      M = e * Math.sinh(F) - F;
    }
    if (M1 === null) M1 = M;
    out.x.push(q[0] / AU_M); out.y.push(q[1] / AU_M); out.r.push(rr / AU_M);
    out.t.push(t1 + (M - M1) / meanMotion);
  }
  return out;
}

const tdbDate = s => new Date(J2000_UTC_MS + s * 1000).toISOString().replace("Z", "");

async function tourPlots(result, grid, base) {
  const legs = result.legs.filter(l => Array.isArray(l.departure_position_m) && Array.isArray(l.departure_velocity_mps));
  if (legs.length !== result.legs.length) return;
  const flybys = result.flybys || [];
  const traces = [], seen = new Set();
  // Each body's orbit once, the osculating conic at its first encounter (two-body about the Sun).
  const bodyState = [];
  legs.forEach((l, i) => {
    bodyState.push([l.from, l.departure_position_m, vsub(l.departure_velocity_mps, l.v_inf_departure_mps)]);
    if (i === legs.length - 1) bodyState.push([l.to, l.arrival_position_m, vsub(l.arrival_velocity_mps, l.v_inf_arrival_mps)]);
  });
  for (const [name, r, v] of bodyState) {
    if (seen.has(name)) continue;
    seen.add(name);
    traces.push(Object.assign({ type: "scatter", mode: "lines", name: name + " orbit", line: { color: "#ced4da", width: 1 },
                                hoverinfo: "name" }, conicPoints(r, v, 60 * AU_M)));
  }
  const arcs = legs.map(l => arcSamples(l.departure_position_m, l.departure_velocity_mps, l.departure_tdb_s, l.arrival_position_m));
  const colors = ["#1f6feb", "#2f9e44", "#ae3ec9", "#e8590c", "#0c8599", "#c2255c", "#5c940d", "#364fc7"];
  arcs.forEach((a, i) => traces.push({ type: "scatter", mode: "lines", name: `leg ${i + 1}: ${legs[i].from}–${legs[i].to}`,
                                       x: a.x, y: a.y, line: { color: colors[i % colors.length], width: 2 } }));
  traces.push({ type: "scatter", mode: "markers", name: "Sun", x: [0], y: [0], marker: { color: "#f59f00", size: 12 } });
  // Encounters: the launch, each flyby (GA or AGA) and the arrival, labelled with the body.
  const points = [[legs[0].departure_position_m, "launch: " + legs[0].from, "end"]];
  flybys.forEach((f, k) => legs[k] && points.push([legs[k].arrival_position_m, f.body, f.model === "aga" ? "aga" : "ga"]));
  points.push([legs[legs.length - 1].arrival_position_m, "arrival: " + legs[legs.length - 1].to, "end"]);
  const markers = (inner) => [["launch and arrival", "end", "square", "#1d2330"], ["GA flyby (powered or not)", "ga", "circle", AgaPlots.palette.ga],
                              ["AGA flyby", "aga", "diamond", AgaPlots.palette.aga]]
    .map(([name, kind, symbol, color]) => {
      const pts = points.filter(q => q[2] === kind);
      // Labels only where they can be read: the full view's outer encounters, the inner view's all.
      const label = q => (inner || vnorm(q[0]) > 2.5 * AU_M ? q[1] : "");
      return { type: "scatter", mode: "markers+text", name, x: pts.map(q => q[0][0] / AU_M), y: pts.map(q => q[0][1] / AU_M),
               text: pts.map(label), hovertext: pts.map(q => q[1]), textposition: "top center", marker: { symbol, size: 10, color } };
    }).filter(t => t.x.length);
  const eclipticLayout = extra => Object.assign({
    xaxis: { title: { text: "x, ecliptic J2000 [AU]" } },
    yaxis: { title: { text: "y, ecliptic J2000 [AU]" }, scaleanchor: "x", scaleratio: 1 },
    legend: { orientation: "v", x: 1.02, xanchor: "left", y: 1, yanchor: "top" }, margin: { l: 64, r: 16, t: 40, b: 56 } }, extra);
  await addCard(grid, "tour_ecliptic", "The tour in the ecliptic (J2000, two-body legs)",
                traces.concat(markers(false)), eclipticLayout({}), base, true);
  // The inner solar system, where the launch and the inner flybys crowd together at full scale.
  const innerR = Math.max(...points.map(q => vnorm(q[0])).filter(r => r < 2.5 * AU_M), 0) / AU_M;
  if (innerR > 0 && points.some(q => vnorm(q[0]) >= 2.5 * AU_M)) {
    const span = 1.25 * innerR;
    await addCard(grid, "tour_inner", "The inner legs (ecliptic J2000)", traces.concat(markers(true)),
                  eclipticLayout({ xaxis: { title: { text: "x, ecliptic J2000 [AU]" }, range: [-span, span] },
                                   yaxis: { title: { text: "y, ecliptic J2000 [AU]" }, range: [-span, span], scaleanchor: "x", scaleratio: 1 },
                                   showlegend: false }), base);
  }
  // Distance from the Sun against the date, the flybys marked: the tour's profile at a glance.
  const rt = arcs.map((a, i) => ({ type: "scatter", mode: "lines", name: `leg ${i + 1}`, x: a.t.map(tdbDate), y: a.r,
                                    line: { color: colors[i % colors.length] } }));
  const encounters = legs.map(l => [l.arrival_tdb_s, vnorm(l.arrival_position_m) / AU_M, l.to]);
  encounters.unshift([legs[0].departure_tdb_s, vnorm(legs[0].departure_position_m) / AU_M, legs[0].from]);
  rt.push({ type: "scatter", mode: "markers+text", name: "encounters", x: encounters.map(e => tdbDate(e[0])),
            y: encounters.map(e => e[1]), text: encounters.map(e => e[2]), textposition: "top center",
            marker: { color: "#1d2330", size: 8 } });
  await addCard(grid, "tour_distance", "Distance from the Sun", rt,
                { xaxis: { title: { text: "date [TDB]" }, type: "date" }, yaxis: { title: { text: "distance from the Sun [AU]" } } }, base);
  window.aga.tourArcs = arcs.map(a => ({ points: a.x.length, t0: a.t[0], t1: a.t[a.t.length - 1] }));
}

// ---------------------------------------------------------------- corridor: the entry corridor

async function corridorPlot(corridors, grid, base) {
  const rows = corridors.filter(c => typeof c.v_inf_mps === "number").sort((a, b) => a.v_inf_mps - b.v_inf_mps);
  if (!rows.length) return;
  const v = rows.map(c => c.v_inf_mps / 1000);
  const steep = rows.map(c => (Array.isArray(c.feasible_deg) ? c.feasible_deg[0] : null));
  const shallow = rows.map(c => (Array.isArray(c.feasible_deg) ? c.feasible_deg[1] : null));
  const traces = [
    { type: "scatter", mode: "lines+markers", name: "steep bound", x: v, y: steep, line: { color: "#d9480f" } },
    { type: "scatter", mode: "lines+markers", name: "shallow bound", x: v, y: shallow, line: { color: "#1f6feb" },
      fill: "tonexty", fillcolor: "rgba(47, 158, 68, 0.18)" },
  ];
  // Where each limit (g-load, heat flux, impact, miss) cuts the scan, by cause.
  const causes = {};
  for (const c of rows)
    for (const b of c.boundaries || [])
      if (typeof b.flight_path_angle_deg === "number") {
        (causes[b.cause] = causes[b.cause] || { x: [], y: [] }).x.push(c.v_inf_mps / 1000);
        causes[b.cause].y.push(b.flight_path_angle_deg);
      }
  for (const [cause, pts] of Object.entries(causes))
    traces.push({ type: "scatter", mode: "markers", name: "limit: " + cause, x: pts.x, y: pts.y, marker: { size: 7, symbol: "diamond-open" } });
  await addCard(grid, "corridor", "Entry corridor (feasible flight-path angles)", traces,
                { xaxis: { title: { text: "V-infinity [km/s]" } }, yaxis: { title: { text: "entry flight-path angle [deg]" } },
                  legend: { orientation: "h", y: -0.28 }, margin: { l: 64, r: 16, t: 10, b: 96 } }, base);
}

// One corridor (one V-infinity): the scan's peak g-load and heat flux against the entry angle,
// each pass marked by its outcome, the limits as lines and the feasible band shaded.
async function corridorScanPlot(result, scan, grid, base) {
  const col = name => scan.columns.indexOf(name);
  const [ia, io, ig, iq] = ["flight_path_angle_deg", "outcome", "max_g_load", "max_heat_flux_w_cm2"].map(col);
  if (ia < 0 || ig < 0) return;
  const rows = scan.rows.slice().sort((a, b) => a[ia] - b[ia]);
  const symbols = { "skip-out": "circle", flyby: "circle", captured: "square", impact: "x", miss: "triangle-up" };
  const traces = [
    { type: "scatter", mode: "lines+markers", name: "peak g-load", x: rows.map(r => r[ia]), y: rows.map(r => r[ig]),
      text: rows.map(r => r[io]), marker: { symbol: rows.map(r => symbols[r[io]] || "circle"), size: 7 }, line: { color: "#d9480f" } },
  ];
  if (iq >= 0)
    traces.push({ type: "scatter", mode: "lines+markers", name: "peak heat flux", yaxis: "y2", x: rows.map(r => r[ia]), y: rows.map(r => r[iq]),
                  text: rows.map(r => r[io]), marker: { symbol: rows.map(r => symbols[r[io]] || "circle"), size: 7 }, line: { color: "#7048e8" } });
  const c = ((result.spec || {}).corridor) || {};
  const shapes = [];
  const band = (result.summary || {}).feasible_deg;
  if (Array.isArray(band) && band.length === 2)
    shapes.push({ type: "rect", xref: "x", yref: "paper", x0: band[0], x1: band[1], y0: 0, y1: 1,
                  fillcolor: "rgba(47, 158, 68, 0.15)", line: { width: 0 } });
  if (typeof c.max_g_load === "number")
    shapes.push({ type: "line", xref: "paper", x0: 0, x1: 1, yref: "y", y0: c.max_g_load, y1: c.max_g_load, line: { color: "#d9480f", dash: "dash" } });
  if (typeof c.max_heat_flux_w_cm2 === "number")
    shapes.push({ type: "line", xref: "paper", x0: 0, x1: 1, yref: "y2", y0: c.max_heat_flux_w_cm2, y1: c.max_heat_flux_w_cm2, line: { color: "#7048e8", dash: "dash" } });
  await addCard(grid, "corridor_scan", "Entry corridor: peak loads against the entry angle (feasible band shaded, limits dashed)", traces,
                { xaxis: { title: { text: "entry flight-path angle [°]" } }, yaxis: { title: { text: "peak g-load [g]" }, rangemode: "tozero" },
                  yaxis2: { title: { text: "peak heat flux [W/cm²]" }, overlaying: "y", side: "right", rangemode: "tozero", showgrid: false }, shapes,
                  margin: { l: 64, r: 64, t: 40, b: 48 } }, base);
}

async function trajectoryPlots(job, result, grid, base) {
  const passes = (result.trajectory && result.trajectory.passes) || ["aga"];
  const tables = {};
  for (const p of passes) {
    const t = await fetchTable(job.id, p);
    if (t && t.rows.length) tables[p] = t;
  }
  if (!Object.keys(tables).length) return;
  window.aga.trajectoryRows = Object.fromEntries(Object.entries(tables).map(([k, t]) => [k, t.rows.length]));
  const info = result.trajectory || {};
  const entry = (result.summary && result.summary.entry) || {};
  const epoch = info.epoch || entry.epoch || (result.spec && result.spec.epoch);
  const tlabel = "time since " + (epoch ? "entry, " + epoch : "the start") + " [s]";
  const series = (col, scale, label, onlyAga) => Object.entries(tables)
    .filter(([p]) => !onlyAga || p === "aga")
    .map(([p, t]) => ({ type: "scatter", mode: "lines", name: p.toUpperCase(), x: column(t, "time_s"), y: column(t, col, scale),
                        line: { color: AgaPlots.palette[p], dash: p === "ga" ? "dash" : "solid" } }));
  const timeLayout = ytitle => ({ xaxis: { title: { text: tlabel } }, yaxis: { title: { text: ytitle } } });
  await addCard(grid, "altitude", "Altitude", series("altitude_m", 1e-3), timeLayout("altitude [km]"), base);
  await addCard(grid, "velocity", "Velocity (relative to the atmosphere)", series("airspeed_mps", 1e-3), timeLayout("speed [km/s]"), base);
  await addCard(grid, "flight_path_angle", "Flight-path angle", series("flight_path_angle_deg", 1), timeLayout("flight-path angle [°]"), base);
  await addCard(grid, "g_load", "g-load", series("g_load", 1), timeLayout("g-load [g]"), base);
  if (tables.aga) {
    const t = tables.aga, x = column(t, "time_s");
    await addCard(grid, "heat_flux", "Stagnation heat flux (AGA)", [
      { type: "scatter", mode: "lines", name: "convective", x, y: column(t, "convective_heat_flux_w_cm2"), line: { color: "#d9480f" } },
      { type: "scatter", mode: "lines", name: "radiative", x, y: column(t, "radiative_heat_flux_w_cm2"), line: { color: "#7048e8" } },
      { type: "scatter", mode: "lines", name: "total", x, y: column(t, "heat_flux_w_cm2"), line: { color: "#1d2330", dash: "dot" } },
    ], timeLayout("heat flux [W/cm²]"), base);
  }
  // The whole range of bank angles, so a constant 180° is a line at the edge, not a 179–181° axis.
  const bankLayout = timeLayout("bank angle [°]");
  bankLayout.yaxis.range = [-190, 190];
  bankLayout.yaxis.dtick = 45;
  await addCard(grid, "bank", "Bank angle", series("bank_deg", 1), bankLayout, base);
  await addCard(grid, "ground_track", "Ground track", Object.entries(tables).map(([p, t]) => ({
    type: "scatter", mode: "lines", name: p.toUpperCase(), x: column(t, "longitude_deg"), y: column(t, "latitude_deg"),
    line: { color: AgaPlots.palette[p], dash: p === "ga" ? "dash" : "solid" } })),
    { xaxis: { title: { text: "longitude, body-fixed [°]" } }, yaxis: { title: { text: "latitude [°]" } } }, base);
}

async function paretoPlot(result, grid, base) {
  const keys = Object.keys(result.pareto[0].objectives || {});
  const pick = (e, k) => (k in (e.objectives || {}) ? e.objectives[k] : (e.constraints || {})[k]);
  const [kx, ky] = keys.length >= 2 ? [keys[0], keys[1]] : ["max_g_load", keys[0]];
  const traces = [{ type: "scatter", mode: "markers", name: "Pareto front", x: result.pareto.map(e => pick(e, kx)),
                    y: result.pareto.map(e => pick(e, ky)), marker: { color: "#1f6feb", size: 8 } }];
  if (result.chosen) traces.push({ type: "scatter", mode: "markers", name: "chosen", x: [pick(result.chosen, kx)], y: [pick(result.chosen, ky)],
                                   marker: { color: "#d9480f", size: 13, symbol: "star" } });
  await addCard(grid, "pareto", "Pareto front", traces,
                { xaxis: { title: { text: AgaQuantities.axis(kx) } }, yaxis: { title: { text: AgaQuantities.axis(ky) } } }, base);
}

async function monteCarloPlots(result, grid, base) {
  const samples = result.samples;
  const keys = Object.keys(samples[0]).filter(k => k !== "index" && samples.some(s => typeof s[k] === "number"));
  const values = k => samples.map(s => (typeof s[k] === "number" ? s[k] * AgaQuantities.scale(k) : s[k]));
  for (const k of keys.slice(0, 6))
    await addCard(grid, "hist_" + k, "Histogram: " + AgaQuantities.title(k), [{ type: "histogram", name: k, x: values(k), marker: { color: "#1f6feb" } }],
                  { xaxis: { title: { text: AgaQuantities.axis(k, k + " [—]") } }, yaxis: { title: { text: "samples [count]" } }, bargap: 0.05 }, base);
  if (keys.length >= 2) {
    const card = await addCard(grid, "scatter", "Monte Carlo scatter", [], {}, base);
    const plot = card.querySelector(".plot");
    const sx = el("select", { id: "scatter-x" }), sy = el("select", { id: "scatter-y" });
    for (const k of keys) {
      sx.append(el("option", { value: k, text: AgaQuantities.label(k) }));
      sy.append(el("option", { value: k, text: AgaQuantities.label(k) }));
    }
    sy.value = keys[1];
    const redraw = async () => {
      await AgaPlots.draw(plot, [{ type: "scatter", mode: "markers", name: "samples", x: values(sx.value), y: values(sy.value),
                                   text: samples.map(s => s.exit_reason), marker: { size: 6, color: "#1f6feb", opacity: 0.7 } }],
                          { xaxis: { title: { text: AgaQuantities.axis(sx.value, sx.value + " [—]") } },
                            yaxis: { title: { text: AgaQuantities.axis(sy.value, sy.value + " [—]") } } });
      window.aga.plots.scatter = AgaPlots.describe(plot);
    };
    sx.addEventListener("change", redraw); sy.addEventListener("change", redraw);
    card.insertBefore(el("div", { class: "controls" }, el("label", { text: "x " }, sx), " ", el("label", { text: "y " }, sy)), plot);
    await redraw();
  }
}

// A heat map of a result.table {"columns", "rows"}: x, y and the value to pick. A sweep opens on
// its own axes (a launch window: departure against arrival date, a porkchop plot) and on the
// AGA's benefit where the table has it; epochs are drawn as dates.
const EPOCH = /^\d{4}-\d\d-\d\dT[\d:.]+ TDB$/;

async function tablePlot(table, grid, base, result) {
  const numeric = table.columns.filter((c, i) => table.rows.some(r => typeof r[i] === "number"));
  const epochs = table.columns.filter((c, i) => table.rows.length && table.rows.every(r => r[i] === null || EPOCH.test(r[i])));
  const axes = [...epochs, ...numeric];
  if (axes.length < 2 || !numeric.length) return;
  const swept = ((result && result.spec && result.spec.axes) || []).map(a => a.path).filter(p => axes.includes(p));
  const [dx, dy] = swept.length >= 2 ? swept : swept.length === 1 ? [swept[0], axes.find(a => a !== swept[0])] : [axes[0], axes[1]];
  const dz = numeric.find(c => /aga_benefit/.test(c)) || numeric.filter(c => c !== dx && c !== dy).slice(-1)[0];
  if (!dz) return;
  const title = result && result.spec && result.spec.axes ? "Sweep: " + AgaQuantities.title(dz) : "Table heat map";
  const card = await addCard(grid, "table_heatmap", title, [], {}, base);
  const plot = card.querySelector(".plot");
  const sel = (id, options, v) => {
    const s = el("select", { id });
    for (const c of options) s.append(el("option", { value: c, text: AgaQuantities.label(c) }));
    s.value = v;
    return s;
  };
  const sx = sel("heat-x", axes, dx), sy = sel("heat-y", axes, dy), sz = sel("heat-z", numeric, dz);
  const redraw = async () => {
    const [ix, iy, iz] = [sx, sy, sz].map(s => table.columns.indexOf(s.value));
    const [kx, ky, kz] = [sx.value, sy.value, sz.value];
    const shown = (k, v) => (typeof v === "number" ? v * AgaQuantities.scale(k) : typeof v === "string" && EPOCH.test(v) ? v.replace(" TDB", "") : v);
    const order = (a, b) => (typeof a === "number" ? a - b : String(a).localeCompare(String(b)));
    const xs = [...new Set(table.rows.map(r => shown(kx, r[ix])))].sort(order);
    const ys = [...new Set(table.rows.map(r => shown(ky, r[iy])))].sort(order);
    const z = ys.map(() => xs.map(() => null));
    for (const r of table.rows) z[ys.indexOf(shown(ky, r[iy]))][xs.indexOf(shown(kx, r[ix]))] = shown(kz, r[iz]);
    const axis = k => Object.assign({ title: { text: AgaQuantities.axis(k, k + " [—]") } }, epochs.includes(k) ? { type: "date" } : {});
    await AgaPlots.draw(plot, [{ type: "heatmap", name: kz, x: xs, y: ys, z, colorscale: "Viridis",
                                 colorbar: { title: { text: AgaQuantities.axis(kz, kz + " [—]"), side: "right" } } }],
                        { xaxis: axis(kx), yaxis: axis(ky), margin: { l: 90, r: 16, t: 40, b: 64 } });
    window.aga.plots.table_heatmap = AgaPlots.describe(plot);
  };
  for (const s of [sx, sy, sz]) s.addEventListener("change", redraw);
  card.insertBefore(el("div", { class: "controls" }, el("label", { text: "x " }, sx), " ", el("label", { text: "y " }, sy), " ",
                       el("label", { text: "value " }, sz)), plot);
  await redraw();
}

// ---------------------------------------------------------------- start

async function main() {
  document.getElementById("forget-token").addEventListener("click", () => {
    sessionStorage.removeItem("agad-token"); state.token = null; location.reload();
  });
  // /v1/health is public and says whether the other routes need a token, so the page asks
  // before its first request instead of collecting a 401.
  const health = await (await fetch("/v1/health")).json();
  state.authRequired = !!health.auth_required;
  document.getElementById("server-version").textContent = "agad " + (health.version || "");
  document.getElementById("forget-token").hidden = !state.token;
  const m = location.pathname.match(/^\/jobs\/([^/]+)$/);
  if (m) await jobView(decodeURIComponent(m[1])); else await listView();
}

main().catch(e => { console.error(e); document.body.append(el("p", { class: "error", text: String(e) })); });
