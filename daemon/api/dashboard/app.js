// armcapd's dashboard: talks to /api/v1 with the bearer token and draws its own SVG plots
// (plot.js). No libraries (the kiosk may be offline). The token comes from #token=... once, then
// localStorage; #session=ID selects a session and #download=NAME fetches one of its files
// (the headless-browser test uses both).
"use strict";

const fragment = new URLSearchParams(location.hash.replace(/^#/, ""));
let token = fragment.get("token") || localStorage.getItem("armcap.token") || "";
if (fragment.get("token")) localStorage.setItem("armcap.token", token);
let selectedId = fragment.get("session") ? Number(fragment.get("session")) : null;
let autoDownload = fragment.get("download");
let anglePlot = null;  // the drawn angle plot: its svg, time scale and height, for highlights

// One line under the header: errors in red, confirmations in green.
function say(text, ok) {
  $("message").textContent = text || "";
  $("message").classList.toggle("ok", !!ok);
}

async function api(path, options) {
  const opts = Object.assign({ headers: {} }, options || {});
  opts.headers.Authorization = "Bearer " + token;
  const res = await fetch(path, opts);
  if (res.status === 401) {
    $("login").hidden = false;
    throw new Error("the API token is missing or wrong");
  }
  if (!res.ok) {
    let detail = res.statusText;
    try { const body = await res.json(); detail = body.error + ": " + body.detail; } catch (e) {}
    throw new Error(detail);
  }
  return res;
}

async function refreshStatus() {
  try {
    const s = await (await api("/api/v1/status")).json();
    const box = $("status");
    box.textContent = "";
    box.append(el("span", { class: "state " + s.state }, s.state));
    let text = " camera " + (s.camera.ok ? "ok" : "missing") + " · " + s.queue + " queued · " +
               "v" + s.version;
    if (s.session) text += " · session " + s.session.id + " " + fmt(s.session.elapsed_s, 0) + " s";
    if (s.fault) text += " · " + s.fault;
    box.append(document.createTextNode(text));
    renderMounting(s.mounting);
  } catch (e) { say(e.message); }
}

// The camera's mounting: when it was measured, how good, the tilt it implies; or the warning
// that every angle rests on the assumed mounting.
function renderMounting(m) {
  const box = $("mounting");
  box.textContent = "";
  if (!m) return;
  if (m.calibrated) {
    box.className = "mounting calibrated";
    box.textContent = `camera calibrated ${m.measured_at.replace("T", " ").replace("Z", " UTC")}: ` +
                      `tilt ${fmt(m.tilt_deg, 1)}°, roll ${fmt(m.roll_deg, 1)}°, yaw ${fmt(m.yaw_deg, 1)}° ` +
                      `(${m.verdict}, spread ${fmt(m.spread_deg, 2)}° over ${m.frames_used} frames)`;
  } else if (m.kind === "gravity") {
    box.className = "mounting assumed";
    box.textContent = `⚠ ${m.status}: tilt ${fmt(m.tilt_deg, 1)}°` +
                      (m.roll_deg !== null ? `, roll ${fmt(m.roll_deg, 1)}°` : "") +
                      ` from ${m.source}, ${m.measured_at.replace("T", " ").replace("Z", " UTC")}; ` +
                      "calibrate the camera for the yaw";
  } else if (m.kind === "camera") {
    box.className = "mounting calibrated";
    box.textContent = m.status;
  } else {
    box.className = "mounting assumed";
    box.textContent = "⚠ " + m.status + ": angles use the default mounting; calibrate the camera";
  }
  const check = m.camera_check;
  if (check && check.moved) {
    box.className = "mounting assumed";
    box.prepend(el("div", { class: "camera-moved" },
                   `⚠ ${check.status}: the camera turned ${fmt(check.moved_angle_deg, 1)}° since ` +
                   `its calibration (found ${check.moved_at}); sessions are kept and flagged`));
  } else if (check && m.calibrated) {
    box.append(el("div", { class: "camera-check" },
                  `camera check: ${check.status}` +
                  (check.last_checked_at ? ` (${check.last_checked_at}` +
                   (check.last_angle_deg !== null ? `, ${fmt(check.last_angle_deg, 2)}°` : "") + ")" : "")));
  }
  const last = m.last_attempt;
  if (last && last.verdict !== "good")
    box.append(el("div", { class: "last-attempt" },
                  `last calibration ${last.measured_at}: ${last.verdict} — ${last.reason}`));
}

async function refreshSessions() {
  let list;
  try { list = (await (await api("/api/v1/sessions?limit=200")).json()).sessions; }
  catch (e) { say(e.message); return; }
  const body = $("sessions").querySelector("tbody");
  body.textContent = "";
  for (const s of list) {
    const row = el("tr", { "data-id": s.id, class: "session" + (s.id === selectedId ? " selected" : "") });
    const q = s.quality;
    row.append(el("td", {}, s.id), el("td", {}, s.started_at.replace("T", " ").replace("Z", "")),
               el("td", {}, fmt(s.duration_s, 1) + " s"), el("td", {}, s.state),
               el("td", {}, q && q.estimated_fraction !== undefined ? fmt(100 * q.estimated_fraction, 0) + " %" : "–"));
    row.addEventListener("click", () => selectSession(s.id));
    body.append(row);
  }
  if (selectedId === null) {
    const done = list.find((s) => s.state === "done");
    if (done) selectSession(done.id);
  }
}

// Two views of the hand marker: side (X forward, Y up) and front (Z lateral, Y up), each
// with equal scales on both axes so the path's shape is true.
function plotHand(hand) {
  const box = $("hand-plot");
  box.textContent = "";
  if (!hand) { box.textContent = "no processed markers yet"; return; }
  const W = 860, H = 360, size = 300;
  const svg = el("svg:svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": "hand path" });
  const views = [["x", "y", "side view: X forward (m)"], ["z", "y", "front view: Z lateral (m)"]];
  views.forEach(([a, b, label], k) => {
    const ra = extent([hand[a]]), rb = extent([hand[b]]);
    const span = Math.max(ra[1] - ra[0], rb[1] - rb[0]) || 1;
    const ca = (ra[0] + ra[1]) / 2, cb = (rb[0] + rb[1]) / 2;
    const [sx, sy] = frame(svg, 60 + k * 420, 10, size, size, [ca - span / 2, ca + span / 2],
                           [cb - span / 2, cb + span / 2], label);
    svg.append(el("svg:path", { class: "hand-path", d: pathData(hand[a], hand[b], sx, sy) }));
  });
  box.append(svg);
}

// The selected movement as a band over the angle plot (its onset to its offset).
function highlightMovement(m) {
  for (const old of document.querySelectorAll(".movement-span")) old.remove();
  for (const row of document.querySelectorAll("#movements tbody tr"))
    row.classList.toggle("selected", Number(row.dataset.index) === m.index);
  if (!anglePlot) return;
  const x0 = anglePlot.sx(m.start_s), x1 = anglePlot.sx(m.end_s);
  const rect = el("svg:rect", { class: "movement-span", "data-index": m.index, x: x0, y: anglePlot.top,
                                width: Math.max(1, x1 - x0), height: anglePlot.height });
  anglePlot.svg.insertBefore(rect, anglePlot.svg.firstChild);
}

function renderMovements(metrics) {
  const body = $("movements").querySelector("tbody");
  body.textContent = "";
  const summary = $("movement-summary");
  if (!metrics) { summary.textContent = "(none: the session is not processed)"; return; }
  const m = metrics.summary;
  summary.textContent = m.status === "ok"
    ? `(${m.measured_movements} of ${m.movements} measured)`
    : `(${m.status.replaceAll("_", " ")})`;
  for (const mv of metrics.movements) {
    const v = mv.measures || {};
    const r = el("tr", { class: "movement" + (mv.measures ? "" : " unreliable"), "data-index": mv.index,
                         title: mv.measures ? "" : "not measured: it overlaps unreliable samples" });
    r.append(el("td", {}, mv.index), el("td", {}, fmt(mv.start_s, 1)),
             el("td", {}, fmt(v.movement_time, 2)), el("td", {}, fmt(v.peak_speed, 2)),
             el("td", {}, fmt(v.sparc, 2)), el("td", {}, fmt(v.movement_units, 0)),
             el("td", {}, fmt(v.path_length_ratio, 2)), el("td", {}, fmt(v.shoulder_displacement, 1)));
    r.addEventListener("click", () => highlightMovement(mv));
    body.append(r);
  }
}

async function loadMovements(id) {
  try {
    renderMovements(await (await api(`/api/v1/sessions/${id}/metrics`)).json());
  } catch (e) { renderMovements(null); }
}

// The progress plots (plot.js) and the adherence calendar, from /api/v1/progress.
async function refreshProgress() {
  try {
    const p = await (await api("/api/v1/progress")).json();
    plotProgress(p.sessions, p.measures);
    plotAdherence(p.adherence, p.until);
  } catch (e) { /* the status line says what is wrong */ }
}

function definition(list, term, value) {
  list.append(el("dt", {}, term), el("dd", {}, value));
}

async function download(id, name, link) {
  try {
    const res = await api(`/api/v1/sessions/${id}/${name}`);
    const blob = await res.blob();
    const text = await blob.text();
    link.href = URL.createObjectURL(blob);
    link.download = `session-${id}-${name}`;
    link.dataset.bytes = blob.size;
    link.dataset.firstLine = text.split("\n")[0];
    link.classList.add("downloaded");
    say(`downloaded ${name} (${blob.size} bytes)`, true);
    return true;
  } catch (e) { say(e.message); return false; }
}

function renderDetail(d) {
  const s = d.session;
  $("detail").hidden = false;
  $("detail").dataset.session = s.id;
  $("detail-title").textContent = `Session ${s.id} — ${s.state}`;
  const meta = $("meta");
  meta.textContent = "";
  definition(meta, "started", s.started_at);
  definition(meta, "duration", fmt(s.duration_s, 1) + " s (" + s.samples + " samples)");
  definition(meta, "ended by", s.end_reason + (s.cut_short ? " (cut short)" : ""));
  if (s.subject) definition(meta, "subject", `${s.subject.side} arm, ${s.subject.height_m} m, ${s.subject.mass_kg} kg`);
  if (s.error) definition(meta, "error", s.error);
  if (s.mounting)
    definition(meta, "mounting", s.mounting.camera_moved
                 ? `⚠ ${s.mounting.status} (recorded after the camera turned ${fmt(s.mounting.camera_moved_deg, 1)}°)`
                 : s.mounting.calibrated
                 ? `${s.mounting.status}${s.mounting.measured_at ? " " + s.mounting.measured_at : ""}` +
                   (s.mounting.tilt_deg !== null ? `, tilt ${fmt(s.mounting.tilt_deg, 1)}°` : "")
                 : "⚠ " + s.mounting.status);

  const downloads = $("downloads");
  downloads.textContent = "";
  for (const name of d.files) {
    const link = el("a", { href: "#", id: "download-" + name, class: "download" }, name);
    link.addEventListener("click", async (ev) => {
      if (link.classList.contains("downloaded")) return;  // the blob link itself saves
      ev.preventDefault();
      if (await download(s.id, name, link)) link.click();
    });
    downloads.append(link);
  }

  anglePlot = null;
  if (d.series.time_s.length) anglePlot = plotAngles(d.series);
  else $("angle-plot").textContent = "no angles yet (the session is " + s.state + ")";
  loadMovements(s.id);
  plotHand(d.series.hand_m);

  const joints = $("joints").querySelector("tbody");
  joints.textContent = "";
  for (const j of d.joints) {
    const r = el("tr", { class: "joint" });
    r.append(el("td", {}, j.joint), el("td", {}, fmt(j.min_deg, 1)), el("td", {}, fmt(j.max_deg, 1)),
             el("td", {}, fmt(j.range_deg, 1)), el("td", {}, fmt(j.peak_velocity_deg_s, 0)));
    joints.append(r);
  }

  const quality = $("quality");
  quality.textContent = "";
  const q = d.quality;
  if (q) {
    definition(quality, "frame rate", fmt(q.measured_rate_Hz, 1) + " Hz");
    for (const [m, f] of Object.entries(q.present_fraction || {}))
      definition(quality, m + " present", fmt(100 * f, 1) + " %");
    if (q.estimated_fraction !== undefined) definition(quality, "samples estimated", fmt(100 * q.estimated_fraction, 1) + " %");
    for (const [j, f] of Object.entries(q.measured_fraction || {}))
      definition(quality, j.replace("_", " ") + " measured", fmt(100 * f, 1) + " %");
    if (q.residuals_mm) definition(quality, "hand residual", fmt(q.residuals_mm.hand.rms, 1) + " mm RMS");
    definition(quality, "IK status", q.ik_status || "–");
  } else {
    definition(quality, "quality", "available once the session is processed");
  }
}

async function selectSession(id) {
  selectedId = id;
  for (const row of document.querySelectorAll("#sessions tbody tr"))
    row.classList.toggle("selected", Number(row.dataset.id) === id);
  try {
    renderDetail(await (await api(`/api/v1/sessions/${id}`)).json());
    if (autoDownload) {
      const name = autoDownload;
      autoDownload = null;
      const link = $("download-" + name);
      if (link) await download(id, name, link);
      else say("no " + name + " for session " + id);
    }
  } catch (e) { say(e.message); }
}

async function command(path, method, confirmText) {
  if (confirmText && !confirm(confirmText)) return;
  try {
    const res = await api(path, { method: method || "POST" });
    say(res.status === 204 ? "deleted" : JSON.stringify(await res.json()), true);
  } catch (e) { say(e.message); }
  refreshStatus();
  refreshSessions();
}

$("token-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  token = $("token").value.trim();
  localStorage.setItem("armcap.token", token);
  $("login").hidden = true;
  say("");
  refreshStatus();
  refreshSessions();
});
$("start").addEventListener("click", () => command("/api/v1/sessions/start"));
$("calibrate").addEventListener("click", () => command("/api/v1/calibration"));
$("stop").addEventListener("click", () => command("/api/v1/sessions/stop"));
$("process").addEventListener("click", () => command(`/api/v1/sessions/${selectedId}/process`));
$("delete").addEventListener("click", async () => {
  const id = selectedId;
  await command(`/api/v1/sessions/${id}`, "DELETE", `Delete session ${id} and all its results?`);
  selectedId = null;
  $("detail").hidden = true;
});

if (!token) $("login").hidden = false;
if (selectedId !== null) selectSession(selectedId);
refreshStatus();
refreshSessions();
refreshProgress();
setInterval(refreshStatus, 2000);
setInterval(refreshProgress, 60000);
setInterval(refreshSessions, 10000);
