// The field page: the client protocol over /ws, drawn as SVG.
"use strict";
const $ = (id) => document.getElementById(id);
const NS = "http://www.w3.org/2000/svg";
const state = { plan: null, version: 0, planAt: 0, story: 0, view: null, retry: 1000,
  coverage: [], showCoverage: true, showRooms: true, access: "", suggestions: [], setup: null };

function el(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  parent.appendChild(e);
  return e;
}

// The token, for a daemon listening beyond loopback: from a link's
// ?token= once, then kept in this browser.
const TOKEN_KEY = "fenestra-token";
const given = new URLSearchParams(location.search).get("token");
if (given) {
  localStorage.setItem(TOKEN_KEY, given);
  history.replaceState(null, "", location.pathname);
}
const token = () => localStorage.getItem(TOKEN_KEY) || "";
const auth = () => (token() ? { Authorization: "Bearer " + token() } : {});

function offline() {
  $("link").textContent = "offline"; $("link").className = "down";
  $("banner").classList.add("show");
  setTimeout(connect, state.retry);
  state.retry = Math.min(state.retry * 2, 5000);
}

function askToken(refused) {
  $("link").textContent = "token needed"; $("link").className = "down";
  $("login-why").textContent = refused ? "That token was refused." : "This daemon needs a token.";
  $("login").classList.add("show");
  $("token").focus();
}
$("login").onsubmit = (e) => {
  e.preventDefault();
  localStorage.setItem(TOKEN_KEY, $("token").value.trim());
  $("login").classList.remove("show");
  connect();
};

async function connect() {
  // Asked first over plain HTTP: a refused WebSocket does not say why.
  let r;
  try { r = await fetch("/api/access", { headers: auth(), cache: "no-store" }); } catch (e) { offline(); return; }
  if (r.status === 401) { askToken(Boolean(token())); return; }
  if (!r.ok) { offline(); return; }
  state.access = (await r.json()).access;
  $("controls").hidden = state.access !== "control";
  const q = token() ? "?token=" + encodeURIComponent(token()) : "";
  const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws" + q);
  ws.onopen = () => {
    state.retry = 1000;
    $("link").textContent = "live"; $("link").className = "up";
    $("banner").classList.remove("show");
    ws.send('?WATCH={"plan":true,"status":true,"coverage":true,"suggest":true};');
  };
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.class === "PLAN" && m.plan) {
      state.plan = m.plan; state.version = m.version; state.planAt = Date.now();
      $("version").textContent = m.version + (m.complete ? " (complete)" : "");
      draw();
    } else if (m.class === "COVERAGE") {
      state.coverage = m.stories;
      drawCoverage();
    } else if (m.class === "SUGGEST") {
      state.suggestions = m.suggestions.slice(0, 3);
      draw();
    } else if (m.class === "STATUS") {
      showStatus(m);
    }
  };
  ws.onclose = offline;
  state.ws = ws;
}

// New suggestions on request: the answer is the latest, new ones follow.
$("ask-suggest").onclick = () => { if (state.ws) state.ws.send("?SUGGEST;"); };

// Stop and start the scanner (the control token's buttons).
for (const action of ["stop", "start"]) {
  $("scan-" + action).onclick = async () => {
    const r = await fetch("/api/scanner/" + action, { method: "POST", headers: auth() });
    $("scan-said").textContent = r.ok ? "" : (await r.text()).trim();
  };
}

function showStatus(s) {
  $("scanner").textContent = s.scanner;
  $("setup").textContent = s.setup;
  state.setup = s.setup;
  $("progress").value = s.setup_progress;
  $("received").textContent = s.points_received.toLocaleString("en");
  $("stored").textContent = s.points_stored.toLocaleString("en");
  $("rate").textContent = Math.round(s.points_per_second).toLocaleString("en");
  $("resent").textContent = s.frames_resent;
  $("scan-stop").disabled = ["stopped", "finished", "failed"].includes(s.scanner);
  $("scan-start").disabled = s.scanner !== "stopped";
  $("lost").textContent = s.frames_lost;
}

setInterval(() => {
  if (state.planAt) $("age").textContent = ((Date.now() - state.planAt) / 1000).toFixed(0) + " s";
}, 1000);

function stories(plan) {
  const box = $("stories");
  const have = plan.stories.map((s) => s.index);
  if (!have.includes(state.story) && have.length) state.story = have[0];
  if (box.dataset.have !== have.join(",")) {
    box.dataset.have = have.join(",");
    box.textContent = "";
    for (const k of have) {
      const b = document.createElement("button");
      b.textContent = k; b.dataset.story = k;
      b.onclick = () => { state.story = k; draw(); };
      box.appendChild(b);
    }
  }
  for (const b of box.children) b.setAttribute("aria-pressed", String(Number(b.dataset.story) === state.story));
}

// Points per plan cell as one image under the plan: the darker the more
// points; cells nothing reached stay white, so unseen rooms stand out.
function drawCoverage() {
  const layer = $("coverage");
  layer.textContent = "";
  const g = state.coverage.find((c) => c.story === state.story);
  layer.dataset.cells = 0;
  if (!state.showCoverage || !g || !g.columns) return;
  const canvas = document.createElement("canvas");
  canvas.width = g.columns; canvas.height = g.rows;
  const ctx = canvas.getContext("2d");
  const img = ctx.createImageData(g.columns, g.rows);
  const top = Math.log1p(g.max);
  let seen = 0;
  g.counts.forEach((n, k) => {
    if (!n) return;
    seen++;
    const a = 0.4 + 0.6 * Math.log1p(n) / top;
    img.data.set([0, 120, 110, Math.round(255 * a)], 4 * k);
  });
  ctx.putImageData(img, 0, 0);
  // Row 0 is the lowest y: the world's y-up transform puts it at the bottom.
  el("image", { href: canvas.toDataURL(), x: g.origin[0], y: g.origin[1], width: g.columns * g.cell,
    height: g.rows * g.cell, preserveAspectRatio: "none", style: "image-rendering: pixelated",
    opacity: 0.85 }, layer);
  layer.dataset.cells = seen;
}
$("show-coverage").onclick = () => {
  state.showCoverage = !state.showCoverage;
  $("show-coverage").setAttribute("aria-pressed", String(state.showCoverage));
  drawCoverage();
};

function draw() {
  const plan = state.plan;
  if (!plan) return;
  stories(plan);
  const [x0, y0, x1, y1] = plan.extent;
  // The whole plan and every scanner in view, until the user pans or zooms.
  if (!state.moved) {
    let [a, b, c, d] = [x0, y0, x1, y1];
    for (const s of [...plan.setups, ...state.suggestions]) {
      a = Math.min(a, s.position[0]); b = Math.min(b, s.position[1]);
      c = Math.max(c, s.position[0]); d = Math.max(d, s.position[1]);
    }
    state.view = { cx: (a + c) / 2, cy: (b + d) / 2, span: Math.max(c - a, d - b, 10) * 1.1 };
  }
  const layers = ["fov", "rooms", "ceilings", "inferred", "walls", "unseen", "openings", "setups", "suggested"];
  for (const id of layers) $(id).textContent = "";
  const story = plan.stories.find((s) => s.index === state.story);
  const walls = plan.walls.filter((w) => w.stories.includes(state.story));
  // Fields of view: from each scanner to the plan's extent.
  for (const s of plan.setups) {
    const [sx, sy] = s.position;
    const corners = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
      .map(([x, y]) => [Math.atan2(y - sy, x - sx), x, y]).sort((a, b) => a[0] - b[0]);
    const pts = [[sx, sy], ...corners.map((c) => [c[1], c[2]])].map((p) => p.join(",")).join(" ");
    el("polygon", { points: pts, fill: "#ffd000", "fill-opacity": 0.12, stroke: "none" }, $("fov"));
    el("circle", { cx: sx, cy: sy, r: 0.5, fill: "#d06000", "data-setup": s.id }, $("setups"));
  }
  for (const c of plan.ceilings.filter((c) => c.story === state.story)) {
    const [a, b, cc, d] = c.bbox;
    el("rect", { x: a, y: b, width: cc - a, height: d - b, fill: "none", stroke: "#666",
      "stroke-width": 0.08, "stroke-dasharray": "0.4 0.3" }, $("ceilings"));
  }
  // Walls: darker where more points per metre support them.
  for (const w of walls) {
    const len = Math.hypot(w.end[0] - w.start[0], w.end[1] - w.start[1]) || 1;
    const support = Math.min(1, w.inliers / (len * 400));
    el("line", { x1: w.start[0], y1: w.start[1], x2: w.end[0], y2: w.end[1], stroke: "#000",
      "stroke-opacity": 0.35 + 0.65 * support, "stroke-width": 0.18, "stroke-linecap": "square",
      "data-wall-id": w.id }, $("walls"));
    // Where the rooms take the wall on to the walls it meets: inferred.
    for (const r of (w.reach || []).filter((r) => r.story === state.story)) {
      for (const [a, b] of [[r.start, w.start], [w.end, r.end]]) {
        if (Math.hypot(b[0] - a[0], b[1] - a[1]) <= 0.05) continue;
        el("line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], stroke: "#777", "stroke-width": 0.06,
          "stroke-dasharray": "0.3 0.3", "data-wall-id": w.id }, $("inferred"));
      }
    }
    // Stretches no beam reached: assumed, so drawn dashed.
    for (const [u0, u1] of w.unseen || []) {
      const at = (u) => [w.start[0] + (w.end[0] - w.start[0]) * u / len,
        w.start[1] + (w.end[1] - w.start[1]) * u / len];
      const [a, b] = [at(u0), at(u1)];
      el("line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], stroke: "#fff",
        "stroke-width": 0.1, "stroke-dasharray": "0.25 0.25" }, $("unseen"));
    }
    for (const o of w.openings) {
      el("line", { x1: o.start[0], y1: o.start[1], x2: o.end[0], y2: o.end[1],
        stroke: o.kind === "door" ? "#b00000" : "#0050d0", "stroke-width": 0.3 }, $("openings"));
    }
  }
  drawRooms(plan);
  drawSuggestions(plan);
  $("plan").dataset.story = story ? story.index : "";
  $("plan").dataset.walls = walls.length;
  drawCoverage();
  place();
}

// The story's rooms, filled lightly over the coverage; a side the scan
// did not bound (inferred: along no wall) is dashed. Their areas are
// labelled on the screen (labelRooms), upright at any zoom.
function shownRooms(plan) {
  return state.showRooms ? (plan.rooms || []).filter((r) => r.story === state.story) : [];
}
function drawRooms(plan) {
  for (const r of shownRooms(plan)) {
    el("polygon", { points: r.polygon.map((p) => p.join(",")).join(" "), fill: "#1f8a4c",
      "fill-opacity": 0.16, stroke: "none", "data-room-id": r.id, "data-area": r.area }, $("rooms"));
    r.edges.forEach((e, k) => {
      if (e.wall !== null) return;
      const [a, b] = [r.polygon[k], r.polygon[(k + 1) % r.polygon.length]];
      el("line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], stroke: "#1f8a4c", "stroke-width": 0.08,
        "stroke-dasharray": "0.3 0.2", "data-inferred": r.id }, $("rooms"));
    });
  }
}
$("show-rooms").onclick = () => {
  state.showRooms = !state.showRooms;
  $("show-rooms").setAttribute("aria-pressed", String(state.showRooms));
  draw();
};

// A point inside a polygon, also an L-shaped one: the middle of the widest
// stretch of the horizontal line through its vertices' mean height.
function insidePoint(poly) {
  const y = poly.reduce((s, p) => s + p[1], 0) / poly.length;
  const xs = [];
  poly.forEach((a, k) => {
    const b = poly[(k + 1) % poly.length];
    if ((a[1] <= y) !== (b[1] <= y)) xs.push(a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
  });
  xs.sort((p, q) => p - q);
  let best = [poly[0][0], poly[0][0]];
  for (let k = 0; k + 1 < xs.length; k += 2) {
    if (xs[k + 1] - xs[k] > best[1] - best[0]) best = [xs[k], xs[k + 1]];
  }
  return [(best[0] + best[1]) / 2, y];
}
function labelRooms(scale) {
  const g = $("room-labels"); g.textContent = "";
  if (!state.plan) return;
  const v = state.view, box = $("view").getBoundingClientRect();
  for (const r of shownRooms(state.plan)) {
    const [x, y] = insidePoint(r.polygon);
    const text = r.area.toFixed(1) + " m\u00b2";
    // As large as fits in the room, up to the page's 20 px.
    const span = (k) => { const v = r.polygon.map((p) => p[k]); return (Math.max(...v) - Math.min(...v)) * scale; };
    const size = Math.max(10, Math.min(20, span(0) / (0.62 * text.length), 0.7 * span(1)));
    const t = el("text", { x: box.width / 2 + (x - v.cx) * scale, y: box.height / 2 - (y - v.cy) * scale + size / 3,
      "font-size": size.toFixed(1), "text-anchor": "middle", fill: "#0d4d28", stroke: "#fff",
      "stroke-width": size / 5, "paint-order": "stroke", "data-room-id": r.id }, g);
    t.textContent = text;
  }
}

// The current setup: the one the scanner reports, else the last one.
function currentSetup(plan) {
  return plan.setups.find((s) => s.id === state.setup) || plan.setups[plan.setups.length - 1];
}

// The top three suggested setups: a dashed line from the current setup to
// each, and a list of what each is expected to add (the marks: below).
// Predictions, so drawn open and dashed, never like a measured scanner.
function drawSuggestions(plan) {
  const from = currentSetup(plan);
  const list = $("suggestions");
  list.textContent = "";
  list.hidden = state.suggestions.length === 0;
  state.suggestions.forEach((g, k) => {
    const [x, y] = g.position;
    if (from) {
      el("line", { x1: from.position[0], y1: from.position[1], x2: x, y2: y, stroke: "#6a00b0",
        "stroke-width": 0.12, "stroke-dasharray": "0.6 0.4", "data-to": k + 1 }, $("suggested"));
    }
    const item = document.createElement("li");
    const e = g.expected; // the reason says the ceiling
    item.textContent = `+${e.walls} walls, ${Math.round(e.wall_m2)} m\u00b2 of wall: ${g.reason}`;
    list.appendChild(item);
  });
}

// The marks stay upright and the same size at any zoom: drawn on the
// screen, a numbered ring with the walls it is expected to add.
function markSuggestions(scale) {
  const g = $("suggested-marks"); g.textContent = "";
  const v = state.view, box = $("view").getBoundingClientRect();
  state.suggestions.forEach((s, k) => {
    const [x, y] = s.position;
    const px = box.width / 2 + (x - v.cx) * scale, py = box.height / 2 - (y - v.cy) * scale;
    el("circle", { cx: px, cy: py, r: 15, fill: "#fff", stroke: "#6a00b0", "stroke-width": 4,
      "data-rank": k + 1, "data-x": x, "data-y": y }, g);
    const n = el("text", { x: px, y: py + 7, "font-size": 20, "font-weight": "bold",
      "text-anchor": "middle", fill: "#6a00b0" }, g);
    n.textContent = k + 1;
    const t = el("text", { x: px + 20, y: py - 14, "font-size": 18, fill: "#6a00b0",
      stroke: "#fff", "stroke-width": 4, "paint-order": "stroke" }, g);
    t.textContent = `+${s.expected.walls} walls`;
  });
}

// World metres to the screen: y up, pan and zoom through one transform.
function place() {
  const v = state.view;
  if (!v) return;
  const box = $("view").getBoundingClientRect();
  const scale = Math.min(box.width, box.height) / v.span;
  if (!(scale > 0)) return;
  $("world").setAttribute("transform",
    `translate(${box.width / 2} ${box.height / 2}) scale(${scale} ${-scale}) translate(${-v.cx} ${-v.cy})`);
  labelRooms(scale);
  markSuggestions(scale);
  // Scale bar: the longest round length within a fifth of the width.
  const target = box.width / 5 / scale;
  const nice = [500, 200, 100, 50, 20, 10, 5, 2, 1].find((n) => n <= target) || 0.5;
  const g = $("scale"); g.textContent = "";
  const px = nice * scale, y = box.height - 24;
  el("rect", { x: 20, y: y - 8, width: px, height: 10, fill: "#000" }, g);
  const t = el("text", { x: 20, y: y - 16, "font-size": 20, fill: "#000" }, g);
  t.textContent = nice + " m";
}

function zoom(f) { if (state.view) { state.moved = true; state.view.span *= f; place(); } }
function pan(dx, dy) {
  if (!state.view) return;
  state.moved = true;
  state.view.cx += dx * state.view.span; state.view.cy += dy * state.view.span;
  place();
}
function refit() { state.moved = false; draw(); }
$("zoom-in").onclick = () => zoom(1 / 1.4);
$("zoom-out").onclick = () => zoom(1.4);
$("fit").onclick = refit;
$("view").addEventListener("wheel", (e) => { e.preventDefault(); zoom(e.deltaY > 0 ? 1.15 : 1 / 1.15); }, { passive: false });
let drag = null;
$("view").addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; });
window.addEventListener("pointerup", () => { drag = null; });
window.addEventListener("pointermove", (e) => {
  if (!drag || !state.view) return;
  const box = $("view").getBoundingClientRect();
  const k = 1 / Math.min(box.width, box.height);
  pan(-(e.clientX - drag[0]) * k, (e.clientY - drag[1]) * k);
  drag = [e.clientX, e.clientY];
});
window.addEventListener("keydown", (e) => {
  if (e.target instanceof HTMLInputElement) return;
  const keys = { "+": () => zoom(1 / 1.4), "=": () => zoom(1 / 1.4), "-": () => zoom(1.4),
    "0": refit, "ArrowLeft": () => pan(-0.1, 0), "ArrowRight": () => pan(0.1, 0),
    "ArrowUp": () => pan(0, 0.1), "ArrowDown": () => pan(0, -0.1) };
  if (keys[e.key]) { keys[e.key](); e.preventDefault(); }
});
window.addEventListener("resize", place);
connect();
