// postproc 3D preview: the robot on the tool path, a slider over the CL points, the γ map beside it.
// Reads the JSON in #preview-data (written by postproc.report.preview); needs nothing but plotly.js,
// which is inlined above. No network access, no server.
(function () {
  "use strict";
  var tStart = performance.now();
  var D = JSON.parse(document.getElementById("preview-data").textContent);
  var TYPES = { f4: Float32Array, f8: Float64Array, i4: Int32Array, u1: Uint8Array };

  function arr(e) {
    var bin = atob(e.b64), n = bin.length, bytes = new Uint8Array(n);
    for (var i = 0; i < n; i++) bytes[i] = bin.charCodeAt(i);
    return new TYPES[e.dtype](bytes.buffer);
  }
  function fmt(x, digits) { return (x === null || !isFinite(x)) ? "—" : x.toFixed(digits); }
  function thousands(n) { return String(n).replace(/\B(?=(\d{3})+(?!\d))/g, " "); }
  function byId(id) { return document.getElementById(id); }

  var N = D.n_points;
  var xyz = arr(D.path.xyz), kappa = arr(D.path.kappa);
  var shown = arr(D.shown), K = shown.length;
  var frames = arr(D.frames), ghostFrames = arr(D.ghost_frames);
  var L = frames.length / (12 * K);
  var qDeg = arr(D.q_deg), ghostQDeg = arr(D.ghost_q_deg);
  var gammaDeg = arr(D.gamma_deg), ghostGammaDeg = arr(D.ghost_gamma_deg);
  var kShown = arr(D.kappa), ghostKappa = arr(D.ghost_kappa), lines = arr(D.line);
  function clearanceOf(e) {
    return e ? { mm: arr(e.mm), part: arr(e.part), n: e.obstacles.length, obstacles: e.obstacles, parts: e.parts,
      exact: e.exact_below_mm } : null;
  }
  var clr = clearanceOf(D.clearance), ghostClr = clearanceOf(D.ghost_clearance);
  var nJ = D.joint_names.length;

  // ---- the path, coloured by κ (every point) ----
  var px = new Float32Array(N), py = new Float32Array(N), pz = new Float32Array(N);
  var kmin = Infinity, kmax = -Infinity, bad = [];
  for (var i = 0; i < N; i++) {
    px[i] = xyz[3 * i]; py[i] = xyz[3 * i + 1]; pz[i] = xyz[3 * i + 2];
    var k = kappa[i];
    if (isFinite(k)) { if (k < kmin) kmin = k; if (k > kmax) kmax = k; } else bad.push(i);
  }
  var anyKappa = isFinite(kmin);
  if (!anyKappa) { kmin = 0; kmax = 1; }
  var kcol = new Float32Array(N), hover = new Array(N);
  for (i = 0; i < N; i++) {
    kcol[i] = isFinite(kappa[i]) ? kappa[i] : kmin;
    hover[i] = "point " + (i + 1) + "<br>κ " + fmt(kappa[i], 4) + " N/µm";
  }
  function pick(list) {
    var x = [], y = [], z = [], t = [];
    list.forEach(function (j) { x.push(px[j]); y.push(py[j]); z.push(pz[j]); t.push(hover[j]); });
    return { x: x, y: y, z: z, text: t };
  }

  // ---- the robot: every solid moves with its link frame ----
  function assemble(solids) {
    var nv = 0, nf = 0, parts = [];
    solids.forEach(function (s) {
      var v = arr(s.vertices), f = arr(s.faces);
      parts.push({ v: v, f: f, frame: s.frame, colour: s.colour, offset: nv });
      nv += v.length / 3; nf += f.length / 3;
    });
    var local = new Float32Array(3 * nv), vframe = new Int32Array(nv);
    var I = new Int32Array(nf), J = new Int32Array(nf), Kf = new Int32Array(nf), colours = new Array(nf);
    var fi = 0;
    parts.forEach(function (p) {
      local.set(p.v, 3 * p.offset);
      for (var a = 0; a < p.v.length / 3; a++) vframe[p.offset + a] = p.frame;
      for (var b = 0; b < p.f.length / 3; b++, fi++) {
        I[fi] = p.f[3 * b] + p.offset; J[fi] = p.f[3 * b + 1] + p.offset; Kf[fi] = p.f[3 * b + 2] + p.offset;
        colours[fi] = p.colour;
      }
    });
    return { n: nv, local: local, vframe: vframe, i: I, j: J, k: Kf, colours: colours };
  }
  var robot = assemble(D.solids);

  // World coordinates of the robot's vertices at shown point s from frames (K, L, 12): rows of [R | t].
  function pose(model, F, s) {
    var x = new Float32Array(model.n), y = new Float32Array(model.n), z = new Float32Array(model.n);
    var ok = true;
    for (var v = 0; v < model.n; v++) {
      var f = model.vframe[v], lx = model.local[3 * v], ly = model.local[3 * v + 1], lz = model.local[3 * v + 2];
      if (f < 0) { x[v] = lx; y[v] = ly; z[v] = lz; continue; }
      var o = (s * L + f) * 12;
      x[v] = F[o] * lx + F[o + 1] * ly + F[o + 2] * lz + F[o + 3];
      y[v] = F[o + 4] * lx + F[o + 5] * ly + F[o + 6] * lz + F[o + 7];
      z[v] = F[o + 8] * lx + F[o + 9] * ly + F[o + 10] * lz + F[o + 11];
      if (!isFinite(x[v])) ok = false;
    }
    return { x: x, y: y, z: z, ok: ok };
  }

  var b = D.bounds, span = [b[0][1] - b[0][0], b[1][1] - b[1][0], b[2][1] - b[2][0]];
  var big = Math.max(span[0], span[1], span[2]);
  var lighting = { ambient: 0.55, diffuse: 0.75, specular: 0.25, roughness: 0.6, fresnel: 0.1 };
  var first = 0;
  if (D.weakest !== null) {  // open at the weakest point (the nearest shown one; it is always shown)
    for (var q0 = 0; q0 < K; q0++) if (shown[q0] === D.weakest) first = q0;
  }
  var p0 = pose(robot, frames, first), g0 = pose(robot, ghostFrames, first), restPose = p0;
  for (var q1 = 0; q1 < K && !restPose.ok; q1++) restPose = pose(robot, frames, q1);
  var planOn0 = p0.ok, ghostOn0 = g0.ok && !!D.ghost_name;
  if (!p0.ok) p0 = restPose;
  if (!g0.ok) g0 = restPose;
  var T = {}; // trace indices
  var traces = [];
  function add(name, trace) { T[name] = traces.length; traces.push(trace); }
  add("path", {
    type: "scatter3d", mode: "lines", name: "tool path (κ)", x: px, y: py, z: pz, text: hover,
    hoverinfo: "text", line: { width: 5, color: kcol, colorscale: "Viridis", cmin: kmin, cmax: kmax,
      showscale: anyKappa,
      colorbar: { title: { text: "κ (N/µm)", side: "right" }, len: 0.55, thickness: 12, x: 0.0, xanchor: "left" } },
    showlegend: false
  });
  var st = pick(D.segment_starts);
  add("starts", Object.assign(st, { type: "scatter3d", mode: "markers", name: "segment start", hoverinfo: "text",
    marker: { size: 3.5, symbol: "diamond", color: "#222" } }));
  var rc = pick(D.reconfigurations);
  add("reconf", Object.assign(rc, { type: "scatter3d", mode: "markers", name: "reconfiguration", hoverinfo: "text",
    marker: { size: 6, symbol: "x", color: "#d81b60" } }));
  if (bad.length) {
    add("bad", Object.assign(pick(bad), { type: "scatter3d", mode: "markers", name: "no feasible pose",
      hoverinfo: "text", marker: { size: 3, symbol: "x", color: "#888" } }));
  }
  if (D.weakest !== null) {
    var w = pick([D.weakest]);
    add("weakest", Object.assign(w, { type: "scatter3d", mode: "markers+text", name: "weakest point",
      hoverinfo: "text", textposition: "top center", texttemplate: "weakest",
      textfont: { color: "#b71c1c", size: 11 }, marker: { size: 9, symbol: "circle-open", color: "#e41a1c" } }));
  }
  add("robot", { type: "mesh3d", name: "robot (plan)", x: p0.x, y: p0.y, z: p0.z, i: robot.i, j: robot.j,
    k: robot.k, facecolor: robot.colours, flatshading: false, lighting: lighting, hoverinfo: "skip",
    showlegend: false, visible: planOn0 });
  add("ghost", { type: "mesh3d", name: "ghost", x: g0.x, y: g0.y, z: g0.z, i: robot.i, j: robot.j, k: robot.k,
    color: "#4a7ab5", opacity: 0.22, flatshading: false, lighting: lighting, hoverinfo: "skip",
    showlegend: false, visible: ghostOn0 });
  if (D.static_solids.length) {
    var fixed = assemble(D.static_solids), fp = pose(fixed, frames, 0);
    add("static", { type: "mesh3d", name: "cell", x: fp.x, y: fp.y, z: fp.z, i: fixed.i, j: fixed.j,
      k: fixed.k, facecolor: fixed.colours, opacity: 0.55, lighting: lighting, hoverinfo: "skip" });
  }
  add("tip", { type: "scatter3d", mode: "markers", name: "current point", x: [px[shown[first]]],
    y: [py[shown[first]]], z: [pz[shown[first]]], hoverinfo: "skip", marker: { size: 5, color: "#000", symbol: "circle" } });

  function axis(r, title) {
    return { range: r, title: { text: title }, backgroundcolor: "#f0f2f5", gridcolor: "#d5d9de",
      zerolinecolor: "#b5bcc4", showspikes: false };
  }
  // Cameras: the cell (the middle between the robot's base and the path, from the front left and
  // above) and the part (the path's box, from closer). Plotly's camera works in the scene's
  // normalised box: the data box centred at 0 with the sides of the aspect ratio.
  var ar = [span[0] / big * 1.6, span[1] / big * 1.6, span[2] / big * 1.6];
  function normalised(point) {
    var c = {};
    ["x", "y", "z"].forEach(function (key, d) { c[key] = ((point[d] - (b[d][0] + b[d][1]) / 2) / span[d]) * ar[d]; });
    return c;
  }
  var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (i = 0; i < N; i++) {
    var pt = [px[i], py[i], pz[i]];
    for (var d = 0; d < 3; d++) { if (pt[d] < lo[d]) lo[d] = pt[d]; if (pt[d] > hi[d]) hi[d] = pt[d]; }
  }
  var mid = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  function camera(view) {
    var c, dist;
    if (view === "part") {
      var size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0.05 * big) * 3.0;
      c = normalised(mid); dist = size / big * 1.6;
    } else {
      c = normalised([0.5 * mid[0], 0.5 * mid[1], (b[2][0] + b[2][1]) / 2]); dist = 1.9;
    }
    var e = [0.26, -0.9, 0.4], n = Math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    return { center: c, eye: { x: c.x + dist * e[0] / n, y: c.y + dist * e[1] / n, z: c.z + dist * e[2] / n },
      up: { x: 0, y: 0, z: 1 } };
  }
  var sceneLayout = {
    margin: { l: 0, r: 0, t: 0, b: 0 }, showlegend: false, uirevision: "keep",
    scene: {
      xaxis: axis(b[0], "x (m)"), yaxis: axis(b[1], "y (m)"), zaxis: axis(b[2], "z (m)"),
      aspectmode: "manual", aspectratio: { x: span[0] / big * 1.6, y: span[1] / big * 1.6, z: span[2] / big * 1.6 },
      camera: camera("cell"), uirevision: "keep"
    }
  };
  var config = { displaylogo: false, responsive: true, scrollZoom: true,
    modeBarButtonsToRemove: ["toImage", "sendDataToCloud"] };

  // ---- the γ map: κ over point × γ, reasons in their colours, γ of the plan and the baselines ----
  var M = D.map, pe = M.point_edges, ge = M.gamma_edges_deg;
  var nc = pe.length - 1, nr = ge.length - 1;
  var mk = arr(M.kappa), mr = arr(M.reason);
  // One heatmap trace for κ and the reasons, so that every drawn cell is one bin of the reduced map
  // (two overlaid traces would let the upper one's sub-pixel cells cover the lower one's): z in
  // [0, REASON_BAND) codes a reason, z in [REASON_BAND, 1] κ from its minimum to its maximum.
  var mmin = Infinity, mmax = -Infinity, r, c;
  for (i = 0; i < mk.length; i++) if (!mr[i] && isFinite(mk[i])) { if (mk[i] < mmin) mmin = mk[i]; if (mk[i] > mmax) mmax = mk[i]; }
  if (!isFinite(mmin)) { mmin = 0; mmax = 1; }
  var mspan = mmax > mmin ? mmax - mmin : 1, REASON_BAND = 0.3, NREASONS = M.all_reasons.length;
  var reasonName = {}, colourOf = {};
  M.all_reasons.forEach(function (x) { reasonName[x.code] = x.name; colourOf[x.code] = x.colour; });
  var zMap = [], tMap = [];
  for (r = 0; r < nr; r++) {
    var rowZ = new Float32Array(nc), rowT = new Array(nc);
    for (c = 0; c < nc; c++) {
      var val = mk[c * nr + r], code = mr[c * nr + r];
      if (code) { rowZ[c] = (code - 0.5) / NREASONS * REASON_BAND; rowT[c] = reasonName[code] || "infeasible"; }
      else if (isFinite(val)) { rowZ[c] = REASON_BAND + (1 - REASON_BAND) * (val - mmin) / mspan; rowT[c] = "κ " + val.toFixed(3) + " N/µm"; }
      else { rowZ[c] = NaN; rowT[c] = "not evaluated"; }
    }
    zMap.push(rowZ); tMap.push(rowT);
  }
  var VIRIDIS = ["#440154", "#482878", "#3e4989", "#31688e", "#26828e", "#1f9e89", "#35b779", "#6ece58",
    "#b5de2b", "#fde725"];
  var mapScale = [];
  for (var cde = 1; cde <= NREASONS; cde++) {
    var col = colourOf[cde] || "#ffffff";
    mapScale.push([(cde - 1) / NREASONS * REASON_BAND, col], [cde / NREASONS * REASON_BAND * 0.999999, col]);
  }
  VIRIDIS.forEach(function (v, n) { mapScale.push([REASON_BAND + (1 - REASON_BAND) * n / (VIRIDIS.length - 1), v]); });
  var xe = pe.map(function (e) { return e + 0.5; });
  var mapTraces = [{
    type: "heatmap", name: "γ map", x: xe, y: ge, z: zMap, text: tMap, zmin: 0, zmax: 1, colorscale: mapScale,
    showscale: false, zsmooth: false, hovertemplate: "point %{x:.0f}<br>γ %{y:.0f}°<br>%{text}<extra></extra>"
  }, {  // carries the κ colour bar only
    type: "scatter", mode: "markers", x: [null], y: [null], hoverinfo: "skip", showlegend: false,
    marker: { color: [mmin, mmax], cmin: mmin, cmax: mmax, colorscale: "Viridis", showscale: true,
      colorbar: { title: { text: "κ (N/µm)", side: "right" }, thickness: 10, len: 0.9 } }
  }];
  Object.keys(M.lines).reverse().forEach(function (name) {  // the plan last, on top
    var ln = M.lines[name], x = arr(ln.x), y = arr(ln.y);
    if (name === "plan") {  // white on a black outline
      mapTraces.push({ type: "scatter", mode: "lines", x: x, y: y, hoverinfo: "skip", line: { color: "#000", width: 3 } });
    }
    mapTraces.push({ type: "scatter", mode: "lines", name: ln.label, x: x, y: y, hoverinfo: "skip",
      line: { color: ln.colour, width: name === "plan" ? 1.5 : 1, dash: ln.dash } });
  });
  var mapLayout = {
    margin: { l: 46, r: 8, t: 24, b: 36 }, uirevision: "keep",
    title: { text: "γ map (" + D.index + ", " + D.objective + ")", font: { size: 12 }, x: 0.02 },
    xaxis: { title: { text: "CL point" }, range: [0.5, N + 0.5], showgrid: false },
    yaxis: { title: { text: "γ (deg)" }, range: [ge[0], ge[nr]], showgrid: false },
    showlegend: false  // the legend is HTML below the map (it wraps in a narrow window)
  };

  // ---- legends and header ----
  byId("title").textContent = "postproc preview: " + D.title;
  var minPlan = null;
  if (D.weakest !== null) minPlan = kappa[D.weakest];
  function count(n, word) { return thousands(n) + " " + word + (n === 1 ? "" : "s"); }
  byId("summary").textContent = D.robot + " · " + count(N, "CL point") + ", " + count(D.segment_starts.length,
    "segment") + ", " + count(D.reconfigurations.length, "reconfiguration") + " · slider: " + thousands(K) +
    (K < N ? " points (every point is in the κ colour)" : " points") +
    (minPlan !== null ? " · weakest κ " + fmt(minPlan, 4) + " N/µm at point " + (D.weakest + 1) : "");
  var sl = byId("view3d-legend");
  function chip(parent, colour, label) {
    var c = document.createElement("span"); c.className = "chip"; c.style.background = colour;
    parent.appendChild(c); parent.appendChild(document.createTextNode(label));
  }
  chip(sl, "#f28c28", "robot, plan");
  if (D.ghost_name) chip(sl, "rgba(74,122,181,0.4)", "ghost: " + D.ghost_label);
  chip(sl, "#222", "segment start");
  chip(sl, "#d81b60", "reconfiguration");
  chip(sl, "#e41a1c", "weakest point");
  function lineChip(parent, colour, dash, label) {
    var c = document.createElement("span"); c.className = "line-chip";
    c.style.borderTop = "2px " + ({ dash: "dashed", dot: "dotted" }[dash] || "solid") + " " + colour;
    if (colour === "#ffffff") c.style.outline = "1px solid #000";
    parent.appendChild(c); parent.appendChild(document.createTextNode(label));
  }
  var ml = byId("gammamap-legend");
  Object.keys(M.lines).forEach(function (name) {
    var ln = M.lines[name];
    lineChip(ml, ln.colour, ln.dash, name === "plan" ? "plan (" + D.objective + ")" : ln.label);
  });
  ml.appendChild(document.createElement("br"));
  M.reasons.forEach(function (x) { chip(ml, x.colour, x.name + " (" + thousands(x.cells) + " cells)"); });
  if (nc < N) ml.appendChild(document.createTextNode("  · " + thousands(N) + " points in " + nc +
    " columns, worst value per column"));
  byId("plan-head").textContent = "plan (" + D.objective + ")";
  byId("ghost-head").textContent = D.ghost_name ? "ghost" : "ghost: none";
  byId("ghost-head").title = D.ghost_name ? "ghost: " + D.ghost_label : "no minimum-joint-motion baseline";

  // ---- the values table ----
  var body = byId("values-body"), cells = {};
  function row(key, label) {
    var tr = document.createElement("tr"), th = document.createElement("td");
    th.textContent = label; tr.appendChild(th);
    var a = document.createElement("td"), g = document.createElement("td");
    a.id = "v-" + key; g.id = "g-" + key; g.className = "ghost";
    tr.appendChild(a); tr.appendChild(g); body.appendChild(tr);
    cells[key] = [a, g];
  }
  row("gamma", "γ (deg)"); row("kappa", "κ (N/µm)");
  D.joint_names.forEach(function (nm, j) { row("q" + j, nm + " (deg)"); });

  // ---- state ----
  var scene = byId("view3d"), map = byId("gammamap"), slider = byId("slider");
  slider.max = String(K - 1);
  var current = -1, playing = false, timer = null;
  var starts = D.segment_starts;
  function segmentOf(p) {
    var lo = 0, hi = starts.length - 1;
    while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (starts[mid] <= p) lo = mid; else hi = mid - 1; }
    return lo;
  }
  function nearestShown(p) {
    var lo = 0, hi = K - 1;
    while (lo < hi) { var mid = (lo + hi) >> 1; if (shown[mid] < p) lo = mid + 1; else hi = mid; }
    if (lo > 0 && Math.abs(shown[lo - 1] - p) <= Math.abs(shown[lo] - p)) lo -= 1;
    return lo;
  }
  // The shown pose's clearance to each obstacle, nearest first, with the part of robot or tool
  // nearest to it: "clearance 12.3 mm: spindle body to fixture · part 23.8 mm (cutter) · table ≥ 61.0 mm".
  // A value at or above the query's exact range is a lower bound (≥), its nearest part unknown.
  function clearanceText(clr, s) {
    if (!clr) return "clearance: no obstacles in this cell";
    var items = [];
    for (var j = 0; j < clr.n; j++) {
      var v = clr.mm[s * clr.n + j], p = clr.part[s * clr.n + j];
      if (isNaN(v)) continue;
      var bound = clr.exact !== null && v >= clr.exact;
      items.push({ v: v, bound: bound, obstacle: clr.obstacles[j], part: p >= 0 && !bound ? clr.parts[p] : null });
    }
    if (!items.length) return clr.n ? "clearance: no pose at this point" : "clearance: no obstacles in this cell";
    items.sort(function (a, b) { return a.v - b.v; });
    function mm(it) { return (it.bound ? "≥ " : "") + fmt(isFinite(it.v) ? it.v : clr.exact, 1) + " mm"; }
    var f = items[0], out;
    if (f.v <= 0) out = "collision: " + (f.part ? f.part + " in " : "") + f.obstacle + ", " + fmt(-f.v, 1) + " mm deep";
    else out = "clearance " + mm(f) + ": " + (f.part ? f.part + " to " : "") + f.obstacle;
    for (var i = 1; i < items.length; i++) {
      var it = items[i], part = it.part ? " (" + it.part + ")" : "";
      out += " · " + it.obstacle + (it.v <= 0 ? ": collision, " + fmt(-it.v, 1) + " mm deep" : " " + mm(it)) + part;
    }
    return out;
  }
  function text(s) {
    var p = shown[s];
    byId("where").textContent = "point " + thousands(p + 1) + " of " + thousands(N) + " · line " + lines[s] +
      " · segment " + (segmentOf(p) + 1) + " of " + starts.length;
    byId("cl-line").textContent = D.cl_text[s];
    cells.gamma[0].textContent = fmt(gammaDeg[s], 2); cells.gamma[1].textContent = fmt(ghostGammaDeg[s], 2);
    cells.kappa[0].textContent = fmt(kShown[s], 4); cells.kappa[1].textContent = fmt(ghostKappa[s], 4);
    for (var j = 0; j < nJ; j++) {
      cells["q" + j][0].textContent = fmt(qDeg[s * nJ + j], 3);
      cells["q" + j][1].textContent = fmt(ghostQDeg[s * nJ + j], 3);
    }
    byId("clearance").textContent = clearanceText(clr, s);
    byId("ghost-clearance").textContent = ghostClr ? "ghost: " + clearanceText(ghostClr, s) : "";
    byId("slider-label").textContent = "point " + thousands(p + 1) + " (" + (s + 1) + " / " + thousands(K) + ")";
  }
  // The current point on the γ map: an overlay over the plot area (a relayout of shapes would
  // redraw the whole heatmap on every step).
  var cursor = byId("map-cursor"), dot = byId("map-dot");
  function placeCursor(s) {
    var area = map.querySelector(".nsewdrag"), xr = map.layout.xaxis.range, yr = map.layout.yaxis.range;
    if (!area || !xr || !yr) return;
    var a = area.getBoundingClientRect(), m = map.getBoundingClientRect();
    var p = shown[s] + 1, g = gammaDeg[s];
    var fx = (p - xr[0]) / (xr[1] - xr[0]);
    cursor.style.display = fx >= 0 && fx <= 1 ? "block" : "none";
    cursor.style.left = (a.left - m.left + fx * a.width) + "px";
    cursor.style.top = (a.top - m.top) + "px";
    cursor.style.height = a.height + "px";
    if (isFinite(g)) {
      var gw = ((g + 180) % 360 + 360) % 360 - 180, fy = (gw - yr[0]) / (yr[1] - yr[0]);
      dot.style.display = fx >= 0 && fx <= 1 && fy >= 0 && fy <= 1 ? "block" : "none";
      dot.style.left = (a.left - m.left + fx * a.width) + "px";
      dot.style.top = (a.top - m.top + (1 - fy) * a.height) + "px";
    } else {
      dot.style.display = "none";
    }
  }
  // A hidden robot keeps finite coordinates (its last finite pose): no NaN goes to plotly.
  var lastPose = restPose;
  function draw(s) {
    var pp = pose(robot, frames, s), gp = pose(robot, ghostFrames, s), p = shown[s];
    var planOn = pp.ok, ghostOn = byId("show-ghost").checked && gp.ok && !!D.ghost_name;
    if (planOn) lastPose = pp;
    var pr = planOn ? pp : lastPose, gr = ghostOn ? gp : lastPose;
    placeCursor(s);
    return Plotly.restyle(scene, {
      x: [pr.x, gr.x, [px[p]]], y: [pr.y, gr.y, [py[p]]], z: [pr.z, gr.z, [pz[p]]],
      visible: [planOn, ghostOn, true]
    }, [T.robot, T.ghost, T.tip]);
  }

  // Show shown point s: the text at once, the 3D view and the map cursor in turn. Draws are
  // chained; one that a newer request has overtaken is skipped. Resolves when s is drawn (or skipped).
  var chain = Promise.resolve(), wanted = -1;
  function show(s) {
    s = Math.max(0, Math.min(K - 1, s | 0));
    if (String(slider.value) !== String(s)) slider.value = String(s);
    text(s);
    current = s; wanted = s;
    chain = chain.then(function () { return wanted === s ? draw(s) : null; }).catch(function (err) {
      document.documentElement.setAttribute("data-error", String(err));  // and the next draws go on
    });
    return chain;
  }
  function stop() { playing = false; if (timer) clearTimeout(timer); timer = null; byId("play").textContent = "▶ play"; }
  function tick() {
    if (!playing) return;
    if (current >= K - 1) { stop(); return; }
    var stepN = Math.max(1, Math.round(K / 600));
    show(current + stepN).then(function () { if (playing) timer = setTimeout(tick, 40); });
  }
  function play() {
    if (playing) { stop(); return; }
    if (current >= K - 1) show(0);
    playing = true; byId("play").textContent = "❚❚ pause"; tick();
  }

  slider.addEventListener("input", function () { stop(); show(+slider.value); });
  byId("play").addEventListener("click", play);
  byId("show-ghost").addEventListener("change", function () { show(current); });
  var view = "cell";
  byId("view").addEventListener("click", function () {
    view = view === "cell" ? "part" : "cell";
    byId("view").textContent = view === "cell" ? "zoom to part" : "whole cell";
    Plotly.relayout(scene, { "scene.camera": camera(view) });
  });
  document.addEventListener("keydown", function (e) {
    if (e.key === " " && e.target === document.body) { e.preventDefault(); play(); }
  });

  var t0 = performance.now(), tScene = 0, tMap = 0;
  window.postprocPreview = { ready: false, count: K, show: show, state: function () {
    return { index: current, point: shown[current], line: lines[current], cl: D.cl_text[current] };
  } };
  slider.value = String(first); text(first); current = first;  // the panel's final height first
  Promise.all([
    Plotly.newPlot(scene, traces, sceneLayout, config).then(function () { tScene = performance.now(); }),
    Plotly.newPlot(map, mapTraces, mapLayout, config).then(function () { tMap = performance.now(); })])
    .then(function () {
      scene.on("plotly_click", function (ev) {
        var pt = ev.points && ev.points[0];
        if (pt && pt.curveNumber === T.path) { stop(); show(nearestShown(pt.pointNumber)); }
      });
      map.on("plotly_click", function (ev) {
        var pt = ev.points && ev.points[0];
        if (pt) { stop(); show(nearestShown(Math.round(pt.x) - 1)); }
      });
      map.on("plotly_relayout", function () { placeCursor(current); });
      window.addEventListener("resize", function () { placeCursor(current); });
      placeCursor(first);
      return null;
    })
    .then(function () {
      window.postprocPreview.ready = true;
      window.postprocPreview.readyMs = performance.now();
      window.postprocPreview.timings = { scriptStart: tStart, dataReady: t0, scene: tScene, map: tMap,
        ready: performance.now() };
      document.documentElement.setAttribute("data-ready", "1");
    }, function (err) {
      document.documentElement.setAttribute("data-error", String(err));
      throw err;
    });
})();
