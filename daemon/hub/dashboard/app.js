// armcap-hub's clinic dashboard: logs a clinic user in (a cookie the hub sets, HttpOnly),
// then draws from the hub's JSON with the kiosk dashboard's plots (plot.js). Views by the
// address's fragment: #/ every patient, #/patient/KIOSK one patient's progress, #/session/UID
// one session.
"use strict";

// The trend arrows of the patients' table: measures of plot.js's PROGRESS.
const ARROWS = { up: "\u2191", down: "\u2193", steady: "\u2192" };

function say(text, ok) {
  $("message").textContent = text || "";
  $("message").classList.toggle("ok", !!ok);
}

class LoggedOut extends Error {}

async function getJson(path) {
  const res = await fetch(path, { credentials: "same-origin" });
  if (res.status === 401) throw new LoggedOut("log in first");
  const body = await res.json().catch(() => ({}));
  if (!res.ok) throw new Error(body.error || res.statusText);
  return body;
}

function showOnly(id) {
  for (const view of document.querySelectorAll(".view")) view.hidden = view.id !== id;
}

function crumbs(parts) {
  const nav = $("crumbs");
  nav.textContent = "";
  parts.forEach(([text, href], k) => {
    if (k) nav.append(document.createTextNode(" / "));
    nav.append(href ? el("a", { href }, text) : el("span", {}, text));
  });
}

const day = (iso) => iso ? iso.slice(0, 16).replace("T", " ") : "–";

function flags(p) {
  const out = [];
  if (p.silent) out.push(["silent", "silent since " + day(p.last_pull_at)]);
  if (p.fault) out.push(["fault", "fault: " + p.fault]);
  if (p.camera_moved) out.push(["camera-moved", "camera moved"]);
  if (!out.length) out.push(["ok", p.kiosk_state || "ok"]);
  return out;
}

async function showPatients() {
  const data = await getJson("/api/patients");
  showOnly("patients-view");
  crumbs([["patients"]]);
  $("silent-after").textContent = `${fmt(data.silent_after_h, 0)} h`;
  const body = $("patients").querySelector("tbody");
  body.textContent = "";
  for (const p of data.patients) {
    const tr = el("tr", { class: "patient", "data-kiosk": p.kiosk });
    tr.append(el("td", { class: "name" }, p.patient), el("td", {}, p.kiosk));
    const last = p.last_session;
    tr.append(el("td", { class: "last" }, last ? `${day(last.started_at)} (${last.state})` : "none yet"));
    tr.append(el("td", { class: "count" }, String(p.sessions)));
    tr.append(el("td", { class: "adherence" },
                 `${p.days_with_session_last_7} / ${p.days_with_session_last_30}`));
    const trends = el("td", { class: "trends" });
    for (const [measure, label] of PROGRESS) {
      const t = p.trends[measure];
      if (!t || !t.trend) continue;
      const span = el("span", { class: `trend ${t.trend}`, "data-measure": measure, "data-trend": t.trend,
                                title: `${label}: ${fmt(t.previous, 2)} \u2192 ${fmt(t.latest, 2)}` },
                      measure.replace(/_/g, " "));
      span.append(el("span", { class: "arrow" }, ARROWS[t.trend]));
      trends.append(span);
    }
    tr.append(trends);
    const state = el("td", { class: "kiosk-state" });
    for (const [kind, text] of flags(p)) state.append(el("span", { class: `flag ${kind}` }, text));
    if (p.pull_error) state.title = p.pull_error;
    tr.append(state);
    tr.addEventListener("click", () => { location.hash = `#/patient/${p.kiosk}`; });
    body.append(tr);
  }
}

async function showPatient(kiosk) {
  const p = await getJson(`/api/patients/${encodeURIComponent(kiosk)}`);
  showOnly("patient-view");
  crumbs([["patients", "#/"], [p.patient]]);
  $("patient-title").textContent = `${p.patient} (kiosk ${p.kiosk})`;
  // plotProgress reads every measure of PROGRESS: one the session lacks is null.
  const measured = p.sessions.filter((s) => s.metrics).map((s) => {
    const median = {}, srd = {};
    for (const [m] of PROGRESS) {
      median[m] = m in s.metrics.median ? s.metrics.median[m] : null;
      srd[m] = m in s.metrics.smallest_real_difference ? s.metrics.smallest_real_difference[m] : null;
    }
    return Object.assign({}, s, { metrics: { median, smallest_real_difference: srd } });
  });
  plotProgress(measured, null);
  plotAdherence(p.adherence, p.until);
  const body = $("patient-sessions").querySelector("tbody");
  body.textContent = "";
  for (const s of p.sessions.slice().reverse()) {
    const tr = el("tr", { class: "session", "data-uid": s.uid });
    const range = (j) => fmt(s.range_deg ? s.range_deg[j] : null, 1);
    tr.append(el("td", {}, String(s.kiosk_session_id)), el("td", {}, day(s.started_at)),
              el("td", {}, fmt(s.duration_s, 1) + " s"), el("td", {}, s.state),
              el("td", {}, range("shoulder_flexion")), el("td", {}, range("elbow_flexion")));
    tr.addEventListener("click", () => { location.hash = `#/session/${s.uid}`; });
    body.append(tr);
  }
}

function definition(list, term, value) {
  list.append(el("dt", {}, term), el("dd", {}, value));
}

function fillRows(table, rows) {
  const body = $(table).querySelector("tbody");
  body.textContent = "";
  for (const [cls, cells] of rows) {
    const tr = el("tr", { class: cls });
    for (const c of cells) tr.append(el("td", {}, c));
    body.append(tr);
  }
}

async function showSession(uid) {
  const s = await getJson(`/api/sessions/${encodeURIComponent(uid)}`);
  showOnly("session-view");
  crumbs([["patients", "#/"], [s.patient, `#/patient/${s.kiosk}`], [`session ${s.kiosk_session_id}`]]);
  $("session-title").textContent = `${s.patient}: session ${s.kiosk_session_id} — ${s.state}`;
  const meta = $("meta");
  meta.textContent = "";
  definition(meta, "started (UTC)", day(s.started_at));
  definition(meta, "duration", fmt(s.duration_s, 1) + " s");
  definition(meta, "samples", String(s.samples));
  definition(meta, "camera", s.camera || "–");
  if (s.mounting && s.mounting.status) definition(meta, "mounting", s.mounting.status);
  if (s.metrics) {
    definition(meta, "movements measured", `${s.metrics.measured_movements} of ${s.metrics.movements}`);
    definition(meta, "reliable", fmt(100 * s.metrics.reliable_fraction, 0) + " %");
  }
  if (s.error) definition(meta, "error", s.error);
  $("angle-plot").textContent = "";
  $("legend").textContent = "";
  if (s.series) plotAngles(s.series);
  else $("angle-plot").textContent = "not processed yet";
  fillRows("joints", (s.joints || []).map((j) => ["joint", [j.joint.replace("_", " "), fmt(j.min_deg, 1),
    fmt(j.max_deg, 1), fmt(j.range_deg, 1), fmt(j.peak_velocity_deg_s, 1)]]));
  fillRows("measures", (s.measures || []).map((m) => ["measure", [m.measure.replace(/_/g, " "),
    fmt(m.median, 3), fmt(m.smallest_real_difference, 3), String(m.movements)]]));
  fillRows("movements", (s.movements || []).map((m) => [`movement ${m.status}`, [String(m.movement),
    fmt(m.start_s, 2), fmt(m.end_s, 2), m.status]]));
}

function showLogin() {
  showOnly("");
  crumbs([]);
  $("login").hidden = false;
  $("logout").hidden = true;
  $("user").textContent = "";
  $("login-name").focus();
}

async function route() {
  const [, view, key] = location.hash.match(/^#\/(patient|session)\/(.+)$/) || [];
  try {
    const me = await getJson("/api/me");
    $("login").hidden = true;
    $("logout").hidden = false;
    $("user").textContent = me.user;
    say("");
    if (view === "patient") await showPatient(decodeURIComponent(key));
    else if (view === "session") await showSession(decodeURIComponent(key));
    else await showPatients();
  } catch (e) {
    if (e instanceof LoggedOut) showLogin();
    else say(e.message);
  }
}

$("login-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const res = await fetch("/api/login", {
    method: "POST", credentials: "same-origin", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ name: $("login-name").value, password: $("login-password").value }),
  });
  $("login-password").value = "";
  if (!res.ok) {
    const body = await res.json().catch(() => ({}));
    say(body.error || res.statusText);
    return;
  }
  await route();
});

$("logout").addEventListener("click", async () => {
  await fetch("/api/logout", { method: "POST", credentials: "same-origin" });
  say("logged out", true);
  showLogin();
});

window.addEventListener("hashchange", route);
route();
