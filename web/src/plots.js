// Plot cards: one Plotly chart with PNG, SVG and CSV downloads. window.aga.plots is what the
// browser test reads back: for each card, its id, the traces' point counts and the axis ranges.
"use strict";

const AgaPlots = (() => {
  const config = { responsive: true, displaylogo: false,
                   toImageButtonOptions: { format: "png", scale: 2 } };
  const palette = { ga: "#7f8c9d", aga: "#d9480f" };

  function csvCell(v) {
    if (v === null || v === undefined) return "";
    const s = String(v);
    return /[",\n]/.test(s) ? '"' + s.replace(/"/g, '""') + '"' : s;
  }

  // The data behind a chart as CSV: one block of columns per trace (x, y and z where present).
  function traceCsv(traces) {
    const cols = [];
    for (const t of traces) {
      const label = (t.name || "trace").replace(/\s+/g, "_");
      for (const axis of ["x", "y", "z"]) {
        if (!t[axis]) continue;
        if (axis === "z" && Array.isArray(t.z[0])) {  // a heat map: long form x, y, z
          const rows = [];
          t.y.forEach((yv, i) => t.x.forEach((xv, j) => rows.push([xv, yv, t.z[i][j]])));
          cols.push({ name: label + "_x", values: rows.map(r => r[0]) },
                    { name: label + "_y", values: rows.map(r => r[1]) },
                    { name: label + "_z", values: rows.map(r => r[2]) });
          continue;
        }
        if (axis !== "z" && t.z && Array.isArray(t.z[0])) continue;
        cols.push({ name: label + "_" + (t[axis + "title"] || axis), values: Array.from(t[axis]) });
      }
    }
    const n = Math.max(0, ...cols.map(c => c.values.length));
    const lines = [cols.map(c => csvCell(c.name)).join(",")];
    for (let i = 0; i < n; i++) lines.push(cols.map(c => csvCell(c.values[i])).join(","));
    return lines.join("\n") + "\n";
  }

  function download(name, text, type) {
    const url = URL.createObjectURL(new Blob([text], { type }));
    const a = document.createElement("a");
    a.href = url; a.download = name;
    document.body.appendChild(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  function button(label, onClick, cls) {
    const b = document.createElement("button");
    b.textContent = label; b.className = cls; b.addEventListener("click", onClick);
    return b;
  }

  // Adds a card to `container`; returns the plot's div once drawn.
  // `wide`: the card spans the grid's row (a map that needs the room).
  async function card(container, id, title, traces, layout, fileBase, wide = false) {
    const div = document.createElement("div");
    div.className = wide ? "plot-card wide" : "plot-card"; div.id = "card-" + id;
    const h = document.createElement("h3"); h.textContent = title;
    const plot = document.createElement("div"); plot.className = "plot"; plot.id = "plot-" + id;
    const bar = document.createElement("div"); bar.className = "downloads";
    const base = (fileBase || "agad") + "-" + id;
    bar.append(
      button("PNG", () => Plotly.downloadImage(plot, { format: "png", filename: base, scale: 2 }), "dl-png"),
      button("SVG", () => Plotly.downloadImage(plot, { format: "svg", filename: base }), "dl-svg"),
      button("CSV", () => download(base + ".csv", traceCsv(plot.data), "text/csv"), "dl-csv"));
    div.append(h, plot, bar);
    container.appendChild(div);
    await draw(plot, traces, layout);
    return div;
  }

  // The top margin holds the legend (left) and Plotly's toolbar (right), so neither covers
  // the data or a colour bar's title.
  async function draw(plot, traces, layout) {
    const full = Object.assign({ margin: { l: 64, r: 16, t: 40, b: 48 },
                                 legend: { orientation: "h", x: 0, xanchor: "left", y: 1.02, yanchor: "bottom" },
                                 hovermode: "closest" }, layout);
    if (full.margin && full.margin.t < 40) full.margin = Object.assign({}, full.margin, { t: 40 });
    await Plotly.react(plot, traces, full, config);
  }

  // What the test checks: points per trace and the ranges Plotly chose for the axes.
  function describe(plot) {
    const fl = plot._fullLayout || {};
    const range = ax => (fl[ax] && fl[ax].range) ? fl[ax].range.slice() : null;
    return {
      id: plot.id,
      traces: (plot.data || []).map(t => ({ name: t.name || "", type: t.type || "scatter",
        points: t.z && Array.isArray(t.z[0]) ? t.z.length * t.z[0].length : (t.x || t.y || []).length })),
      xaxis: range("xaxis"), yaxis: range("yaxis"),
      titles: ["xaxis", "yaxis", "yaxis2"].filter(ax => fl[ax] && fl[ax].title && (ax !== "yaxis2" || fl[ax].overlaying))
        .map(ax => fl[ax].title.text || ""),
    };
  }

  return { card, draw, describe, palette, traceCsv };
})();
