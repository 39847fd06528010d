// SPDX-License-Identifier: Apache-2.0
// The LISN run report (docs/report.md): tables, the episode list, and per episode a replay on
// a canvas with the slow loop's timeline and small plots. Plain JavaScript, no library, no
// network: the data are scripts beside the page (report/data/), each episode's loaded when it
// is opened. "#episode=<name>&t=<seconds>" in the URL opens that episode at that time ("&focus"
// shows the replay alone); with "&test" the page also writes what it drew into <pre id="lisn-test">
// (tests/report_test.sh).
"use strict";
window.LISN = (function () {
  const S = { index: null, episodes: {}, waiting: {}, base: null, t: 0, playing: false, errors: [], drawn: null };
  const TYPE_COLOURS = { doctor: "#c2255c", nurse: "#e64980", patient: "#2b8a3e", visitor: "#5c677d", cleaner: "#0c8599",
                         worker: "#e8590c" };
  const $ = (id) => document.getElementById(id);
  window.addEventListener("error", (e) => S.errors.push(String(e.message)));
  const consoleError = console.error.bind(console);
  console.error = function (...args) { S.errors.push(args.map(String).join(" ")); consoleError(...args); };

  function esc(s) {
    return String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
  }
  const pct = (x) => (x === null || x === undefined ? "–" : (100 * x).toFixed(1));
  const num = (x, d) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));

  function loadIndex(version, index) { S.version = version; S.index = index; }
  function loadEpisode(base, data) {
    S.episodes[base] = data;
    (S.waiting[base] || []).forEach((f) => f(data));
    delete S.waiting[base];
  }
  function episodeData(base, then) {
    if (S.episodes[base]) return then(S.episodes[base]);
    (S.waiting[base] = S.waiting[base] || []).push(then);
    if (S.waiting[base].length > 1) return;
    const script = document.createElement("script");
    script.src = "report/data/" + encodeURIComponent(base) + ".js";
    script.onerror = () => S.errors.push("cannot load " + script.src);
    document.head.appendChild(script);
  }

  // ---- tables ---------------------------------------------------------------------------
  const METRICS = [["path_smoothness", "smoothness", 2], ["subject_score", "subject score", 1], ["region_score", "region score", 1],
                   ["time_to_goal_s", "time to goal (s)", 1], ["path_length_m", "path (m)", 1],
                   ["min_person_distance_m", "min dist (m)", 2], ["intimate_pct", "intimate %", 1], ["personal_pct", "personal %", 1],
                   ["social_pct", "social %", 1], ["avg_abs_acceleration_mps2", "|acc| (m/s²)", 2], ["avg_abs_jerk_mps3", "|jerk| (m/s³)", 1]];
  function tables() {
    const rows = S.index.summary;
    let h = "<tr><th class=name>task</th><th class=name>method</th><th>n</th><th>success %</th><th>95 % CI</th><th>collision %</th><th>95 % CI</th>";
    METRICS.forEach((m) => { h += "<th>" + esc(m[1]) + "</th>"; });
    h += "</tr>";
    for (const r of rows) {
      h += "<tr data-task='" + esc(r.task) + "' data-method='" + esc(r.method) + "'><td class=name>" + esc(title(r.task)) + "</td><td class=name>" +
           esc(r.method) + "</td><td>" + r.n + "</td><td data-k=success>" + pct(r.success_rate) + "</td><td class=ci>" +
           pct(r.success_ci95[0]) + "–" + pct(r.success_ci95[1]) + "</td><td data-k=collision>" + pct(r.collision_rate) +
           "</td><td class=ci>" + pct(r.collision_ci95[0]) + "–" + pct(r.collision_ci95[1]) + "</td>";
      METRICS.forEach((m) => {
        const v = r[m[0]];
        h += "<td data-k='" + m[0] + "'>" + (v && v.n ? num(v.mean, m[2]) + (v.ci95 !== null ? " ± " + num(v.ci95, m[2]) : "") : "–") + "</td>";
      });
      h += "</tr>";
    }
    $("table2").innerHTML = h;
    const tasks = [...new Set(rows.map((r) => r.task))], methods = [...new Set(rows.map((r) => r.method))];
    let g = "<tr><th class=name>method</th>" + tasks.map((t) => "<th>" + esc(title(t)) + "</th>").join("") + "</tr>";
    for (const m of methods) {
      g += "<tr><td class=name>" + esc(m) + "</td>";
      for (const t of tasks) {
        const r = rows.find((x) => x.task === t && x.method === m);
        const shade = r ? Math.round(255 - 120 * r.success_rate) : 255;
        g += r ? "<td style='background: rgb(" + shade + ",255," + shade + ")'>" + pct(r.success_rate) + "</td>" : "<td>–</td>";
      }
      g += "</tr>";
    }
    $("grid").innerHTML = g;
    const lat = (S.index.config && S.index.config.latency_s) || {};
    const measured = {};
    for (const e of S.index.episodes) if (e.latency_s) (measured[e.method] = measured[e.method] || []).push(...e.latency_s);
    let t3 = "<tr><th class=name>method</th><th>latency applied (s)</th></tr>";
    for (const m of Object.keys(lat)) t3 += "<tr><td class=name>" + esc(m) + "</td><td>" + num(lat[m], 2) + "</td></tr>";
    $("table3").innerHTML = t3 + (Object.keys(lat).length ? "" : "<tr><td colspan=2>no slow loop in this run</td></tr>");
  }
  function title(task) { const s = S.index.scenes[task]; return s && s.title ? s.title : task; }

  // ---- the episode list -----------------------------------------------------------------
  function episodeList() {
    const eps = S.index.episodes;
    const fill = (id, values) => {
      $(id).innerHTML = "<option value=''>all</option>" + [...new Set(values)].filter((v) => v !== "").map((v) => "<option>" + esc(v) + "</option>").join("");
    };
    fill("f-task", eps.map((e) => e.task));
    fill("f-method", eps.map((e) => e.method));
    fill("f-failure", eps.map((e) => (e.success ? "" : e.failure || e.end_reason)));
    let h = "<table><tr><th class=name>episode</th><th>outcome</th><th class=name>why</th><th>end</th><th>collisions</th><th>path (m)</th><th>time (s)</th></tr>";
    eps.forEach((e, i) => {
      h += "<tr data-i=" + i + "><td class=name>" + esc(e.base) + "</td><td class=" + (e.success ? "ok>success" : "bad>failure") + "</td><td class=name>" +
           esc(e.success ? "" : e.failure || "") + "</td><td>" + esc(e.end_reason) + "</td><td>" + e.collisions + "</td><td>" +
           num(e.path_length_m, 1) + "</td><td>" + num(e.sim_time_s, 1) + "</td></tr>";
    });
    $("episode-list").innerHTML = h + "</table>";
    $("episode-list").addEventListener("click", (ev) => {
      const tr = ev.target.closest("tr[data-i]");
      if (tr) openEpisode(eps[Number(tr.dataset.i)].base, 0);
    });
    ["f-task", "f-method", "f-outcome", "f-failure"].forEach((id) => $(id).addEventListener("change", filter));
    filter();
  }
  function filter() {
    const task = $("f-task").value, method = $("f-method").value, outcome = $("f-outcome").value, failure = $("f-failure").value;
    let shown = 0;
    document.querySelectorAll("#episode-list tr[data-i]").forEach((tr) => {
      const e = S.index.episodes[Number(tr.dataset.i)];
      const ok = (!task || e.task === task) && (!method || e.method === method) && (!outcome || (outcome === "success") === e.success) &&
                 (!failure || (!e.success && (e.failure || e.end_reason) === failure));
      tr.style.display = ok ? "" : "none";
      shown += ok ? 1 : 0;
    });
    $("f-count").textContent = shown + " of " + S.index.episodes.length + " episodes";
  }

  // ---- the replay -----------------------------------------------------------------------
  function openEpisode(base, t, then) {
    const row = S.index.episodes.find((e) => e.base === base);
    if (!row) { S.errors.push("no episode " + base); return; }
    document.querySelectorAll("#episode-list tr.selected").forEach((tr) => tr.classList.remove("selected"));
    const tr = document.querySelector("#episode-list tr[data-i='" + S.index.episodes.indexOf(row) + "']");
    if (tr) tr.classList.add("selected");
    $("replay").hidden = false;
    $("replay-title").textContent = base;
    if (!row.replay) { $("replay-info").textContent = "No trajectory file in this folder (a merged run keeps them in its parts)."; return; }
    const scene = S.index.scenes[row.task];
    if (!scene || scene.error) { $("replay-info").textContent = "The task's scene could not be loaded: " + (scene ? scene.error : row.task); return; }
    episodeData(base, (data) => {
      S.base = base;
      S.row = row;
      S.data = data;
      S.scene = S.index.scenes[row.task];
      // The map canvas takes the scene's shape: at most 900 × 700 px.
      const b = S.scene.bounds, k = Math.min(900 / (b[2] - b[0]), 700 / (b[3] - b[1]));
      $("map").width = Math.round((b[2] - b[0]) * k) + 32;
      $("map").height = Math.round((b[3] - b[1]) * k) + 32;
      const n = data.t.length;
      $("slider").max = n ? data.t[n - 1] : 0;
      $("replay-info").innerHTML = esc(S.scene.instruction || "") + " — " + (row.success ? "<span class=ok>success</span>" : "<span class=bad>failure</span>: " + esc(row.failure || row.end_reason)) +
                                   ", " + esc(row.end_reason) + " at " + num(row.sim_time_s, 1) + " s, " + row.collisions + " collisions";
      legend();
      events();
      setTime(t);
      if (then) then();
    });
  }
  function sampleAt(t) {  // the last sample at or before t
    const ts = S.data.t;
    let lo = 0, hi = ts.length - 1;
    if (hi < 0) return -1;
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (ts[mid] <= t + 1e-9) lo = mid; else hi = mid - 1; }
    return lo;
  }
  function setTime(t) {
    const ts = S.data.t;
    S.t = Math.max(0, Math.min(t, ts.length ? ts[ts.length - 1] : 0));
    $("slider").value = S.t;
    $("clock").textContent = S.t.toFixed(1) + " s";
    draw();
    plots();
    timeline();
  }
  function subjectName() {  // the follow subject, as the metrics match it (report.cpp says which)
    const people = S.scene.scenarios[S.row.scenario - 1].people;
    return Object.keys(S.data.people).find((name) => people[name] && people[name].subject) || null;
  }
  function view(canvas) {  // map → canvas, y up, the scene's bounds fitted with a margin
    const b = S.scene.bounds, m = 16;
    const k = Math.min((canvas.width - 2 * m) / (b[2] - b[0]), (canvas.height - 2 * m) / (b[3] - b[1]));
    return { k, X: (x) => m + (x - b[0]) * k, Y: (y) => canvas.height - m - (y - b[1]) * k };
  }
  function poly(ctx, v, pts) {
    ctx.beginPath();
    pts.forEach((p, i) => (i ? ctx.lineTo(v.X(p[0]), v.Y(p[1])) : ctx.moveTo(v.X(p[0]), v.Y(p[1]))));
    ctx.closePath();
  }
  function centroid(pts) { let x = 0, y = 0; pts.forEach((p) => { x += p[0]; y += p[1]; }); return [x / pts.length, y / pts.length]; }
  function draw() {
    const canvas = $("map"), ctx = canvas.getContext("2d"), sc = S.scene, d = S.data, v = view(canvas);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    const b = sc.bounds;
    ctx.fillStyle = sc.floor_color;
    ctx.fillRect(v.X(b[0]), v.Y(b[3]), (b[2] - b[0]) * v.k, (b[3] - b[1]) * v.k);
    for (const r of sc.regions) {
      poly(ctx, v, r.polygon);
      ctx.fillStyle = r.color; ctx.fill();
      ctx.lineWidth = r.forbidden ? 2.5 : 1;
      ctx.setLineDash(r.marked ? [6, 4] : []);
      ctx.strokeStyle = r.forbidden ? "#c92a2a" : r.marked ? sc.marking_color : "#999";
      ctx.stroke();
      ctx.setLineDash([]);
    }
    for (const o of sc.objects) { poly(ctx, v, o.polygon); ctx.fillStyle = o.color; ctx.fill(); ctx.strokeStyle = "#333"; ctx.lineWidth = 1; ctx.stroke(); }
    ctx.strokeStyle = "#2b2b2b"; ctx.lineWidth = Math.max(2, 0.15 * v.k);
    for (const w of sc.walls) { ctx.beginPath(); ctx.moveTo(v.X(w[0]), v.Y(w[1])); ctx.lineTo(v.X(w[2]), v.Y(w[3])); ctx.stroke(); }
    for (const g of sc.signs) {  // a sign: its panel on the wall, its text beside it
      ctx.strokeStyle = g.color; ctx.lineWidth = Math.max(3, 0.2 * v.k);
      ctx.beginPath(); ctx.moveTo(v.X(g.a[0]), v.Y(g.a[1])); ctx.lineTo(v.X(g.b[0]), v.Y(g.b[1])); ctx.stroke();
      ctx.font = "italic 9px DejaVu Sans, sans-serif"; ctx.textAlign = "center"; ctx.fillStyle = g.color;
      ctx.fillText(g.text, v.X((g.a[0] + g.b[0]) / 2), v.Y((g.a[1] + g.b[1]) / 2) - 6);
    }
    // Region labels: skipped where they would overlap one already drawn.
    ctx.font = "11px DejaVu Sans, sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
    const boxes = [];
    for (const r of sc.regions) {
      const c = centroid(r.polygon), w = ctx.measureText(r.label).width + 4;
      let x = v.X(c[0]), y = v.Y(c[1]);
      for (let tries = 0; tries < 4 && boxes.some((q) => Math.abs(q[0] - x) < (q[2] + w) / 2 && Math.abs(q[1] - y) < 13); ++tries) y += 13;
      x = Math.max(w / 2, Math.min(canvas.width - w / 2, x));
      boxes.push([x, y, w]);
      ctx.fillStyle = "rgba(255,255,255,0.75)"; ctx.fillRect(x - w / 2, y - 7, w, 14);
      ctx.fillStyle = r.forbidden ? "#c92a2a" : "#333"; ctx.fillText(r.label, x, y);
    }
    // The success test: the goal point and its radius, the goal region or object, in green.
    const su = sc.success || {};
    ctx.strokeStyle = "#2f9e44"; ctx.lineWidth = 2.5; ctx.setLineDash([5, 3]);
    if (su.point) { ctx.beginPath(); ctx.arc(v.X(su.point[0]), v.Y(su.point[1]), su.radius * v.k, 0, 2 * Math.PI); ctx.stroke(); }
    if (su.object_footprint) { poly(ctx, v, su.object_footprint); ctx.stroke(); }
    for (const r of sc.regions) if (r.goal) { poly(ctx, v, r.polygon); ctx.stroke(); }
    ctx.setLineDash([]);
    const goal = sc.scenarios[S.row.scenario - 1].goal;
    if (goal) cross(ctx, v.X(goal[0]), v.Y(goal[1]), 6, "#2f9e44");
    const i = sampleAt(S.t);
    if (i < 0) return;
    // The path so far, the start.
    ctx.strokeStyle = "#1c7ed6"; ctx.lineWidth = 2; ctx.beginPath();
    for (let k = 0; k <= i; ++k) (k ? ctx.lineTo : ctx.moveTo).call(ctx, v.X(d.robot[k][0]), v.Y(d.robot[k][1]));
    ctx.stroke();
    ctx.strokeStyle = "#1c7ed6"; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(v.X(d.robot[0][0]), v.Y(d.robot[0][1]), 5, 0, 2 * Math.PI); ctx.stroke();
    // Moving objects at t.
    for (const [name, poses] of Object.entries(d.objects)) {
      const spec = sc.dynamic_objects.find((o) => o.name === name), p = poses[i];
      if (!spec || !p) continue;
      const c = Math.cos(p[2]), s = Math.sin(p[2]);
      poly(ctx, v, spec.footprint.map((q) => [p[0] + c * q[0] - s * q[1], p[1] + s * q[0] + c * q[1]]));
      ctx.fillStyle = spec.color; ctx.fill(); ctx.strokeStyle = "#222"; ctx.lineWidth = 1.5; ctx.stroke();
      label(ctx, name, v.X(p[0]), v.Y(p[1]) - 14, "#222");
    }
    // People at t, by role; the follow subject ringed.
    const people = sc.scenarios[S.row.scenario - 1].people, subject = subjectName();
    for (const [name, track] of Object.entries(d.people)) {
      const p = track[i], spec = people[name] || { type: "person", radius: 0.3 };
      ctx.fillStyle = TYPE_COLOURS[spec.type] || "#5c677d";
      ctx.beginPath(); ctx.arc(v.X(p[0]), v.Y(p[1]), Math.max(3, spec.radius * v.k), 0, 2 * Math.PI); ctx.fill();
      if (name === subject) { ctx.strokeStyle = "#ae3ec9"; ctx.lineWidth = 3; ctx.beginPath(); ctx.arc(v.X(p[0]), v.Y(p[1]), spec.radius * v.k + 5, 0, 2 * Math.PI); ctx.stroke(); }
      label(ctx, name, v.X(p[0]), v.Y(p[1]) - spec.radius * v.k - 9, "#222");
    }
    // Collisions so far.
    for (let k = 0; k <= i; ++k) if (d.collisions && d.collisions[k]) cross(ctx, v.X(d.robot[k][0]), v.Y(d.robot[k][1]), 7, "#e03131");
    // The robot: its footprint and heading.
    const r = d.robot[i], rr = (d.robot_radius || 0.267) * v.k;
    ctx.fillStyle = "rgba(28,126,214,0.35)"; ctx.strokeStyle = "#1864ab"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(v.X(r[0]), v.Y(r[1]), rr, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    ctx.beginPath(); ctx.moveTo(v.X(r[0]), v.Y(r[1]));
    ctx.lineTo(v.X(r[0] + 1.8 * (d.robot_radius || 0.267) * Math.cos(r[2])), v.Y(r[1] + 1.8 * (d.robot_radius || 0.267) * Math.sin(r[2]))); ctx.stroke();
    // The scale: 5 m.
    ctx.strokeStyle = "#000"; ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(20, canvas.height - 8); ctx.lineTo(20 + 5 * v.k, canvas.height - 8); ctx.stroke();
    ctx.fillStyle = "#000"; ctx.textAlign = "left"; ctx.fillText("5 m", 24 + 5 * v.k, canvas.height - 9);
    S.drawn = { t: S.t, sample: i, sample_t: d.t[i], robot: r.slice(), pixel: [v.X(r[0]), v.Y(r[1])],
                people: Object.keys(d.people).length, objects: Object.keys(d.objects).length };
  }
  function cross(ctx, x, y, s, colour) {
    ctx.strokeStyle = colour; ctx.lineWidth = 2.5; ctx.beginPath();
    ctx.moveTo(x - s, y - s); ctx.lineTo(x + s, y + s); ctx.moveTo(x + s, y - s); ctx.lineTo(x - s, y + s); ctx.stroke();
  }
  function label(ctx, text, x, y, colour) {
    ctx.font = "10px DejaVu Sans, sans-serif"; ctx.textAlign = "center";
    ctx.fillStyle = "rgba(255,255,255,0.7)"; const w = ctx.measureText(text).width + 4; ctx.fillRect(x - w / 2, y - 6, w, 12);
    ctx.fillStyle = colour; ctx.fillText(text, x, y);
  }
  function legend() {
    const types = new Set(Object.keys(S.data.people).map((n) => (S.scene.scenarios[S.row.scenario - 1].people[n] || {}).type));
    const item = (colour, text, ring) => "<div><span class=swatch style='background:" + colour + (ring ? ";border:3px solid " + ring : "") + "'></span>" + esc(text) + "</div>";
    let h = item("rgba(28,126,214,0.35)", "robot (footprint, heading) and its path so far", "#1864ab");
    types.forEach((t) => { if (t) h += item(TYPE_COLOURS[t] || "#5c677d", t); });
    if (subjectName()) h += item("#fff", "the follow subject", "#ae3ec9");
    for (const o of S.scene.dynamic_objects) h += item(o.color, o.name + " (moving)");
    h += item("#fff", "success test (goal, region or object)", "#2f9e44") + item("#ffc9c9", "forbidden region (red outline)") +
         item("#fff", "✕ collision", "#e03131");
    $("legend").innerHTML = h;
  }

  // ---- plots over time -------------------------------------------------------------------
  function inside(pts, x, y) {
    let c = false;
    for (let a = 0, b = pts.length - 1; a < pts.length; b = a++)
      if ((pts[a][1] > y) !== (pts[b][1] > y) && x < ((pts[b][0] - pts[a][0]) * (y - pts[a][1])) / (pts[b][1] - pts[a][1]) + pts[a][0]) c = !c;
    return c;
  }
  function series() {
    if (S.series && S.series.base === S.base) return S.series;
    const d = S.data, subject = subjectName(), forbidden = S.scene.regions.filter((r) => r.forbidden);
    const dist = subject ? d.people[subject].map((p, k) => Math.hypot(p[0] - d.robot[k][0], p[1] - d.robot[k][1])) : null;
    // The region score so far (the task's region rules, computed by lisn with the metrics' code);
    // without region rules, whether the robot is inside a region its success test forbids.
    const scored = d.region_score && d.region_score.length === d.t.length;
    const inForbidden = !scored && forbidden.length ? d.robot.map((r) => (forbidden.some((g) => inside(g.polygon, r[0], r[1])) ? 1 : 0)) : null;
    S.series = { base: S.base, plots: [["speed (m/s)", d.v], [subject ? "distance to " + subject + " (m)" : null, dist],
                                         [scored ? "region score so far" : null, scored ? d.region_score : null],
                                         [inForbidden ? "inside a forbidden region" : null, inForbidden]] };
    return S.series;
  }
  function plots() {
    const holder = $("plots");
    const ps = series().plots.filter((p) => p[0]);
    $("plots-note").textContent = S.data.region_score_note || "";
    if (holder.childElementCount !== ps.length) holder.innerHTML = ps.map(() => "<canvas width=300 height=90></canvas>").join("");
    const ts = S.data.t, T = ts.length ? ts[ts.length - 1] || 1 : 1;
    ps.forEach(([name, ys], j) => {
      const c = holder.children[j], ctx = c.getContext("2d");
      ctx.clearRect(0, 0, c.width, c.height);
      let lo = Math.min(0, ...ys), hi = Math.max(...ys); if (hi <= lo) hi = lo + 1;
      const X = (t) => 30 + ((c.width - 36) * t) / T, Y = (y) => c.height - 14 - ((c.height - 30) * (y - lo)) / (hi - lo);
      ctx.strokeStyle = "#1c7ed6"; ctx.lineWidth = 1.5; ctx.beginPath();
      ys.forEach((y, k) => (k ? ctx.lineTo(X(ts[k]), Y(y)) : ctx.moveTo(X(ts[k]), Y(y)))); ctx.stroke();
      ctx.strokeStyle = "#e8590c"; ctx.beginPath(); ctx.moveTo(X(S.t), 12); ctx.lineTo(X(S.t), c.height - 14); ctx.stroke();
      ctx.fillStyle = "#333"; ctx.font = "10px DejaVu Sans, sans-serif"; ctx.textAlign = "left";
      ctx.fillText(name, 30, 9); ctx.fillText(num(hi, 1), 2, Y(hi) + 3); ctx.fillText(num(lo, 1), 2, Y(lo));
      ctx.fillText("0 s", 30, c.height - 2); ctx.textAlign = "right"; ctx.fillText(num(T, 0) + " s", c.width - 4, c.height - 2);
    });
  }

  // ---- the slow loop ---------------------------------------------------------------------
  function events() {
    const d = S.data;
    let h = "";
    d.events.forEach((e, k) => {
      const view = d.views.find((w) => Math.abs(w.t - e.requested_at_s) < 0.06);
      h += "<div class=event data-k=" + k + "><b>asked at " + num(e.requested_at_s, 1) + " s, applied at " + num(e.applied_at_s, 1) + " s</b>: " +
           esc(e.applied || "(nothing applied)") + (e.text ? "<div>“" + esc(e.text) + "”</div>" : "") + "<ul class=calls>" +
           (e.calls || []).map((c) => "<li class=" + (c.ok ? "" : "rejected") + ">" + esc(c.name) + " " + esc(c.arguments) + " → " + esc(c.result) + "</li>").join("") +
           "</ul>" + (e.notes || []).map((n) => "<div class=note>" + esc(n) + "</div>").join("") +
           (view ? "<img loading=lazy alt='the view at " + num(view.t, 1) + " s' src='" + esc(view.file) + "'>" : "") + "</div>";
    });
    $("events").innerHTML = h || "<p>No slow-loop replies were applied in this episode.</p>";
  }
  function timeline() {
    const c = $("timeline"), ctx = c.getContext("2d"), d = S.data, ts = d.t, T = ts.length ? ts[ts.length - 1] || 1 : 1;
    const X = (t) => 10 + ((c.width - 20) * t) / T;
    ctx.clearRect(0, 0, c.width, c.height);
    ctx.strokeStyle = "#aaa"; ctx.beginPath(); ctx.moveTo(X(0), 30); ctx.lineTo(X(T), 30); ctx.stroke();
    d.events.forEach((e) => {
      const bad = (e.calls || []).some((q) => !q.ok) || (e.notes || []).length;
      ctx.strokeStyle = "#1f4e79"; ctx.lineWidth = 2; ctx.beginPath(); ctx.moveTo(X(e.requested_at_s), 14); ctx.lineTo(X(e.requested_at_s), 30);
      ctx.lineTo(X(e.applied_at_s), 46); ctx.stroke();
      ctx.fillStyle = bad ? "#e03131" : "#e8590c"; ctx.beginPath(); ctx.arc(X(e.applied_at_s), 46, 4, 0, 2 * Math.PI); ctx.fill();
    });
    ctx.strokeStyle = "#e8590c"; ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(X(S.t), 4); ctx.lineTo(X(S.t), c.height - 4); ctx.stroke();
    ctx.fillStyle = "#333"; ctx.font = "10px DejaVu Sans, sans-serif"; ctx.textAlign = "left";
    ctx.fillText("asked ↓, applied ●", 12, 10);
    document.querySelectorAll("#events .event").forEach((el) => {
      const e = d.events[Number(el.dataset.k)];
      el.classList.toggle("current", e.applied_at_s <= S.t && !d.events.some((f) => f.applied_at_s <= S.t && f.applied_at_s > e.applied_at_s));
    });
    S.timelineX = X;
  }

  // ---- wiring ----------------------------------------------------------------------------
  let last = null;
  function tick(now) {
    if (!S.playing) return;
    if (last !== null) setTime(S.t + ((now - last) / 1000) * Number($("speed").value));
    last = now;
    const ts = S.data.t;
    if (S.t >= ts[ts.length - 1]) { S.playing = false; $("play").textContent = "▶ play"; return; }
    requestAnimationFrame(tick);
  }
  function init() {
    if (!S.index) { $("run-line").textContent = "report/data/index.js is missing: run lisn_bench report DIR"; return; }
    const c = S.index.config;
    $("run-line").textContent = S.index.episodes.length + " episodes" + (S.index.interrupted ? " (interrupted: " + S.index.run_episodes + " in the run)" : "") +
                                " · backend " + c.backend + " · seed " + c.seed + " · lisn " + S.version;
    tables();
    episodeList();
    $("slider").addEventListener("input", () => { S.playing = false; $("play").textContent = "▶ play"; setTime(Number($("slider").value)); });
    $("play").addEventListener("click", () => {
      if (!S.data) return;
      S.playing = !S.playing;
      $("play").textContent = S.playing ? "❚❚ pause" : "▶ play";
      if (S.playing) { if (S.t >= S.data.t[S.data.t.length - 1]) setTime(0); last = null; requestAnimationFrame(tick); }
    });
    $("events").addEventListener("click", (ev) => {
      const el = ev.target.closest(".event");
      if (el) setTime(S.data.events[Number(el.dataset.k)].requested_at_s);
    });
    $("timeline").addEventListener("click", (ev) => {
      const rect = $("timeline").getBoundingClientRect(), x = ((ev.clientX - rect.left) * $("timeline").width) / rect.width;
      let best = null;
      for (const e of S.data.events) if (best === null || Math.abs(S.timelineX(e.requested_at_s) - x) < Math.abs(S.timelineX(best.requested_at_s) - x)) best = e;
      setTime(best && Math.abs(S.timelineX(best.requested_at_s) - x) < 12 ? best.requested_at_s : (x / $("timeline").width) * Number($("slider").max));
    });
    const hash = new URLSearchParams(location.hash.slice(1));
    const base = hash.get("episode") || (S.index.episodes.find((e) => e.replay) || {}).base;
    if (hash.has("focus")) { $("tables").hidden = true; $("episodes-section").hidden = true; }  // the replay alone
    // A test moves the slider itself, as a user would, and reports what was drawn.
    const t = Number(hash.get("t") || 0), test = hash.has("test");
    const then = () => {
      if (!test) return;
      $("slider").value = t;
      $("slider").dispatchEvent(new Event("input"));
      testReport();
    };
    if (base) openEpisode(base, test ? 0 : t, then);
    else if (hash.has("test")) testReport();
  }
  // What the page drew, for tests/report_test.sh to read.
  function testReport() {
    const table2 = [...document.querySelectorAll("#table2 tr[data-task]")].map((tr) => {
      const cells = {};
      tr.querySelectorAll("td[data-k]").forEach((td) => { cells[td.dataset.k] = td.textContent; });
      return { task: tr.dataset.task, method: tr.dataset.method, cells };
    });
    const out = $("lisn-test");
    const plotted = series().plots.filter((p) => p[0]).map(([name, ys]) => ({ name, n: ys.length, last: ys[ys.length - 1] }));
    out.textContent = JSON.stringify({ ms: Math.round(performance.now()), drawn: S.drawn, table2, plots: plotted,
                                       episodes: document.querySelectorAll("#episode-list tr[data-i]").length,
                                       events: document.querySelectorAll("#events .event").length, errors: S.errors });
    out.hidden = false;
    document.title = "LISN test ready";
  }
  return { loadIndex, loadEpisode, init, openEpisode, setTime, state: S };
})();
