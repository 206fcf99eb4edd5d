// The trot dashboard: one page, three views (#/ the overview, #/run/ID, #/study/ID), fed by the
// coordinator's JSON API and its server-sent event streams, read with fetch() so that the
// client token travels as a bearer header (EventSource cannot send one). No framework, no
// build step, no network beyond the coordinator: charts are SVG, the replay a canvas.
"use strict";

const TOKEN_KEY = "trot-client-token";
const SVG = "http://www.w3.org/2000/svg";
const COLORS = ["#2f6fdb", "#d9480f", "#2a8a4a", "#8e44ad", "#b7791f", "#16a2b8", "#c2255c", "#5c677d"];

let session = null;   // {read_only, fingerprint} once the token (if any) is accepted
let overview = null;  // the latest overview event
let viewAbort = null; // aborts the current view's stream
let replayTimer = null;

// ---- access -------------------------------------------------------------------------------

function headers() {
  const token = sessionStorage.getItem(TOKEN_KEY);
  return token ? { Authorization: "Bearer " + token } : {};
}

class Unauthorized extends Error {}

async function api(path, options = {}) {
  const response = await fetch(path, { ...options, headers: { ...headers(), ...(options.headers || {}) } });
  if (response.status === 401) throw new Unauthorized(await response.text());
  const body = await response.json().catch(() => ({}));
  if (!response.ok) throw new Error(body.error || response.status + " " + response.statusText);
  return body;
}

function askForToken(message) {
  const form = document.getElementById("token-form");
  form.hidden = false;
  document.getElementById("view").replaceChildren();
  document.getElementById("token-error").textContent = message || "";
  setConnection("needs the client token");
}

document.getElementById("token-form").addEventListener("submit", (event) => {
  event.preventDefault();
  sessionStorage.setItem(TOKEN_KEY, document.getElementById("token-input").value.trim());
  start();
});

// Reads the server-sent events at `path`, calling onEvent(name, data) for each, until the
// stream ends (resolves) or fails (rejects); `signal` aborts it.
async function stream(path, onEvent, signal) {
  const response = await fetch(path, { headers: headers(), signal });
  if (response.status === 401) throw new Unauthorized(await response.text());
  if (!response.ok) {
    const body = await response.json().catch(() => ({}));
    throw new Error(body.error || response.status + " " + response.statusText);
  }
  const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
  let buffer = "";
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buffer += value;
    let end;
    while ((end = buffer.indexOf("\n\n")) >= 0) {
      const block = buffer.slice(0, end);
      buffer = buffer.slice(end + 2);
      let name = "message";
      const data = [];
      for (const line of block.split("\n")) {
        if (line.startsWith("event:")) name = line.slice(6).trim();
        else if (line.startsWith("data:")) data.push(line.slice(5).replace(/^ /, ""));
      }
      if (data.length) onEvent(name, data.join("\n"));
    }
  }
}

function setConnection(text) {
  document.getElementById("connection").textContent = text;
}

// ---- helpers ------------------------------------------------------------------------------

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (key === "class") node.className = value;
    else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else node.setAttribute(key, value);
  }
  for (const child of children.flat()) {
    if (child !== null && child !== undefined) node.append(child instanceof Node ? child : String(child));
  }
  return node;
}

function svg(tag, attrs = {}) {
  const node = document.createElementNS(SVG, tag);
  for (const [key, value] of Object.entries(attrs)) node.setAttribute(key, value);
  return node;
}

const metres = (x) => (x === null || x === undefined || !isFinite(x) ? "—" : x.toFixed(3) + " m");
const stateBadge = (state) => el("span", { class: "state " + state }, state);
const unfinished = (state) => state === "queued" || state === "running";

function progressBar(done, total) {
  const share = total > 0 ? Math.min(1, done / total) : 0;
  return el("span", { class: "bar", title: `${done} of ${total}` },
    el("span", { style: `width:${(share * 100).toFixed(1)}%` }));
}

function table(columns, rows, empty) {
  if (!rows.length) return el("p", { class: "empty" }, empty);
  return el("table", {},
    el("thead", {}, el("tr", {}, columns.map((c) => el("th", { class: c.num ? "num" : "" }, c.title)))),
    el("tbody", {}, rows.map((row) => el("tr", row.attrs || {},
      columns.map((c) => el("td", { class: c.num ? "num" : "" }, c.cell(row.item)))))));
}

// A line chart of `series` ([{label, color, points: [[x, y]]}]) into the <svg> `node`.
function lineChart(node, series, xLabel, yLabel, dots) {
  // As wide as the chart is drawn, so that text keeps its size and the lines fill the card.
  const width = Math.max(320, Math.round(node.getBoundingClientRect().width) || 640);
  const height = 260, left = 56, right = 12, top = 12, bottom = 36;
  node.setAttribute("viewBox", `0 0 ${width} ${height}`);
  node.replaceChildren();
  const all = series.flatMap((s) => s.points).filter((p) => isFinite(p[1]));
  node.dataset.points = String(all.length);
  if (!all.length) {
    const t = svg("text", { x: width / 2, y: height / 2, "text-anchor": "middle" });
    t.textContent = "no points yet";
    node.append(t);
    return null;
  }
  let [x0, x1] = [Math.min(...all.map((p) => p[0])), Math.max(...all.map((p) => p[0]))];
  let [y0, y1] = [Math.min(...all.map((p) => p[1])), Math.max(...all.map((p) => p[1]))];
  if (x1 === x0) x1 = x0 + 1;
  if (y1 === y0) { y0 -= 0.05; y1 += 0.05; }
  const pad = (y1 - y0) * 0.08;
  y0 -= pad; y1 += pad;
  const sx = (x) => left + ((x - x0) / (x1 - x0)) * (width - left - right);
  const sy = (y) => top + (1 - (y - y0) / (y1 - y0)) * (height - top - bottom);
  for (let i = 0; i <= 4; i++) {
    const yv = y0 + ((y1 - y0) * i) / 4, xv = x0 + ((x1 - x0) * i) / 4;
    node.append(svg("line", { class: "grid-line", x1: left, x2: width - right, y1: sy(yv), y2: sy(yv) }));
    const yt = svg("text", { x: left - 6, y: sy(yv) + 4, "text-anchor": "end" });
    yt.textContent = yv.toFixed(Math.abs(y1 - y0) < 1 ? 2 : 1);
    const xt = svg("text", { x: sx(xv), y: height - bottom + 16, "text-anchor": "middle" });
    xt.textContent = Number.isInteger(xv) ? String(xv) : xv.toFixed(1);
    node.append(yt, xt);
  }
  node.append(svg("line", { class: "axis", x1: left, x2: left, y1: top, y2: height - bottom }));
  node.append(svg("line", { class: "axis", x1: left, x2: width - right, y1: height - bottom, y2: height - bottom }));
  const xl = svg("text", { x: (left + width - right) / 2, y: height - 4, "text-anchor": "middle" });
  xl.textContent = xLabel;
  const yl = svg("text", { x: 12, y: top + (height - top - bottom) / 2, "text-anchor": "middle",
    transform: `rotate(-90 12 ${top + (height - top - bottom) / 2})` });
  yl.textContent = yLabel;
  node.append(xl, yl);
  for (const s of series) {
    const points = s.points.filter((p) => isFinite(p[1]));
    if (!points.length) continue;
    node.append(svg("polyline", { fill: "none", stroke: s.color, "stroke-width": 2,
      "stroke-dasharray": s.dashed ? "5 4" : "", points: points.map((p) => `${sx(p[0])},${sy(p[1])}`).join(" ") }));
    if (dots) for (const p of points) node.append(svg("circle", { class: "point", cx: sx(p[0]), cy: sy(p[1]), r: 2.5, fill: s.color }));
  }
  return { sx, sy, top, bottom: height - bottom };
}

// ---- the overview -------------------------------------------------------------------------

function renderOverview() {
  const view = document.getElementById("view");
  if (!overview) { view.replaceChildren(el("p", { class: "muted" }, "loading…")); return; }
  const o = overview;
  const noRuns = !o.runs.length && !o.studies.length;
  view.replaceChildren(...[
    el("h1", {}, "Overview"),
    noRuns ? el("section", { class: "card", id: "no-runs" },
      el("p", {}, "No runs yet."),
      el("p", { class: "muted" }, "Create one with ", el("code", {}, "trot run create"), " or a study with ",
        el("code", {}, "trot study split"), "; it shows here as it starts.")) : null,
    o.studies.length ? el("section", { class: "card" }, el("h2", {}, "Studies"),
      table([
        { title: "study", cell: (s) => el("a", { href: "#/study/" + s.id }, s.name) },
        { title: "kind", cell: (s) => s.kind },
        { title: "state", cell: (s) => stateBadge(s.state) },
        { title: "progress", cell: (s) => progressBar(s.evaluations_done, s.evaluations_total) },
        { title: "evaluations", num: true, cell: (s) => `${s.evaluations_done} / ${s.evaluations_total}` },
        { title: "runs", num: true, cell: (s) => s.runs.length },
        { title: "", cell: (s) => (s.waiting ? el("span", { class: "tag silent" }, "waiting for workers") : "") },
      ], o.studies.map((s) => ({ item: s, attrs: { "data-study": s.id } })), "")) : null,
    el("section", { class: "card" }, el("h2", {}, "Runs"),
      table([
        { title: "run", cell: (r) => el("a", { href: "#/run/" + r.id, class: "mono" }, r.id) },
        { title: "robot", cell: (r) => r.robot },
        { title: "state", cell: (r) => stateBadge(r.state) },
        { title: "progress", cell: (r) => progressBar(r.evaluations_done, r.evaluations_total) },
        { title: "round", num: true, cell: (r) => `${r.round} / ${r.total_rounds}` },
        { title: "evaluations", num: true, cell: (r) => `${r.evaluations_done} / ${r.evaluations_total}` },
        { title: "best", num: true, cell: (r) => metres(r.best_fitness) },
        { title: "", cell: (r) => (r.error ? el("span", { class: "error" }, r.error.slice(0, 80))
          : r.waiting_reason ? el("span", { class: "tag silent" }, r.waiting_reason) : "") },
      ], o.runs.map((r) => ({ item: r, attrs: { "data-run": r.id, "data-state": r.state,
        "data-evaluations": r.evaluations_done } })), "No runs."),
      o.runs_not_shown ? el("p", { class: "muted" }, `${o.runs_not_shown} older runs not shown.`) : null),
    el("section", { class: "card" }, el("h2", {}, "Workers"), workersTable(o.workers)),
  ].filter((child) => child));
}

function workersTable(workers) {
  return table([
    { title: "worker", cell: (w) => [w.name,
      w.silent ? el("span", { class: "tag silent" }, "silent") : null,
      w.fenced ? el("span", { class: "tag fenced", title: w.fence_reason }, "fenced") : null,
      w.fingerprint_mismatch ? el("span", { class: "tag other", title: w.fingerprint }, "other build") : null] },
    { title: "slots busy", num: true, cell: (w) => `${w.busy} / ${w.slots}` },
    { title: "evaluations", num: true, cell: (w) => w.evaluations },
    { title: "last heard", num: true, cell: (w) => w.last_heard_s.toFixed(1) + " s ago" },
    { title: "version", cell: (w) => w.version },
    { title: "offers", cell: (w) => w.capabilities.join(", ") },
    { title: "fence", cell: (w) => (w.fenced ? el("span", { class: "error" }, w.fence_reason) : "") },
  ], workers.map((w) => ({ item: w, attrs: { "data-worker": w.name, "data-silent": w.silent, "data-fenced": w.fenced } })),
  "No worker is connected: start one with `trot worker --coordinator URL`.");
}

// The overview stream runs as long as the page is open: it feeds the overview view and the
// header's connection state, and reconnects after an error.
async function followOverview() {
  for (;;) {
    try {
      setConnection("live");
      await stream("/api/events", (name, data) => {
        if (name !== "overview") return;
        overview = JSON.parse(data);
        if (route().page === "overview") renderOverview();
      });
      setConnection("reconnecting…");
    } catch (error) {
      if (error instanceof Unauthorized) { askForToken(error.message); return; }
      setConnection("disconnected: " + error.message + "; retrying");
    }
    await new Promise((resolve) => setTimeout(resolve, 2000));
  }
}

// ---- a run --------------------------------------------------------------------------------

function renderRun(id, signal) {
  const view = document.getElementById("view");
  const facts = el("div", { class: "facts", id: "run-facts" });
  const chart = svg("svg", { class: "chart", id: "best-chart" });
  const rounds = el("div", { class: "scroll", id: "rounds" });
  const actions = el("div", { id: "run-actions" });
  const error = el("p", { class: "error", id: "run-error" });
  const replay = el("div", { id: "replay" }, el("p", { class: "muted" }, "loading the replay…"));
  const joints = svg("svg", { class: "chart", id: "joint-chart" });
  view.replaceChildren(
    el("h1", {}, "Run ", el("span", { class: "mono" }, id), " ", el("span", { id: "run-state" })),
    el("section", { class: "card" }, facts, error, actions),
    el("div", { class: "grid" },
      el("section", { class: "card" }, el("h2", {}, "Best so far"), chart),
      el("section", { class: "card" }, el("h2", {}, "Best gait, replayed"), replay)),
    el("section", { class: "card" }, el("h2", {}, "Joint angles of the best gait"),
      el("div", { class: "legend", id: "joint-legend" }), joints),
    el("section", { class: "card" }, el("h2", {}, "Rounds"), rounds),
  );
  let run = null;
  const all = [];
  let replayedBest; // undefined: no replay asked for yet (a best of null is "none yet")
  const draw = () => {
    document.getElementById("run-state").replaceChildren(stateBadge(run.state));
    facts.replaceChildren(
      fact(metres(run.best_fitness), "best so far", "run-best"),
      fact(`${run.round} / ${run.total_rounds}`, "rounds", "run-round"),
      fact(`${run.evaluations_done} / ${run.evaluations_total}`, "evaluations", "run-evaluations"),
      fact(run.candidates, "candidates per round"),
      fact(run.robot, "robot"), fact(run.seed, "seed"), fact(run.duration_s + " s", "episode"),
      fact(run.workers.join(", ") || "—", "workers"));
    facts.dataset.evaluations = run.evaluations_done;
    error.textContent = run.error ? "Error: " + run.error : run.waiting_reason ? "Waiting: " + run.waiting_reason : "";
    // Built once while the run is unfinished (not at every update, under the user's pointer).
    if (!unfinished(run.state)) {
      actions.replaceChildren();
    } else if (!actions.dataset.built) {
      actions.dataset.built = "yes";
      actions.replaceChildren(session.read_only
        ? el("p", { class: "muted" }, "Read-only: this coordinator has no client token, so runs are cancelled with `trot run cancel`.")
        : el("button", { class: "danger", id: "cancel-run", onclick: () => cancelRun(id, actions) }, "Cancel run"));
    }
    lineChart(chart, [{ label: "best", color: COLORS[0], points: all.map((r) => [r.evaluations, r.best_fitness]) },
      { label: "round best", color: "#9aa1ad", dashed: true, points: all.map((r) => [r.evaluations, r.round_best]) }],
      "evaluations", "distance (m)", true);
    chart.dataset.points = String(all.length);
    rounds.replaceChildren(table([
      { title: "round", num: true, cell: (r) => r.round },
      { title: "evaluations", num: true, cell: (r) => r.evaluations },
      { title: "best so far", num: true, cell: (r) => metres(r.best_fitness) },
      { title: "round best", num: true, cell: (r) => metres(r.round_best) },
      { title: "improved", cell: (r) => (r.improved ? "yes" : "") },
      { title: "wall", num: true, cell: (r) => r.wall_s.toFixed(2) + " s" },
      { title: "waiting", num: true, cell: (r) => r.waiting_s.toFixed(2) + " s" },
    ], all.slice().reverse().map((r) => ({ item: r, attrs: { "data-round": r.round } })), "No round committed yet."));
    if (replayedBest !== run.best_fitness) {
      replayedBest = run.best_fitness;
      loadReplay(id, replay, joints, signal);
    }
  };
  stream("/api/runs/" + encodeURIComponent(id) + "/events", (name, data) => {
    if (name === "error") { error.textContent = data; return; }
    const update = JSON.parse(data);
    run = update.run;
    all.push(...update.rounds);
    draw();
  }, signal).catch((e) => {
    if (e instanceof Unauthorized) askForToken(e.message);
    else if (e.name !== "AbortError") view.replaceChildren(el("p", { class: "error", id: "view-error" }, e.message));
  });
}

function fact(value, label, id) {
  return el("div", id ? { id } : {}, el("b", {}, value), el("span", {}, label));
}

async function cancelRun(id, actions) {
  actions.replaceChildren(el("p", { class: "muted" }, "cancelling…"));
  try {
    await api("/api/runs/" + encodeURIComponent(id) + "/cancel", { method: "POST" });
  } catch (e) {
    actions.replaceChildren(el("p", { class: "error" }, "Cancel refused: " + e.message));
  }
}

// Fetches and plays the replay of the run's best gait (asked again when the best changes; the
// coordinator records it once per best gait and caches it).
async function loadReplay(id, container, joints, signal) {
  let replay;
  try {
    replay = await api("/api/runs/" + encodeURIComponent(id) + "/replay", { signal });
  } catch (e) {
    if (e.name === "AbortError") return;
    container.replaceChildren(el("p", { class: "error" }, "No replay: " + e.message));
    return;
  }
  if (!replay.available) {
    container.replaceChildren(el("p", { class: "muted", id: "no-replay" }, replay.reason));
    joints.replaceChildren();
    return;
  }
  const trace = replay.trace;
  const canvas = el("canvas", { id: "replay-canvas", width: 640, height: 260 });
  const caption = el("p", { class: "muted", id: "replay-frame" });
  const same = trace.fitness === replay.best_fitness;
  container.replaceChildren(canvas, caption, el("p", { class: "muted" },
    `Recorded by the coordinator from the best gait of ${metres(replay.best_fitness)}: it walked ${metres(trace.fitness)}`,
    same ? ", bit for bit as scored." : ", not the distance scored: this replay differs from the scored episode."));
  const legend = document.getElementById("joint-legend");
  legend.replaceChildren(...trace.joints.map((j, i) => el("span", {}, el("i", { style: "background:" + COLORS[i % COLORS.length] }), j)),
    el("span", { class: "muted" }, "solid: measured; dashed: commanded"));
  const scale = lineChart(joints, trace.joints.flatMap((j, i) => [
    { label: j, color: COLORS[i % COLORS.length], points: trace.times.map((t, k) => [t, trace.actual_deg[i][k]]) },
    { label: j + " commanded", color: COLORS[i % COLORS.length], dashed: true, points: trace.times.map((t, k) => [t, trace.target_deg[i][k]]) },
  ]), "time (s)", "angle (°)", false);
  const cursor = svg("line", { class: "cursor" });
  joints.append(cursor);
  play(trace, canvas, caption, (time) => {
    if (!scale) return;
    const x = scale.sx(time);
    cursor.setAttribute("x1", x); cursor.setAttribute("x2", x);
    cursor.setAttribute("y1", scale.top); cursor.setAttribute("y2", scale.bottom);
  });
}

// Plays the trace's side views in real time, in a loop, the camera following the base.
function play(trace, canvas, caption, onTime) {
  if (replayTimer) cancelAnimationFrame(replayTimer);
  const context = canvas.getContext("2d");
  const frames = trace.frames;
  const top = Math.max(0.3, ...frames.flatMap((f) => f.outlines.flat().map((p) => p[1]))) * 1.15;
  const span = frames.length > 1 ? frames[frames.length - 1].time : 1;
  const started = performance.now();
  const tick = (now) => {
    if (!canvas.isConnected) return;
    const t = ((now - started) / 1000) % Math.max(span, 0.001);
    let index = 0;
    while (index + 1 < frames.length && frames[index + 1].time <= t) index++;
    drawFrame(context, canvas, frames[index], top);
    caption.textContent = `t = ${frames[index].time.toFixed(2)} s · frame ${index + 1} / ${frames.length} · forward ${metres(frames[index].base[0] - frames[0].base[0])}`;
    caption.dataset.frame = String(index);
    onTime(frames[index].time);
    replayTimer = requestAnimationFrame(tick);
  };
  replayTimer = requestAnimationFrame(tick);
}

function drawFrame(context, canvas, frame, top) {
  const { width, height } = canvas;
  const pixelsPerMetre = (height - 30) / top;
  const ground = height - 20;
  const centre = frame.base[0];
  const x = (m) => width / 2 + (m - centre) * pixelsPerMetre;
  const y = (m) => ground - m * pixelsPerMetre;
  context.clearRect(0, 0, width, height);
  context.fillStyle = "#eef1f5";
  context.fillRect(0, ground, width, height - ground);
  context.strokeStyle = "#9aa1ad";
  context.beginPath(); context.moveTo(0, ground); context.lineTo(width, ground); context.stroke();
  // Ground marks every 0.1 m, so that walking shows against them.
  context.fillStyle = "#6b7380";
  context.font = "10px sans-serif";
  const first = Math.floor((centre - width / 2 / pixelsPerMetre) * 10);
  const last = Math.ceil((centre + width / 2 / pixelsPerMetre) * 10);
  for (let k = first; k <= last; k++) {
    const px = x(k / 10);
    context.fillRect(px, ground, 1, k % 10 === 0 ? 8 : 4);
    if (k % 10 === 0) context.fillText((k / 10).toFixed(0) + " m", px + 2, ground + 16);
  }
  context.fillStyle = "rgba(47, 111, 219, 0.35)";
  context.strokeStyle = "#1f4fa0";
  for (const outline of frame.outlines) {
    if (outline.length < 2) continue;
    context.beginPath();
    outline.forEach((p, i) => (i ? context.lineTo(x(p[0]), y(p[1])) : context.moveTo(x(p[0]), y(p[1]))));
    context.closePath();
    context.fill(); context.stroke();
  }
  context.fillStyle = "#d9480f";
  context.beginPath(); context.arc(x(frame.base[0]), y(frame.base[1]), 3, 0, 2 * Math.PI); context.fill();
}

// ---- a study ------------------------------------------------------------------------------

function renderStudy(id, signal) {
  const view = document.getElementById("view");
  const facts = el("div", { class: "facts", id: "study-facts" });
  const chart = svg("svg", { class: "chart", id: "study-chart" });
  const legend = el("div", { class: "legend" });
  const runs = el("div", { id: "study-runs" });
  view.replaceChildren(el("h1", {}, "Study ", el("span", { id: "study-name" }), " ", el("span", { id: "study-state" })),
    el("section", { class: "card" }, facts),
    el("section", { class: "card" }, el("h2", {}, "Best so far, each run"), legend, chart),
    el("section", { class: "card" }, el("h2", {}, "Runs"), runs));
  const points = {};
  stream("/api/studies/" + encodeURIComponent(id) + "/events", (name, data) => {
    if (name !== "update") return;
    const { study, rounds } = JSON.parse(data);
    for (const [run, new_rounds] of Object.entries(rounds)) {
      (points[run] = points[run] || []).push(...new_rounds.map((r) => [r.evaluations, r.best_fitness]));
    }
    document.getElementById("study-name").textContent = study.name;
    document.getElementById("study-state").replaceChildren(stateBadge(study.state));
    facts.replaceChildren(fact(study.kind, "kind"), fact(study.configs.length, "configurations"),
      fact(study.seeds, "seeds"), fact(`${study.evaluations_done} / ${study.evaluations_total}`, "evaluations"),
      fact(progressBar(study.evaluations_done, study.evaluations_total), "progress"));
    legend.replaceChildren(...study.configs.map((c, i) => el("span", {}, el("i", { style: "background:" + COLORS[i % COLORS.length] }), c)));
    lineChart(chart, study.runs.map((r) => ({ label: r.run_id, color: COLORS[r.config % COLORS.length], points: points[r.run_id] || [] })),
      "evaluations", "distance (m)", false);
    runs.replaceChildren(table([
      { title: "run", cell: (r) => el("a", { href: "#/run/" + r.run_id, class: "mono" }, r.run_id) },
      { title: "configuration", cell: (r) => study.configs[r.config] },
      { title: "seed", num: true, cell: (r) => r.seed_index },
      { title: "state", cell: (r) => stateBadge(r.state) },
      { title: "evaluations", num: true, cell: (r) => r.evaluations_done },
      { title: "best", num: true, cell: (r) => metres(r.best_fitness) },
    ], study.runs.map((r) => ({ item: r, attrs: { "data-run": r.run_id } })), "No runs."));
  }, signal).catch((e) => {
    if (e instanceof Unauthorized) askForToken(e.message);
    else if (e.name !== "AbortError") view.replaceChildren(el("p", { class: "error", id: "view-error" }, e.message));
  });
}

// ---- routing ------------------------------------------------------------------------------

function route() {
  const [, page, id] = (location.hash || "#/").split("/");
  if (page === "run" && id) return { page: "run", id: decodeURIComponent(id) };
  if (page === "study" && id) return { page: "study", id: decodeURIComponent(id) };
  return { page: "overview" };
}

function show() {
  if (!session) return;
  if (viewAbort) viewAbort.abort();
  if (replayTimer) cancelAnimationFrame(replayTimer);
  viewAbort = new AbortController();
  const { page, id } = route();
  if (page === "run") renderRun(id, viewAbort.signal);
  else if (page === "study") renderStudy(id, viewAbort.signal);
  else renderOverview();
}

window.addEventListener("hashchange", show);

async function start() {
  try {
    session = await api("/api/session");
  } catch (e) {
    if (e instanceof Unauthorized) { askForToken(sessionStorage.getItem(TOKEN_KEY) ? "That token was refused." : ""); return; }
    setConnection("unreachable: " + e.message);
    return;
  }
  document.getElementById("token-form").hidden = true;
  document.body.dataset.readOnly = String(session.read_only);
  show();
  followOverview();
}

start();
