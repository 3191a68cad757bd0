// Glue of the force-map report: hands the figures built in Python to
// Plotly.js, places a clickable cell over each curve of the map, sorts and
// filters the table, and shows a curve when its row or cell is clicked.
// The numbers are the batch's own; nothing is computed here but the
// unpacking of the curves' 16-bit data (value = offset + step * n).
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("report-data").textContent);
  const CONFIG = {displaylogo: false, responsive: true};
  const $ = (id) => document.getElementById(id);
  const mapPlot = $("map-plot"), mapCells = $("map"), hist = $("histogram");
  const view = $("curve-view"), viewText = $("curve-text"), viewPlot = $("curve-plot");
  const table = $("curve-table"), body = table.tBodies[0];
  const rowsById = new Map(), cellsById = new Map();
  for (const tr of body.rows) rowsById.set(tr.dataset.curveId, tr);
  const copy = (o) => JSON.parse(JSON.stringify(o));

  function unpack(p) {
    if (!p) return [];
    const bin = atob(p[2]), n = bin.length / 2, out = new Float64Array(n);
    for (let i = 0; i < n; i++) {
      const q = bin.charCodeAt(2 * i) | (bin.charCodeAt(2 * i + 1) << 8);
      out[i] = q === 65535 ? NaN : p[0] + p[1] * q;
    }
    return out;
  }

  // -- the map's cells: one element per curve, over the figure ----------------
  function tip(id) {
    const tr = rowsById.get(id);
    if (!tr) return id;
    const c = tr.cells, why = c[c.length - 1].textContent;
    return id + " (" + tr.dataset.status + ")" + (why ? ": " + why : "") +
      (c[2].textContent ? "\n" + c[2].textContent : "") +
      (tr.dataset.flags ? "\nflags: " + tr.dataset.flags : "");
  }
  for (const [id, x, y, j, k, near] of D.cells) {
    const el = document.createElement("div");
    el.className = "cell " + (rowsById.get(id) ? rowsById.get(id).dataset.status : "");
    el.dataset.curveId = id;
    el.dataset.x = x;
    el.dataset.y = y;
    el.dataset.slot = j;
    el.dataset.slots = k;
    el.dataset.near = near;
    el.title = tip(id);
    el.addEventListener("click", () => show(id));
    mapCells.appendChild(el);
    cellsById.set(id, el);
  }
  function placeCells() {
    const fl = mapPlot._fullLayout;
    if (!fl || !fl.xaxis || !fl.yaxis) return;
    const xa = fl.xaxis, ya = fl.yaxis, px = D.dx === null, MARK = 7;
    const hx = px ? 0 : D.dx / 2, hy = px ? 0 : D.dy / 2;
    for (const el of cellsById.values()) {
      const x = +el.dataset.x, y = +el.dataset.y;
      let l = xa._offset + xa.l2p(x - hx), r = xa._offset + xa.l2p(x + hx);
      let t = ya._offset + ya.l2p(y + hy), b = ya._offset + ya.l2p(y - hy);
      if (px) {  // a marker's size, within half the way to the nearest other curve
        const half = Math.max(1.5, Math.min(MARK, 0.45 * Math.abs(
          xa.l2p(x + +el.dataset.near) - xa.l2p(x)) || MARK));
        l -= half; r += half; t -= half; b += half;
      }
      // curves at one position: the j-th of k slices of the cell
      const w = Math.max(3, Math.abs(r - l)) / +el.dataset.slots;
      el.style.left = Math.min(l, r) + w * +el.dataset.slot + "px";
      el.style.top = Math.min(t, b) + "px";
      el.style.width = w + "px";
      el.style.height = Math.max(3, Math.abs(b - t)) + "px";
    }
  }

  // -- map and histogram of the chosen quantity --------------------------------
  function drawOverview(q) {
    const m = copy(D.maps[q]), h = copy(D.hists[q]);
    Plotly.react(mapPlot, m.data, m.layout, CONFIG).then(placeCells);
    Plotly.react(hist, h.data, h.layout, CONFIG);
  }

  // -- the curve view ------------------------------------------------------------
  let shown = null;
  function show(id) {
    const c = D.curves[id];
    if (!c) return;
    view.dataset.curveId = id;
    viewText.innerHTML = c.html;
    for (const m of [rowsById, cellsById]) {
      if (shown && m.get(shown)) m.get(shown).classList.remove("selected");
      if (m.get(id)) m.get(id).classList.add("selected");
    }
    shown = id;
    const tr = rowsById.get(id);
    if (tr && !tr.hidden) {  // scroll the table, not the page, to the row
      const wrap = tr.closest(".table-wrap"), r = tr.getBoundingClientRect();
      const w = wrap.getBoundingClientRect();
      if (r.top < w.top + 30 || r.bottom > w.bottom) wrap.scrollTop += r.top - w.top - w.height / 2;
    }
    viewPlot.style.display = c.ok ? "" : "none";
    if (!c.ok) return;
    const fig = copy(D.curve_fig);
    fig.data.forEach((trace, i) => {
      const t = c.t[i];
      trace.x = t ? unpack(t[0]) : [];
      trace.y = t ? unpack(t[1]) : [];
    });
    for (const s of fig.layout.shapes || []) {
      if (s.name === "fit range") { s.x0 = c.fr[0]; s.x1 = c.fr[1]; }
    }
    Plotly.react(viewPlot, fig.data, fig.layout, CONFIG);
  }

  // -- the table: sorting and filtering -------------------------------------------
  const heads = table.tHead.rows[0].cells;
  Array.from(heads).forEach((th, k) => th.addEventListener("click", () => {
    const asc = th.dataset.dir !== "asc", num = th.dataset.sort === "num";
    for (const h of heads) delete h.dataset.dir;
    th.dataset.dir = asc ? "asc" : "desc";
    const rows = Array.from(body.rows);
    const key = (tr) => tr.cells[k].dataset.value;
    rows.sort((a, b) => {
      if (num) {
        const va = key(a) === "" ? NaN : +key(a), vb = key(b) === "" ? NaN : +key(b);
        if (isNaN(va) || isNaN(vb)) return isNaN(va) - isNaN(vb);
        return asc ? va - vb : vb - va;
      }
      const o = key(a).localeCompare(key(b), undefined, {numeric: true});
      return asc ? o : -o;
    });
    body.append(...rows);
  }));
  const fs = $("filter-status"), ff = $("filter-flag"), ft = $("filter-text");
  function filter() {
    const st = fs.value, fl = ff.value, tx = ft.value.toLowerCase();
    let n = 0;
    for (const tr of body.rows) {
      const s = tr.dataset.status;
      const vis = (!st || (st === "accepted" ? s !== "failed" : s === st)) &&
        (!fl || tr.dataset.flags.split(" ").includes(fl)) &&
        (!tx || tr.dataset.curveId.toLowerCase().includes(tx));
      tr.hidden = !vis;
      n += vis ? 1 : 0;
    }
    $("table-count").textContent = n + " of " + body.rows.length + " curves shown";
  }
  for (const el of [fs, ff]) el.addEventListener("change", filter);
  ft.addEventListener("input", filter);
  body.addEventListener("click", (ev) => {
    const tr = ev.target.closest("tr[data-curve-id]");
    if (tr) show(tr.dataset.curveId);
  });

  const q = $("quantity");
  q.addEventListener("change", () => drawOverview(q.value));
  drawOverview(q.value);
  mapPlot.on("plotly_afterplot", placeCells);
  filter();
  if (D.first !== null) show(D.first);
})();
