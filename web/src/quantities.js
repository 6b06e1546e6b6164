// What a result key means to a reader: its label, its unit and how many digits to show. One
// table for the whole viewer (summaries, sub-tables, plot axes), read off the API's convention
// that a key ends in its SI unit (docs/api.md, "Conventions": altitude_m, velocity_mps,
// heat_flux_w_cm2, ...). Lengths are shown in km and speeds in km/s; the key itself is kept as
// each label's tooltip, so the JSON stays one hover away.
"use strict";

const AgaQuantities = (() => {
  // Longest suffix first. scale multiplies the stored value into the shown unit.
  const suffixes = [
    ["_km2_s2", { unit: "km²/s²", scale: 1 }],
    ["_j_cm2", { unit: "J/cm²", scale: 1 }],
    ["_w_cm2", { unit: "W/cm²", scale: 1 }],
    ["_w_m2", { unit: "W/m²", scale: 1 }],
    ["_j_m2", { unit: "J/m²", scale: 1 }],
    ["_rad_s", { unit: "rad/s", scale: 1 }],
    ["_tdb_s", { unit: "s past J2000 TDB", scale: 1, digits: 12 }],
    ["_mps", { unit: "km/s", scale: 1e-3 }],
    ["_deg", { unit: "°", scale: 1 }],
    ["_rad", { unit: "rad", scale: 1 }],
    ["_kg", { unit: "kg", scale: 1 }],
    ["_m2", { unit: "m²", scale: 1 }],
    ["_pct", { unit: "%", scale: 1 }],
    ["_days", { unit: "days", scale: 1 }],
    ["_pa", { unit: "Pa", scale: 1 }],
    ["_km", { unit: "km", scale: 1 }],
    ["_m", { unit: "km", scale: 1e-3 }],
    ["_s", { unit: "s", scale: 1 }],
  ];
  // Keys whose unit is not in their name (optimisation objectives, load factors, ratios).
  const named = {
    g_load: { unit: "g" }, max_g_load: { unit: "g" },
    max_atmospheric_bending: { unit: "°", label: "atmospheric bending" },
    min_inclination_error: { unit: "°", label: "inclination error" },
    min_raan_error: { unit: "°", label: "RAAN error" },
    cl_scale: { unit: "×" }, cd_scale: { unit: "×" }, density_scale: { unit: "×" },
    zeta: { unit: "", label: "ζ (damping ratio)" },
    eccentricity: { unit: "" }, eccentricity_in: { unit: "" }, eccentricity_out: { unit: "" },
    delta_speed_aga_fraction_of_bound: { unit: "", percent: true, label: "delta_speed_aga_of_the_bound" },
    delta_speed_ga_fraction_of_bound: { unit: "", percent: true, label: "delta_speed_ga_of_the_bound" },
    success_fraction: { unit: "", percent: true },
  };
  // Words spelt as a reader writes them.
  const words = {
    aga: "AGA", ga: "GA", v: "V", inf: "∞", raan: "RAAN", j2000: "J2000", b: "B", sma: "semi-major axis",
    fpa: "flight-path angle", c3: "C3", tdb: "TDB", cl: "C_L", cd: "C_D", ld: "L/D", id: "id", csv: "CSV",
    mc: "Monte Carlo", soi: "SOI", dv: "Δv", std: "σ", ci95: "95 % interval",
  };

  function meta(key) {
    const k = String(key || "");
    const leaf = k.includes(".") ? k.slice(k.lastIndexOf(".") + 1) : k;
    if (named[leaf]) return Object.assign({ scale: 1, stem: named[leaf].label || leaf }, named[leaf]);
    // An epoch is an ISO date in TDB (docs/api.md, "Conventions").
    if (/(^|_)epoch$/.test(leaf)) return { unit: "TDB", scale: 1, stem: leaf };
    for (const [suffix, m] of suffixes)
      if (leaf.endsWith(suffix) && leaf.length > suffix.length)
        return Object.assign({ stem: leaf.slice(0, -suffix.length) }, m);
    return { unit: null, scale: 1, stem: leaf };
  }

  function words_of(stem) {
    const parts = stem.split("_").filter(Boolean);
    const out = [];
    for (let i = 0; i < parts.length; i++) {
      if (parts[i] === "v" && parts[i + 1] === "inf") { out.push("V∞"); i++; continue; }
      if (parts[i] === "b" && parts[i + 1] === "plane") { out.push("B-plane"); i++; continue; }
      if (parts[i] === "b" && parts[i + 1] === "dot") { out.push("B·" + (parts[i + 2] || "").toUpperCase()); i += 2; continue; }
      out.push(words[parts[i]] || parts[i]);
    }
    const text = out.join(" ");
    return text.charAt(0).toUpperCase() + text.slice(1);
  }

  // "Velocity bending AGA [°]"; unit-less quantities have no brackets.
  function label(key) {
    const m = meta(key);
    const base = words_of(m.stem);
    if (m.percent) return base + " [%" + (m.unit ? " " + m.unit : "") + "]";
    return m.unit ? base + " [" + m.unit + "]" : base;
  }

  // A label without its unit (a section or column group).
  function title(key) { return words_of(meta(key).stem); }

  function number(v, digits) {
    if (!Number.isFinite(v)) return String(v);
    if (Number.isInteger(v) && Math.abs(v) < 1e15) return v.toLocaleString("en-US");
    const a = Math.abs(v);
    if (a !== 0 && (a >= 1e9 || a < 1e-3)) return v.toExponential(Math.min(digits, 6) - 1);
    return v.toLocaleString("en-US", { maximumSignificantDigits: digits });
  }

  // The value in the shown unit, as text (without the unit: the label carries it).
  function value(key, v) {
    if (v === null || v === undefined) return "—";
    if (typeof v === "boolean") return v ? "yes" : "no";
    if (typeof v === "number") {
      const m = meta(key);
      const scaled = m.percent ? v * 100 : v * m.scale;
      return number(m.scale !== 1 || m.percent ? Number(scaled.toPrecision(12)) : scaled, m.digits || 6);
    }
    if (Array.isArray(v) && v.every(x => typeof x === "number" || x === null))
      return v.map(x => value(key, x)).join(", ");
    return String(v);
  }

  // Axis title for a plot of `key`; `fallback` where the key says nothing.
  function axis(key, fallback) {
    const m = meta(key);
    return m.unit === null && fallback ? fallback : label(key);
  }

  // What a plotted series is multiplied by to be in the unit its axis names.
  function scale(key) {
    const m = meta(key);
    return m.percent ? 100 : m.scale;
  }

  return { label, title, value, axis, scale, meta };
})();
