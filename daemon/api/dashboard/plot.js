// The dashboards' shared drawing (armcapd's and armcap-hub's clinic dashboard): element
// helpers, number formatting and SVG plots with axes. No libraries (a kiosk may be offline).
"use strict";

const JOINTS = ["shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion"];
const SVG_NS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);

function el(tag, attrs, text) {
  const node = tag.startsWith("svg:") ? document.createElementNS(SVG_NS, tag.slice(4))
                                      : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
  if (text !== undefined) node.textContent = text;
  return node;
}

const fmt = (v, digits) => (v === null || v === undefined || Number.isNaN(v)) ? "–"
                                                                               : Number(v).toFixed(digits);

// Nice round tick spacing covering [lo, hi] with about n ticks.
function ticks(lo, hi, n) {
  const span = hi - lo || 1;
  const raw = span / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9; v += step) out.push(+v.toFixed(10));
  return out;
}

function extent(arrays) {
  let lo = Infinity, hi = -Infinity;
  for (const a of arrays) for (const v of a) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  return lo <= hi ? [lo, hi] : [0, 1];
}

// A polyline through finite points; a null (not estimated) sample breaks the line. Long
// sessions (15 min = 27000 samples) are thinned to about 3000 points: the screen has fewer
// pixels, and the exact ranges are in the joints table.
function pathData(xs, ys, sx, sy) {
  let d = "", pen = false;
  const step = Math.max(1, Math.ceil(xs.length / 3000));
  for (let i = 0; i < xs.length; i += step) {
    if (xs[i] === null || ys[i] === null) { pen = false; continue; }
    d += (pen ? "L" : "M") + sx(xs[i]).toFixed(1) + "," + sy(ys[i]).toFixed(1);
    pen = true;
  }
  return d || "M0,0";
}

function frame(svg, x0, y0, w, h, xr, yr, xlabel) {
  const sx = (v) => x0 + (v - xr[0]) / (xr[1] - xr[0] || 1) * w;
  const sy = (v) => y0 + h - (v - yr[0]) / (yr[1] - yr[0] || 1) * h;
  for (const t of ticks(yr[0], yr[1], 6)) {
    svg.append(el("svg:line", { class: "grid", x1: x0, x2: x0 + w, y1: sy(t), y2: sy(t) }));
    svg.append(el("svg:text", { class: "tick", x: x0 - 6, y: sy(t) + 4, "text-anchor": "end" }, t));
  }
  for (const t of ticks(xr[0], xr[1], 8)) {
    svg.append(el("svg:line", { class: "grid", x1: sx(t), x2: sx(t), y1: y0, y2: y0 + h }));
    svg.append(el("svg:text", { class: "tick", x: sx(t), y: y0 + h + 14, "text-anchor": "middle" }, t));
  }
  svg.append(el("svg:rect", { class: "axis", x: x0, y: y0, width: w, height: h }));
  svg.append(el("svg:text", { class: "tick", x: x0 + w / 2, y: y0 + h + 30, "text-anchor": "middle" }, xlabel));
  return [sx, sy];
}

// The four joint angles over time into #angle-plot, their legend into #legend; the drawn
// plot (its svg, time scale, top and height) for highlights over it.
function plotAngles(series) {
  const box = $("angle-plot");
  box.textContent = "";
  const W = 900, H = 320;
  const svg = el("svg:svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": "joint angles" });
  const t = series.time_s;
  const ys = JOINTS.map((j) => series.angles_deg[j]);
  const [sx, sy] = frame(svg, 50, 10, W - 70, H - 50, extent([t]), extent(ys), "time (s)");
  // Behind the traces, each joint's spans not measured from the markers, in its own quarter
  // of the plot's height: a guess is never drawn as if it were a measurement.
  const lane = (H - 50) / JOINTS.length;
  const kinds = new Set();
  JOINTS.forEach((j, k) => {
    for (const span of (series.trust && series.trust[j]) || []) {
      kinds.add(span.trust);
      const x0 = sx(span.start_s), x1 = sx(span.end_s + 1 / 30);
      const band = el("svg:rect", { class: `trust-band ${span.trust}`, "data-joint": j, x: x0,
                                    y: 10 + k * lane, width: Math.max(1, x1 - x0), height: lane });
      band.append(el("svg:title", {}, `${j.replace("_", " ")}: ${span.trust.replace("_", " ")}`));
      svg.insertBefore(band, svg.firstChild);
    }
  });
  JOINTS.forEach((j, k) => svg.append(el("svg:path", { class: `trace j${k}`, "data-joint": j, d: pathData(t, ys[k], sx, sy) })));
  box.append(svg);
  const legend = $("legend");
  legend.textContent = "";
  JOINTS.forEach((j, k) => {
    const item = el("span", {});
    item.append(el("span", { class: `swatch j${k}` }), document.createTextNode(j.replace("_", " ")));
    legend.append(item);
  });
  for (const kind of kinds) {
    const item = el("span", {});
    item.append(el("span", { class: `swatch trust-band ${kind}` }),
                document.createTextNode(kind.replace("_", " ") + " (not measured)"));
    legend.append(item);
  }
  return { svg, sx, top: 10, height: H - 50 };
}

// The progress plots: one per measure, each session's median over time, the first session's
// median +- its smallest real difference as a band (never narrower than the measure's noise
// floor: a change the camera's own noise makes is no change). A caption says when the latest
// median is within that noise.
const PROGRESS = [
  ["shoulder_flexion_rom", "shoulder flexion range of motion (deg)"],
  ["elbow_flexion_rom", "elbow flexion range of motion (deg)"],
  ["movement_time", "movement time (s)"],
  ["sparc", "smoothness, SPARC (closer to 0: smoother)"],
  ["shoulder_displacement", "shoulder displacement (mm)"],
];

function plotProgress(sessions, measures) {
  const box = $("progress-plots");
  box.textContent = "";
  if (!sessions.length) { box.textContent = "no processed session with movements yet"; return; }
  const times = sessions.map((s) => Date.parse(s.started_at) / 86400000);
  for (const [measure, label] of PROGRESS) {
    const values = sessions.map((s) => s.metrics.median[measure]);
    const base = sessions.findIndex((s, k) => values[k] !== null);
    const fig = el("figure", { "data-measure": measure });
    const latest = sessions[sessions.length - 1].metrics;
    const noisy = latest.within_noise && latest.within_noise[measure];
    fig.append(el("figcaption", {}, label + (noisy ? " — within the camera's noise" : "")));
    if (noisy) fig.classList.add("within-noise");
    const W = 420, H = 200;
    const svg = el("svg:svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": label });
    const floor = measures && measures[measure] ? measures[measure].noise_floor : 0;
    const spread = base >= 0 ? sessions[base].metrics.smallest_real_difference[measure] : null;
    const srd = spread === null ? null : Math.max(spread, floor);
    const lo = base >= 0 && srd !== null ? values[base] - srd : null;
    const hi = base >= 0 && srd !== null ? values[base] + srd : null;
    const yr = extent([values, lo === null ? [] : [lo, hi]]);
    const pad = (yr[1] - yr[0]) * 0.1 || 1;
    const t0 = times[0];
    const days = times.map((t) => t - t0);
    const [sx, sy] = frame(svg, 50, 10, W - 70, H - 50, [0, Math.max(1, days[days.length - 1])],
                           [yr[0] - pad, yr[1] + pad], "days since the first session");
    if (lo !== null)
      svg.append(el("svg:rect", { class: "srd-band", x: 50, width: W - 70, y: sy(hi),
                                  height: Math.max(1, sy(lo) - sy(hi)) }));
    svg.append(el("svg:path", { class: "progress-line", d: pathData(days, values, sx, sy) }));
    values.forEach((v, k) => {
      if (v === null) return;
      const outside = lo !== null && (v < lo || v > hi);
      svg.append(el("svg:circle", { class: "progress-point" + (outside ? " outside" : ""), r: 3.5,
                                    cx: sx(days[k]), cy: sy(v), "data-value": v }));
    });
    fig.append(svg);
    box.append(fig);
  }
}

// The last 90 days, oldest first, a filled square for each day with a session.
function plotAdherence(adherence, untilIso) {
  const box = $("adherence");
  box.textContent = "";
  $("adherence-counts").textContent =
    `(${adherence.days_with_session_last_30} days with a session in the last 30, ` +
    `${adherence.days_with_session_last_90} in the last 90)`;
  const days = new Set(adherence.session_days);
  const until = Date.parse(untilIso);
  for (let k = 89; k >= 0; --k) {
    const day = new Date(until - 1 - k * 86400000).toISOString().slice(0, 10);
    box.append(el("span", { class: "day" + (days.has(day) ? " session" : "") + (k < 30 ? " recent" : ""),
                            title: day, "data-day": day }));
  }
}
