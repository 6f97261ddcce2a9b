// synth studio: the page. Every number shown comes from the server (the synth library); this file only
// draws it and sends what the designer changes. Values travel in SI; the page shows display units.

const $ = (id) => document.getElementById(id);
const FATE_COLOURS = ["#ffffff", "#cfe8cf", "#f4a582", "#92c5de", "#bbbbbb"]; // outside, stable, closing, opening, never
const FATE_NAMES = ["outside W", "stable", "closing-ejection", "opening-ejection", "never settles"];
const state = { toml: "", view: null, contact: 0, busy: false, pending: null, job: null, designToml: null,
                form: null };
window.synthRedraws = []; // ms from a change to the redrawn view, for benchmarks/serve.py

// -- talking to the server ---------------------------------------------------------------------------
async function post(path, body) {
  const r = await fetch(path, { method: "POST", headers: { "content-type": "application/json" },
                                body: JSON.stringify(body) });
  const text = await r.text();
  let data;
  try { data = JSON.parse(text); } catch { data = { error: text || r.statusText }; }
  if (!r.ok) throw new Error(data.error || `${r.status} ${r.statusText}`);
  return data;
}

function showError(message) {
  const e = $("error");
  e.textContent = message || "";
  e.hidden = !message;
}

function status(text) { $("status").textContent = text; }

// -- the analysis view ---------------------------------------------------------------------------
function request(change) {
  // Coalesce: while one view is being computed, keep only the latest change.
  const t0 = performance.now();
  if (state.busy) { state.pending = { change, t0 }; return; }
  run(change, t0);
}

async function run(change, t0) {
  state.busy = true;
  try {
    const v = await post("/api/view", { toml: state.toml, contact: state.contact, ...change });
    render(v);
    showError("");
    $("analysis").classList.remove("stale");
    const ms = performance.now() - t0;
    window.synthRedraws.push(ms);
    document.body.dataset.redrawMs = ms.toFixed(1);
    status(`redrawn in ${ms.toFixed(0)} ms`);
  } catch (err) {
    showError(err.message + " (the view shows the last finger that could be analysed)");
    if (state.view) render(state.view); // put the controls back to the last good finger
    $("analysis").classList.add("stale");
  } finally {
    state.busy = false;
    if (state.pending) { const p = state.pending; state.pending = null; run(p.change, p.t0); }
  }
}

function render(v) {
  state.view = v;
  state.toml = v.toml;
  state.contact = v.contact ?? 0;
  const chain = phalanges(v) > 2;
  document.body.dataset.phalanges = phalanges(v);
  $("finger-toml").value = v.toml;
  renderSliders(v);
  if (chain) renderChainLimits(v); else renderLimits(v);
  renderContacts(v);
  $("drawing").innerHTML = v.sketch + (chain ? chainLegend(v) : drawingLegend(v));
  if (chain) renderChainForces(v); else renderForces(v);
  renderPlane(v);
  if (chain) renderChainNumbers(v); else renderNumbers(v.analysis);
  document.body.dataset.ready = "1";
}

// a view or a form of n phalanges carries "phalanges"; one of 2 is as it always was
function phalanges(x) { return x.phalanges || 2; }

function drawingLegend(v) {
  const item = (style, text) => `<span><i style="${style}"></i>${text}</span>`;
  const parts = [item("background:#555", "proximal phalanx (l1)"), item("background:#999", "distal phalanx (l2)")];
  if (v.transmission === "tendon") parts.push(item("border:2px dashed #808000;background:none", "pulley pitch circles"),
                                              item("background:#808000", "tendon"));
  else parts.push(item("background:#9467bd", "crank a, coupler b, output link c"));
  if (v.theta2_limits) parts.push(item("border:2px dashed #17becf;background:none", "θ2 limits"));
  parts.push(item("background:#d62728", "force pushing the object"), item("background:#1f77b4", "force pulling (< 0)"));
  if (v.contacts.some((c) => c.cylinder)) parts.push(item("background:#f2dca0", "object"));
  return `<div class="legend">${parts.join("")}</div>`;
}

// 0 where |x| is within 1e-8 of ``scale``: round-off (κ = 1.3e-16) shown as what it means (as units.clean)
function clean(x, scale = 1) {
  return x === null || x === undefined || Math.abs(x) > 1e-8 * Math.abs(scale) ? x : 0;
}

function fmt(x, digits = 4) {
  if (x === null || x === undefined) return "–";
  const [m, e] = Number(x).toPrecision(digits).split("e");
  const mant = m.includes(".") ? m.replace(/0+$/, "").replace(/\.$/, "") : m;
  return e === undefined ? mant : `${mant}e${e}`;
}

function renderSliders(v) {
  const box = $("sliders");
  const names = v.parameters.map((p) => p.name).join();
  if (box.dataset.names !== names) { // build once per set of parameters
    box.innerHTML = "";
    let group = null;
    for (const p of v.parameters) {
      if (p.group && p.group !== group) { // n phalanges: a heading per phalanges, pulleys, four-bar, springs
        group = p.group;
        const h = document.createElement("h3");
        h.className = "group";
        h.textContent = group;
        box.appendChild(h);
      }
      const row = document.createElement("div");
      row.className = "slider";
      const label = p.what ? `${escapeHtml(p.name)} <span class="what">${escapeHtml(p.what)}</span>` :
        p.name.replaceAll("_", " ");
      row.innerHTML = `<label for="s-${p.name}">${label}</label>
        <input type="range" id="s-${p.name}" name="${p.name}" step="any" data-testid="slider-${p.name}">
        <input type="number" id="n-${p.name}" name="${p.name}-value" step="any" data-testid="value-${p.name}">
        <span class="small">${p.unit}</span>`;
      box.appendChild(row);
      const range = row.querySelector("input[type=range]");
      const num = row.querySelector("input[type=number]");
      const send = (x) => {
        if (!Number.isFinite(x)) return;
        request({ set: { [p.name]: x / p.factor } });
      };
      range.addEventListener("input", () => { // to the step's digits: the finger file gets 6 mm, not 6.000000000000001 mm
        const x = +Number(range.value).toFixed(Math.max(0, -Math.floor(Math.log10(Number(range.step) || 1))) + 1);
        num.value = fmt(x, 5); send(x);
      });
      num.addEventListener("change", () => send(Number(num.value)));
    }
    box.dataset.names = names;
  }
  for (const p of v.parameters) {
    const range = $(`s-${p.name}`), num = $(`n-${p.name}`);
    const keepRange = document.activeElement === range && range.dataset.min !== undefined;
    if (!keepRange) { // a range that moves under the pointer would fight it
      const lo = Math.min(p.min, p.value), hi = Math.max(p.max, p.value);
      const step = sliderStep(p.kind, hi - lo); // the arrow keys' step: 0.1 mm, 1 deg, ...
      const snap = (x) => +x.toFixed(Math.max(0, -Math.floor(Math.log10(step))) + 1); // no float noise (0.30000000000000004)
      range.min = snap(Math.floor(lo / step) * step); range.max = snap(Math.ceil(hi / step) * step); range.step = step;
      range.dataset.min = lo;
    }
    range.value = p.value;
    if (document.activeElement !== num) num.value = fmt(p.value, 5);
  }
}

// The slider's step (its arrow keys move by it): a round value near 1/200 of the range, but never finer than a
// workshop makes a part (0.1 mm, 0.5 deg; 1 N·mm, 0.1 N·mm/rad). The number field beside it takes any value.
const FINEST_STEP = { length: 0.1, angle: 0.5, torque: 1, stiffness: 0.1 };
function sliderStep(kind, span) {
  const raw = span / 200 || 1, mag = 10 ** Math.floor(Math.log10(raw));
  const round = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  return Math.max(round, FINEST_STEP[kind] || 0);
}

function renderLimits(v) {
  $("limits-pair").hidden = false; $("limits-chain").hidden = true;
  const lim = v.theta2_limits;
  $("limited").checked = lim !== null;
  $("theta2-min").disabled = $("theta2-max").disabled = lim === null;
  if (lim !== null) {
    if (document.activeElement !== $("theta2-min")) $("theta2-min").value = fmt(lim[0], 5);
    if (document.activeElement !== $("theta2-max")) $("theta2-max").value = fmt(lim[1], 5);
  }
}

function sendLimits() {
  if (!$("limited").checked) return request({ theta2_limits: null });
  const lo = Number($("theta2-min").value || 0), hi = Number($("theta2-max").value || 90);
  request({ theta2_limits: [lo * Math.PI / 180, hi * Math.PI / 180] });
}

function renderContacts(v) {
  const sel = $("contact");
  sel.innerHTML = "";
  v.contacts.forEach((c, i) => {
    const o = document.createElement("option");
    o.value = i;
    const what = c.cylinder ? `cylinder ⌀${fmt(c.cylinder * 1e3)} mm: ` : "";
    o.textContent = c.k ? `${i}: ${what}k ${c.k.map((x) => fmt(x * 1e3)).join(", ")} mm, θ ` +
      `${c.theta.slice(1).map((x) => fmt(x * 180 / Math.PI)).join("°, ")}°` + (c.theta[0] ? ` (θ1 ${fmt(c.theta[0] * 180 / Math.PI)}°)` : "") :
      `${i}: ${what}k1 ${fmt(c.k1 * 1e3)} mm, k2 ${fmt(c.k2 * 1e3)} mm, θ2 ${fmt(c.theta2 * 180 / Math.PI)}°`;
    sel.appendChild(o);
  });
  if (!v.contacts.length) sel.innerHTML = phalanges(v) > 2 ? "<option value='0'>none: drawn with every joint at 0</option>" :
    "<option value='0'>none: drawn at θ2 = 0</option>";
  sel.value = v.contact ?? 0;
}

// a small line chart: f1 (solid) and f2 (dashed) against θ2 [deg]
function niceTicks(lo, hi, n = 6) {
  const span = hi - lo || 1, step0 = span / n, mag = 10 ** Math.floor(Math.log10(step0));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0);
  const out = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + 1e-9 * span; t += step) out.push(+t.toFixed(10));
  return out;
}

function renderForces(v) {
  const { theta2_deg: x, f1, f2 } = v.curves;
  const W = 560, H = 240, L = 52, R = 12, T = 24, B = 36;
  if (!x.length) { $("forces").innerHTML = "<p class='small'>the finger reaches no θ2</p>"; return; }
  const ys = f1.concat(f2).filter(Number.isFinite);
  let ylo = Math.min(0, ...ys), yhi = Math.max(0, ...ys);
  const pad = 0.05 * (yhi - ylo || 1); ylo -= pad; yhi += pad;
  const xlo = x[0], xhi = x[x.length - 1];
  const X = (t) => L + (t - xlo) / (xhi - xlo || 1) * (W - L - R);
  const Y = (f) => T + (yhi - f) / (yhi - ylo) * (H - T - B);
  const path = (ys_) => x.map((t, i) => `${i ? "L" : "M"}${X(t).toFixed(1)},${Y(ys_[i]).toFixed(1)}`).join("");
  let s = `<svg viewBox="0 0 ${W} ${H}" xmlns="http://www.w3.org/2000/svg" font-size="13" font-family="sans-serif">`;
  for (const t of niceTicks(xlo, xhi)) s += `<line x1="${X(t)}" x2="${X(t)}" y1="${T}" y2="${H - B}" stroke="#eee"/>` +
    `<text x="${X(t)}" y="${H - B + 14}" text-anchor="middle">${t}</text>`;
  for (const f of niceTicks(ylo, yhi, 8)) s += `<line x1="${L}" x2="${W - R}" y1="${Y(f)}" y2="${Y(f)}" stroke="#eee"/>` +
    `<text x="${L - 5}" y="${Y(f) + 4}" text-anchor="end">${f}</text>`;
  s += `<line x1="${L}" x2="${W - R}" y1="${Y(0)}" y2="${Y(0)}" stroke="#888"/>`;
  const lim = v.theta2_limits;
  if (lim) for (const a of lim) s += `<line x1="${X(a)}" x2="${X(a)}" y1="${T}" y2="${H - B}" stroke="#000" stroke-dasharray="6 3 1 3"/>`;
  const c = v.contact !== null ? v.contacts[v.contact] : null;
  if (c) s += `<line x1="${X(c.theta2 * 180 / Math.PI)}" x2="${X(c.theta2 * 180 / Math.PI)}" y1="${T}" y2="${H - B}" stroke="#d62728" stroke-dasharray="2 3"/>`;
  s += `<path id="curve-f1" d="${path(f1)}" fill="none" stroke="#d62728" stroke-width="1.8"/>`;
  s += `<path id="curve-f2" d="${path(f2)}" fill="none" stroke="#1f77b4" stroke-width="1.8" stroke-dasharray="7 4"/>`;
  s += `<text x="${(L + W - R) / 2}" y="${H - 4}" text-anchor="middle">θ2 [deg]</text>`;
  s += `<text x="12" y="${(T + H - B) / 2}" transform="rotate(-90 12 ${(T + H - B) / 2})" text-anchor="middle">force [N]</text>`;
  s += `<text x="${L}" y="14"><tspan fill="#d62728">— f1</tspan>  <tspan fill="#1f77b4">- - f2</tspan>` +
       (c ? `  at k1 ${fmt(c.k1 * 1e3)} mm, k2 ${fmt(c.k2 * 1e3)} mm` : "") + `</text></svg>`;
  $("forces").innerHTML = s;
}

function renderPlane(v) {
  const p = v.plane, cv = $("plane");
  $("plane-box").hidden = !p;
  if (!p) return; // n phalanges without a distal pair: renderChainNumbers says why
  const w = p.rows, h = p.cols; // x: θ2 rows, y: k2/l2 columns (k2 = 0 at the bottom)
  const img = new ImageData(w, h);
  const rgb = FATE_COLOURS.map((c) => [1, 3, 5].map((i) => parseInt(c.slice(i, i + 2), 16)));
  for (let i = 0; i < w; i++) for (let j = 0; j < h; j++) {
    const f = rgb[p.fate.charCodeAt(i * h + j) - 48] || rgb[0];
    const o = ((h - 1 - j) * w + i) * 4;
    img.data[o] = f[0]; img.data[o + 1] = f[1]; img.data[o + 2] = f[2]; img.data[o + 3] = 255;
  }
  const off = new OffscreenCanvas(w, h);
  off.getContext("2d").putImageData(img, 0, 0);
  const ctx = cv.getContext("2d");
  ctx.imageSmoothingEnabled = false;
  ctx.clearRect(0, 0, cv.width, cv.height);
  ctx.drawImage(off, 0, 0, cv.width, cv.height);
  const [a, b] = p.theta2_deg; // the grid's cell centres
  const d = v.analysis.design;
  const span = p.span_deg ? p.span_deg :
    d.theta2_min === null ? [-180, 180] : [d.theta2_min * 180 / Math.PI, d.theta2_max * 180 / Math.PI];
  const j = p.joint || 2; // the pair's θ2 is joint n's angle
  ctx.fillStyle = "#001f5c";
  for (const [t, k] of p.equilibrium) ctx.fillRect((t - a) / (b - a) * cv.width - 1, (1 - k) * cv.height - 1, 2, 2);
  const seen = new Set(p.fate);
  $("plane-legend").innerHTML = FATE_NAMES.map((n, i) => seen.has(String(i)) && i > 0 ?
    `<span><i style="background:${FATE_COLOURS[i]}"></i>${n}</span>` : "").join("") +
    `<span><i style="background:#001f5c"></i>equilibrium curve f${j - 1} = 0</span>` +
    `<br><span>across: θ${j} from ${fmt(span[0], 4)}° to ${fmt(span[1], 4)}°; up: k${j}/l${j} from 0 (bottom) to 1</span>`;
}

function yesno(ok, yes = "yes", no = "no") { return `<span class="${ok ? "yes" : "no"}">${ok ? yes : no}</span>`; }

function renderNumbers(a) {
  $("stability-title").textContent = "Stability"; $("stability-note").hidden = true; $("mu-line").hidden = false;
  $("warnings-title").textContent = "Warnings"; $("forces-title").textContent = "Contact forces against θ2";
  $("mu-star").textContent = a.mu_star.toFixed(4);
  const q = a.mu_star_parts;
  $("mu-parts").textContent = `stable ${q.stable.toFixed(3)}, closing-ejection ${q.closing_ejection.toFixed(3)}, ` +
    `opening-ejection ${q.opening_ejection.toFixed(3)}, never settles ${q.never_settles.toFixed(3)} ` +
    `(grid of ${a.mu_star_resolution} k2 cells)`;
  const e = a.equilibrium_curve_max;
  $("closing-ejection").innerHTML = `Free of closing-ejection: ${yesno(a.closing_ejection_free)} ` +
    `<span class="small">(max e(θ2) = ${e === null ? "none on the phalanx" : fmt(e * 1e3) + " mm"}, ` +
    `l2 = ${fmt(a.design.distal_length * 1e3)} mm)</span>`;
  $("opening-ejection").innerHTML = `Opening-ejection prevented by a lower limit ≥ 0: ${yesno(a.opening_ejection_prevented_by_limit)}`;
  const rows = a.contacts.map((c, i) => `<tr><td>${i}</td><td>${fmt(clean(c.f1, Math.abs(c.f2)))}</td><td>${fmt(clean(c.f2, Math.abs(c.f1)))}</td>` +
    `<td>${fmt(clean(c.f1_minus_f2, Math.max(Math.abs(c.f1), Math.abs(c.f2))))}</td><td>${c.kappa === null ? "–" : fmt(clean(c.kappa))}</td></tr>`).join("");
  $("contact-table").innerHTML = `<tr><th>#</th><th>f1 [N]</th><th>f2 [N]</th><th>f1 − f2 [N]</th><th>κ</th></tr>${rows}`;
  const k = a.kappa;
  $("kappa").textContent = k === null ? "κ: the default box (15) lies where the linkage cannot close" :
    (k.max === null ? "κ over the box: no situation with both forces positive" :
      `κ over the box: max ${fmt(k.max)}, min ${fmt(clean(k.min))}, mean ${fmt(k.mean)}; some force ≤ 0 in ` +
      `${(100 * k.negative_force_fraction).toFixed(1)} %; |f1/f2 − 1| ≤ ${k.tolerance} in ` +
      `${(100 * k.tolerance_band_fraction).toFixed(1)} %`);
  $("warnings").innerHTML = a.warnings.length ? a.warnings.map((w) => `<li>${escapeHtml(w)}</li>`).join("") :
    "<li class='small' style='color:inherit'>none</li>";
}

// -- the analysis view of n phalanges ------------------------------------------------------------
const CURVE_COLOURS = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
const CURVE_DASHES = ["", "7 4", "2 3", "9 3 2 3"];
const deg = (x) => x * 180 / Math.PI;
const pct = (x) => `${(100 * x).toFixed(1)} %`;

function chainLegend(v) {
  const item = (style, text) => `<span><i style="${style}"></i>${text}</span>`;
  const n = v.phalanges;
  const parts = [item("background:linear-gradient(90deg,#555,#999)", `phalanges 1 to ${n}, palm to tip`)];
  if (v.transmission === "tendon") parts.push(item("border:2px dashed #808000;background:none", "pulley pitch circles"),
                                              item("background:#808000", "tendon"));
  else parts.push(item("background:linear-gradient(90deg,#9467bd 50%,#5b3a8c 50%)",
                       "each four-bar: crank, coupler, output link"));
  if (v.joint_limits.some((x) => x)) parts.push(item("border:2px dashed #17becf;background:none", "joint limits"));
  parts.push(item("background:#1f77b4", "force pushing the object"), item("background:#d62728", "force that would pull (< 0)"));
  if (v.contacts.some((c) => c.cylinder)) parts.push(item("background:#f2dca0", "object"));
  return `<div class="legend">${parts.join("")}</div>`;
}

function renderChainLimits(v) {
  $("limits-pair").hidden = true;
  const box = $("limits-chain");
  box.hidden = false;
  const one = (j, lim) => `<li>joint ${j}: ${lim ? `${fmt(lim[0], 5)}° to ${fmt(lim[1], 5)}°` : "none"}</li>`;
  box.innerHTML = "<ul class='limits'>" + (v.joint1_limits ? one(1, v.joint1_limits) : "") +
    v.joint_limits.map((lim, i) => one(i + 2, lim)).join("") + "</ul>" +
    "<p class='small'>Edit them in the finger file below: <code>[finger] limits</code>, one [min, max] per joint " +
    "2..n ([] for none).</p>";
}

// every phalanx force against joint n's angle, the other joints held at the contact's angles
function renderChainForces(v) {
  const { theta_deg: x, forces: F, joint } = v.curves;
  const n = F.length;
  $("forces-title").textContent = `Contact forces against θ${joint} (the other joints at the contact's angles)`;
  const c = v.contact !== null ? v.contacts[v.contact] : null;
  const note = c ? `at k ${c.k.map((k) => fmt(k * 1e3)).join(", ")} mm` : "";
  const W = 560, L = 52, R = 12, B = 36, entry = 60;
  const perRow = Math.floor((W - L - R) / entry);
  const noteOwnRow = note && (n % perRow) * entry + 7 * note.length > W - L - R;
  const rows = Math.ceil(n / perRow) + (noteOwnRow ? 1 : 0);
  const T = 10 + 18 * rows, H = 216 + T;
  const ys = F.flat().filter(Number.isFinite);
  if (!ys.length) { $("forces").innerHTML = "<p class='small'>no four-bar closes over this range</p>"; return; }
  let ylo = Math.min(0, ...ys), yhi = Math.max(0, ...ys);
  const pad = 0.05 * (yhi - ylo || 1); ylo -= pad; yhi += pad;
  const xlo = x[0], xhi = x[x.length - 1];
  const X = (t) => L + (t - xlo) / (xhi - xlo || 1) * (W - L - R);
  const Y = (f) => T + (yhi - f) / (yhi - ylo) * (H - T - B);
  const path = (fs) => { // a gap where a four-bar does not close (null)
    let d = "", up = true;
    fs.forEach((f, i) => {
      if (!Number.isFinite(f)) { up = true; return; }
      d += `${up ? "M" : "L"}${X(x[i]).toFixed(1)},${Y(f).toFixed(1)}`; up = false;
    });
    return d;
  };
  let s = `<svg viewBox="0 0 ${W} ${H}" xmlns="http://www.w3.org/2000/svg" font-size="13" font-family="sans-serif" data-testid="forces-svg">`;
  for (const t of niceTicks(xlo, xhi)) s += `<line x1="${X(t)}" x2="${X(t)}" y1="${T}" y2="${H - B}" stroke="#eee"/>` +
    `<text x="${X(t)}" y="${H - B + 14}" text-anchor="middle">${t}</text>`;
  for (const f of niceTicks(ylo, yhi, 8)) s += `<line x1="${L}" x2="${W - R}" y1="${Y(f)}" y2="${Y(f)}" stroke="#eee"/>` +
    `<text x="${L - 5}" y="${Y(f) + 4}" text-anchor="end">${f}</text>`;
  s += `<line x1="${L}" x2="${W - R}" y1="${Y(0)}" y2="${Y(0)}" stroke="#888"/>`;
  const lim = v.joint_limits[joint - 2];
  if (lim) for (const a of lim) s += `<line x1="${X(a)}" x2="${X(a)}" y1="${T}" y2="${H - B}" stroke="#000" stroke-dasharray="6 3 1 3"/>`;
  const at = c ? deg(c.theta[joint - 1]) : null;
  const inside = at !== null && at >= xlo - 1e-9 && at <= xhi + 1e-9;
  if (inside) s += `<line x1="${X(at)}" x2="${X(at)}" y1="${T}" y2="${H - B}" stroke="#555" stroke-dasharray="2 3"/>`;
  F.forEach((fs, i) => {
    const col = CURVE_COLOURS[i % CURVE_COLOURS.length], dash = CURVE_DASHES[i % CURVE_DASHES.length];
    s += `<path id="curve-f${i + 1}" class="force-curve" d="${path(fs)}" fill="none" stroke="${col}" stroke-width="1.8"` +
      (dash ? ` stroke-dasharray="${dash}"` : "") + "/>";
  });
  if (inside) v.analysis.contacts[v.contact].forces.forEach((f, i) => { // the contact's own forces, on the curves
    s += `<circle class="contact-force" cx="${X(at).toFixed(1)}" cy="${Y(f).toFixed(1)}" r="3.2" fill="${CURVE_COLOURS[i % CURVE_COLOURS.length]}"/>`;
  });
  F.forEach((_, i) => { // the legend: a line sample and the name of each force, above the plot
    const col = CURVE_COLOURS[i % CURVE_COLOURS.length], dash = CURVE_DASHES[i % CURVE_DASHES.length];
    const lx = L + (i % perRow) * entry, ly = 14 + 18 * Math.floor(i / perRow);
    s += `<line x1="${lx}" x2="${lx + 24}" y1="${ly - 4}" y2="${ly - 4}" stroke="${col}" stroke-width="1.8"` +
      (dash ? ` stroke-dasharray="${dash}"` : "") + `/><text x="${lx + 28}" y="${ly}" fill="${col}">f${i + 1}</text>`;
  });
  if (note) {
    const nx = noteOwnRow ? L : L + (n % perRow) * entry, ny = 14 + 18 * (rows - 1);
    s += `<text x="${nx}" y="${ny}" fill="#444">${note}</text>`;
  }
  s += `<text x="${(L + W - R) / 2}" y="${H - 4}" text-anchor="middle">θ${joint} [deg]</text>`;
  s += `<text x="12" y="${(T + H - B) / 2}" transform="rotate(-90 12 ${(T + H - B) / 2})" text-anchor="middle">force [N]</text></svg>`;
  $("forces").innerHTML = s;
}

function renderChainNumbers(v) {
  const a = v.analysis, n = v.phalanges, dp = a.distal_pair, p = v.plane;
  $("stability-title").textContent = "Stability of the distal pair";
  const note = $("stability-note");
  note.hidden = false;
  $("mu-line").hidden = !p;
  if (!p) {
    note.textContent = `No μ* and no grasp-state plane for this finger: ${v.stability_why_not}. (The paper's ` +
      `stability needs one degree of freedom once the proximal contacts are lost.)`;
    $("mu-star").textContent = "–";
    for (const id of ["mu-parts", "closing-ejection", "opening-ejection"]) $(id).textContent = "";
  } else {
    note.textContent = `phalanges ${n - 1} and ${n} about joint ${n}, ${p.held} held in place by its contacts, the ` +
      `object on phalanx ${n} only`;
    $("mu-star").textContent = dp.mu_star.toFixed(4);
    const q = dp.mu_star_parts;
    $("mu-parts").textContent = `stable ${q.stable.toFixed(3)}, closing-ejection ${q.closing_ejection.toFixed(3)}, ` +
      `opening-ejection ${q.opening_ejection.toFixed(3)}, never settles ${q.never_settles.toFixed(3)} ` +
      `(grid of ${p.cols} k${n} cells)`;
    const e = dp.equilibrium_curve_max;
    $("closing-ejection").innerHTML = `Free of closing-ejection: ${yesno(dp.closing_ejection_free)} ` +
      `<span class="small">(max e(θ${n}) = ${e === null ? "none on the phalanx" : fmt(e * 1e3) + " mm"}, ` +
      `l${n} = ${fmt(dp.distal_length * 1e3)} mm)</span>`;
    $("opening-ejection").innerHTML = `Opening-ejection prevented by a lower limit of joint ${n} ≥ 0: ` +
      yesno(dp.opening_ejection_prevented_by_limit);
  }
  const heads = Array.from({ length: n }, (_, i) => `<th>f${i + 1} [N]</th>`).join("");
  const rows = a.contacts.map((c, i) => `<tr><td>${i}</td>${c.forces.map((f) => `<td class="${f > 0 ? "" : "no"}">${fmt(f)}</td>`).join("")}` +
    `<td>${fmt(clean(c.isotropy_error, Math.max(...c.forces.map(Math.abs))))}</td><td>${c.kappa === null ? "–" : fmt(clean(c.kappa))}</td></tr>`).join("");
  $("contact-table").innerHTML = `<tr><th>#</th>${heads}<th>max f − min f [N]</th><th>κ</th></tr>${rows}`;
  const b = a.box;
  $("kappa").textContent = !b ? "κ: no box" :
    `κ box, ${b.points} situations${b.method ? " (a scrambled Sobol sample)" : ""}: every force > 0 in ` +
    `${pct(b.all_positive)}; force ≤ 0 ` + b.loses_contact.map((x, i) => `on phalanx ${i + 1} in ${pct(x)}`).join(", ") +
    "; " + (b.kappa_max === null ? "no situation with every force > 0" :
      `κ max ${fmt(b.kappa_max)}, mean ${fmt(b.kappa_mean)} where every force > 0`) +
    (b.closes < 1 ? `; every four-bar closes in ${pct(b.closes)}` : "");
  $("warnings-title").textContent = `Warnings, and what is not covered for ${n} phalanges`;
  $("warnings").innerHTML = a.warnings.map((w) => `<li>${escapeHtml(w)}</li>`).join("") +
    a.not_covered.map((w) => `<li class="small" style="color:inherit">not covered: ${escapeHtml(w)}</li>`).join("");
}

function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
}

// -- downloads: the server makes every file with the library, as the CLI does ----------------------
const EXT = { toml: "toml", mjcf: "xml", svg: "svg", dxf: "dxf", pdf: "pdf", parts: "zip" };
async function download(format, toml, base) {
  const btn = document.activeElement && document.activeElement.tagName === "BUTTON" ? document.activeElement : null;
  const label = btn ? btn.textContent : "";
  if (btn && format === "parts") { btn.disabled = true; btn.textContent = "building the 3D parts…"; }  // seconds
  try {
    const r = await fetch("/api/export", { method: "POST", headers: { "content-type": "application/json" },
                                           body: JSON.stringify({ toml, format, name: $("file-name").textContent }) });
    if (!r.ok) { const e = await r.json().catch(() => ({})); throw new Error(e.error || r.statusText); }
    const name = format === "pdf" ? `${base}_report.pdf` : format === "parts" ? `${base}_parts.zip`
      : `${base}.${EXT[format]}`;
    const url = URL.createObjectURL(await r.blob());
    const a = document.createElement("a");
    a.href = url; a.download = name; document.body.appendChild(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  } catch (err) { showError(err.message); }
  finally { if (btn && format === "parts") { btn.disabled = false; btn.textContent = label; } }
}

// -- the design view -----------------------------------------------------------------------------
const UNIT_TEXT = { length: "mm", angle: "deg", torque: "N*mm", stiffness: "N*mm/rad", ratio: "" };

const tidy = (x) => Number(Number(x).toPrecision(12)); // 29.999999999999996 → 30
function q(value, kind) { return kind === "ratio" ? String(tidy(value)) : `"${tidy(value)} ${UNIT_TEXT[kind]}"`; }

function renderForm(f) {
  if (phalanges(f) > 2) return renderChainForm(f);
  showPairForm(true);
  state.form = f;
  $("req-transmission").textContent = f.transmission + (f.transmission === "linkage" ? ` (${f.assembly_mode} assembly)` : "");
  const rows = f.parameters.map((p, i) => {
    const unit = p.unit || "";
    let cells;
    if (p.mode === "catalogue") cells = `<td colspan="3">catalogue ${escapeHtml(p.catalogue)}: ${p.parts} parts from ${fmt(p.min)} to ${fmt(p.max)} ${unit}</td>`;
    else if (p.mode === "tie") cells = `<td colspan="3">${p.times} × ${escapeHtml(p.other)}</td>`;
    else cells = `<td><select data-i="${i}" class="mode"><option value="fixed">fixed</option><option value="free">free</option></select></td>` +
      `<td><input type="number" step="any" data-i="${i}" class="a" data-testid="req-${p.name}-a"></td>` +
      `<td><input type="number" step="any" data-i="${i}" class="b" data-testid="req-${p.name}-b"></td>`;
    return `<tr><td>${p.name.replaceAll("_", " ")}</td>${cells}<td class="small">${unit}</td></tr>`;
  }).join("");
  $("req-parameters").innerHTML = `<tr><th>parameter</th><th></th><th>value / min</th><th>max</th><th></th></tr>${rows}`;
  for (const [i, p] of f.parameters.entries()) {
    if (p.mode !== "fixed" && p.mode !== "free") continue;
    const row = $("req-parameters").querySelectorAll("tr")[i + 1];
    const mode = row.querySelector(".mode"), a = row.querySelector(".a"), b = row.querySelector(".b");
    const show = () => { b.disabled = mode.value === "fixed"; };
    mode.value = p.mode; a.value = fmt(p.mode === "fixed" ? p.value : p.min, 6); b.value = p.mode === "free" ? fmt(p.max, 6) : "";
    mode.addEventListener("change", () => {
      if (mode.value === "free" && !b.value) { const x = Number(a.value); a.value = fmt(x / 2, 6); b.value = fmt(2 * x, 6); }
      if (mode.value === "fixed" && b.value) a.value = fmt((Number(a.value) + Number(b.value)) / 2, 6);
      show(); formChanged();
    });
    a.addEventListener("change", formChanged); b.addEventListener("change", formChanged);
    show();
  }
  renderTargets(f);
  $("req-limited").checked = f.theta2_limits !== null;
  $("req-theta2-min").value = f.theta2_limits ? fmt(f.theta2_limits[0], 6) : 0;
  $("req-theta2-max").value = f.theta2_limits ? fmt(f.theta2_limits[1], 6) : 90;
  $("req-has-palm").checked = f.palm !== null;
  $("req-palm").value = f.palm ?? 0;
  $("req-force-min").value = f.forces.min ?? "";
  $("req-force-max").value = f.forces.max ?? "";
  $("req-cef").checked = f.stability.closing_ejection_free;
  $("req-mu").value = f.stability.min_mu_star ?? "";
  $("req-objective").value = f.objective;
  $("req-toml").value = formToml();
}

function renderTargets(f) {
  const rows = f.targets.map((t, i) => t.type === "cylinder" ?
    `<tr><td>cylinder</td><td>⌀ <input type="number" step="any" data-k="diameter" data-i="${i}" value="${fmt(t.diameter, 6)}"> mm</td>` +
    `<td>x <input type="number" step="any" data-k="x" data-i="${i}" value="${fmt(t.x, 6)}"> mm</td>` +
    `<td>y <input type="number" step="any" data-k="y" data-i="${i}" value="${fmt(t.y, 6)}"> mm</td>` :
    `<tr><td>contact</td><td>k1 <input type="number" step="any" data-k="k1" data-i="${i}" value="${fmt(t.k1, 6)}"> mm</td>` +
    `<td>k2 <input type="number" step="any" data-k="k2" data-i="${i}" value="${fmt(t.k2, 6)}"> mm</td>` +
    `<td>θ2 <input type="number" step="any" data-k="theta2" data-i="${i}" value="${fmt(t.theta2, 6)}"> deg</td>`)
    .map((r, i) => r + `<td><button data-remove="${i}" title="remove">×</button></td></tr>`).join("");
  $("req-targets").innerHTML = rows || "<tr><td class='small'>no target: add one</td></tr>";
  for (const inp of $("req-targets").querySelectorAll("input")) inp.addEventListener("change", () => {
    f.targets[inp.dataset.i][inp.dataset.k] = Number(inp.value); formChanged();
  });
  for (const btn of $("req-targets").querySelectorAll("button[data-remove]")) btn.addEventListener("click", () => {
    f.targets.splice(Number(btn.dataset.remove), 1); renderTargets(f); formChanged();
  });
}

function readForm() {
  if (phalanges(state.form) > 2) return readChainForm();
  const f = state.form;
  for (const [i, p] of f.parameters.entries()) {
    if (p.mode !== "fixed" && p.mode !== "free") continue;
    const row = $("req-parameters").querySelectorAll("tr")[i + 1];
    p.mode = row.querySelector(".mode").value;
    const a = Number(row.querySelector(".a").value), b = Number(row.querySelector(".b").value);
    if (p.mode === "fixed") p.value = a; else { p.min = a; p.max = b; }
  }
  f.theta2_limits = $("req-limited").checked ? [Number($("req-theta2-min").value), Number($("req-theta2-max").value)] : null;
  f.palm = $("req-has-palm").checked ? Number($("req-palm").value) : null;
  const num = (id) => $(id).value === "" ? null : Number($(id).value);
  f.forces = { min: num("req-force-min"), max: num("req-force-max") };
  f.stability = { closing_ejection_free: $("req-cef").checked, min_mu_star: num("req-mu") };
  f.objective = $("req-objective").value;
  return f;
}

// The form as a requirements file; the server reads it with the library's reader, which checks every field.
function formToml() {
  if (phalanges(state.form) > 2) return chainToml(readChainForm());
  const f = readForm();
  const L = ["# written by synth studio", "[transmission]", `type = "${f.transmission}"`];
  if (f.transmission === "linkage") L.push(`assembly_mode = "${f.assembly_mode}"`);
  L.push("", "[parameters]");
  for (const p of f.parameters) {
    if (p.mode === "fixed") L.push(`${p.name} = ${q(p.value, p.kind)}`);
    else if (p.mode === "free") L.push(`${p.name} = { min = ${q(p.min, p.kind)}, max = ${q(p.max, p.kind)} }`);
    else if (p.mode === "catalogue") L.push(`${p.name} = { catalogue = "${p.catalogue}", min = ${q(p.min, p.kind)}, max = ${q(p.max, p.kind)} }`);
    else if (p.mode === "tie") L.push(`${p.name} = { same_as = "${p.other}", times = ${p.times} }`);
  }
  const b = f.build || {};
  const build = [["precision", b.precision, "length"], ["angle_precision", b.angle_precision, "angle"],
                 ["clearance", b.clearance, "length"], ["min_transmission_angle", b.min_transmission_angle, "angle"]]
    .filter(([, v]) => v !== null && v !== undefined).map(([k, v, kind]) => `${k} = ${q(v, kind)}`);
  if (build.length) L.push("", "[build]", ...build);
  if (f.theta2_limits) L.push("", "[finger]", `theta2_min = ${q(f.theta2_limits[0], "angle")}`, `theta2_max = ${q(f.theta2_limits[1], "angle")}`);
  if (f.palm !== null) L.push("", "[palm]", `height = ${q(f.palm, "length")}`);
  for (const t of f.targets) {
    L.push("", "[[targets]]");
    if (t.type === "cylinder") L.push(`diameter = ${q(t.diameter, "length")}`, `center = [${q(t.x, "length")}, ${q(t.y, "length")}]`);
    else L.push(`k1 = ${q(t.k1, "length")}`, `k2 = ${q(t.k2, "length")}`, `theta2 = ${q(t.theta2, "angle")}`);
  }
  if (f.forces.min !== null || f.forces.max !== null) {
    L.push("", "[forces]");
    if (f.forces.min !== null) L.push(`min = "${tidy(f.forces.min)} N"`);
    if (f.forces.max !== null) L.push(`max = "${tidy(f.forces.max)} N"`);
  }
  L.push("", "[stability]", `closing_ejection_free = ${f.stability.closing_ejection_free}`);
  if (f.stability.min_mu_star !== null) L.push(`min_mu_star = ${f.stability.min_mu_star}`);
  L.push("", "[objective]", `type = "${f.objective}"`);
  if (f.solver && (f.solver.starts !== 8 || f.solver.grid !== 61)) L.push("", "[solver]", `starts = ${f.solver.starts}`, `grid = ${f.solver.grid}`);
  L.push("");
  return L.join("\n");
}

// -- the form of n phalanges: the parameters by index, a list per [parameters] key ----------------
const STAGE_KEYS = ["crank_length", "coupler_length", "output_length", "output_angle"];
const OBJECTIVES = { // [objective] type: what it asks, for 2 and for n phalanges
  2: null, // the page's own options
  n: [["best_isotropy", "best isotropy: least max f − min f over the targets"],
      ["isotropy", "isotropy: every force equal at every target"]],
};

function showPairForm(pair) {
  for (const e of document.querySelectorAll("#design .pair-only")) e.hidden = !pair;
  for (const e of document.querySelectorAll("#design .chain-only")) e.hidden = pair;
  const sel = $("req-objective");
  if (OBJECTIVES[2] === null) OBJECTIVES[2] = sel.innerHTML;
  sel.innerHTML = pair ? OBJECTIVES[2] : OBJECTIVES.n.map(([v, t]) => `<option value="${v}">${t}</option>`).join("");
}

function renderChainForm(f) {
  showPairForm(false);
  state.form = f;
  $("req-transmission").textContent = `${f.transmission}, ${f.phalanges} phalanges` +
    (f.assembly_mode ? ` (assembly mode of each four-bar: ${f.assembly_mode.join(", ")})` : "");
  let group = null;
  const rows = f.parameters.map((p, i) => {
    let head = "";
    if (p.group !== group) { group = p.group; head = `<tr class="group"><th colspan="6">${escapeHtml(group)}</th></tr>`; }
    const unit = p.unit || "";
    let cells;
    if (p.mode === "catalogue") cells = `<td colspan="4">catalogue ${escapeHtml(p.catalogue)}: ${p.parts} parts from ${fmt(p.min)} to ${fmt(p.max)} ${unit}</td>`;
    else if (p.mode === "step") cells = `<td colspan="4">${p.parts} values from ${fmt(p.min)} to ${fmt(p.max)} ${unit} in steps of ${escapeHtml(p.step)}</td>`;
    else if (p.mode === "tie") cells = `<td colspan="4">${p.times} × ${escapeHtml(p.other)}</td>`;
    else cells = (p.fixed_only ? `<td class="small">fixed</td>` :
      `<td><select class="mode"><option value="fixed">fixed</option><option value="free">free</option></select></td>`) +
      `<td><input type="number" step="any" class="a" data-testid="req-${p.name}-a"></td>` +
      `<td><input type="number" step="any" class="b" data-testid="req-${p.name}-b"></td>` +
      `<td><input type="number" step="any" class="start" placeholder="none" data-testid="req-${p.name}-start"></td>`;
    return head + `<tr data-i="${i}"><td>${escapeHtml(p.name)}<br><span class="small">${escapeHtml(p.what)}</span></td>` +
      `${cells}<td class="small">${unit}</td></tr>`;
  }).join("");
  $("req-parameters").innerHTML = `<tr><th>parameter</th><th></th><th>value / min</th><th>max</th><th>start</th><th></th></tr>${rows}`;
  for (const [i, p] of f.parameters.entries()) {
    if (p.mode !== "fixed" && p.mode !== "free") continue;
    const row = $("req-parameters").querySelector(`tr[data-i="${i}"]`);
    const mode = row.querySelector(".mode"), a = row.querySelector(".a"), b = row.querySelector(".b"),
      st = row.querySelector(".start");
    const show = () => { b.disabled = st.disabled = !mode || mode.value === "fixed"; };
    if (mode) mode.value = p.mode;
    a.value = fmt(p.mode === "fixed" ? p.value : p.min, 6);
    b.value = p.mode === "free" ? fmt(p.max, 6) : "";
    st.value = p.mode === "free" && p.start !== null ? fmt(p.start, 6) : "";
    if (mode) mode.addEventListener("change", () => {
      if (mode.value === "free" && !b.value) { const x = Number(a.value); a.value = fmt(x / 2, 6); b.value = fmt(2 * x, 6); st.value = fmt(x, 6); }
      if (mode.value === "fixed" && b.value) {
        a.value = st.value !== "" ? st.value : fmt((Number(a.value) + Number(b.value)) / 2, 6); b.value = st.value = "";
      }
      show(); formChanged();
    });
    for (const x of [a, b, st]) x.addEventListener("change", formChanged);
    show();
  }
  renderChainTargets(f);
  const lims = (f.base_limits ? [[1, f.base_limits]] : []).concat(f.limits.map((x, i) => [i + 2, x]));
  $("req-limits").innerHTML = lims.map(([j, x]) => `<tr data-joint="${j}"><td>joint ${j}</td>` +
    `<td><label><input type="checkbox" class="on"${x ? " checked" : ""}> limited</label></td>` +
    `<td>min <input type="number" step="any" class="lo" value="${fmt(x ? x[0] : 0, 6)}"> deg</td>` +
    `<td>max <input type="number" step="any" class="hi" value="${fmt(x ? x[1] : 90, 6)}"> deg</td></tr>`).join("");
  for (const x of $("req-limits").querySelectorAll("input")) x.addEventListener("change", formChanged);
  $("req-force-min").value = f.forces.min ?? "";
  $("req-force-max").value = f.forces.max ?? "";
  $("req-objective").value = f.objective;
  $("req-toml").value = formToml();
}

function renderChainTargets(f) {
  const inputs = (t, i, key, from, unit) => t[key].slice(from).map((x, j) =>
    `<input type="number" step="any" class="narrow" data-k="${key}" data-j="${j + from}" data-i="${i}" ` +
    `title="${key === "k" ? "k" + (j + from + 1) : "θ" + (j + from + 1)}" value="${fmt(x, 6)}">`).join(" ") + ` ${unit}`;
  const rows = f.targets.map((t, i) => (t.type === "cylinder" ?
    `<tr><td>cylinder</td><td>⌀ <input type="number" step="any" data-k="diameter" data-i="${i}" value="${fmt(t.diameter, 6)}"> mm</td>` +
    `<td>x <input type="number" step="any" data-k="x" data-i="${i}" value="${fmt(t.x, 6)}"> mm ` +
    `y <input type="number" step="any" data-k="y" data-i="${i}" value="${fmt(t.y, 6)}"> mm</td>` :
    `<tr><td>contact</td><td>k ${inputs(t, i, "k", 0, "mm")}</td>` +
    `<td>θ ${inputs(t, i, "theta", t.theta[0] ? 0 : 1, "deg")}</td>`) +
    `<td><button data-remove="${i}" title="remove">×</button></td></tr>`).join("");
  $("req-targets").innerHTML = rows || "<tr><td class='small'>no target: add one</td></tr>";
  for (const inp of $("req-targets").querySelectorAll("input")) inp.addEventListener("change", () => {
    const t = f.targets[inp.dataset.i];
    if (inp.dataset.j !== undefined) t[inp.dataset.k][Number(inp.dataset.j)] = Number(inp.value);
    else t[inp.dataset.k] = Number(inp.value);
    formChanged();
  });
  for (const btn of $("req-targets").querySelectorAll("button[data-remove]")) btn.addEventListener("click", () => {
    f.targets.splice(Number(btn.dataset.remove), 1); renderChainTargets(f); formChanged();
  });
}

function newChainContact(f) { // mid-phalanx on each phalanx (of the fixed length, or the middle of its bounds), 30° at each joint
  const length = (i) => { const p = f.parameters.find((q) => q.name === `lengths[${i}]`);
    return p.mode === "fixed" ? p.value : (p.min + p.max) / 2; };
  return { type: "contact", k: Array.from({ length: f.phalanges }, (_, i) => tidy(length(i) / 2)),
           theta: [0].concat(Array(f.phalanges - 1).fill(30)) };
}

function readChainForm() {
  const f = state.form;
  for (const [i, p] of f.parameters.entries()) {
    if (p.mode !== "fixed" && p.mode !== "free") continue;
    const row = $("req-parameters").querySelector(`tr[data-i="${i}"]`);
    const mode = row.querySelector(".mode");
    p.mode = mode ? mode.value : "fixed";
    const a = Number(row.querySelector(".a").value), b = Number(row.querySelector(".b").value),
      st = row.querySelector(".start").value;
    if (p.mode === "fixed") p.value = a; else { p.min = a; p.max = b; p.start = st === "" ? null : Number(st); }
  }
  const lims = [...$("req-limits").querySelectorAll("tr")].map((r) => [Number(r.dataset.joint),
    r.querySelector(".on").checked ? [Number(r.querySelector(".lo").value), Number(r.querySelector(".hi").value)] : null]);
  f.base_limits = (lims.find(([j]) => j === 1) || [1, null])[1];
  f.limits = lims.filter(([j]) => j > 1).map(([, x]) => x);
  const num = (id) => $(id).value === "" ? null : Number($(id).value);
  f.forces = { min: num("req-force-min"), max: num("req-force-max") };
  f.objective = $("req-objective").value;
  return f;
}

// An n-phalanx requirements file ([parameters] lists, [[transmission.stages]], [finger] limits, [[targets]] k and
// theta): the server reads it with the library's reader, which checks every field.
function chainToml(f) {
  const n = f.phalanges, by = Object.fromEntries(f.parameters.map((p) => [p.name, p]));
  const spec = (p) => {
    if (p.mode === "fixed") return q(p.value, p.kind);
    if (p.mode === "free") return `{ min = ${q(p.min, p.kind)}, max = ${q(p.max, p.kind)}` +
      (p.start !== null && p.start !== undefined ? `, start = ${q(p.start, p.kind)}` : "") + " }";
    if (p.mode === "catalogue") return `{ catalogue = "${p.catalogue}", min = ${q(p.min, p.kind)}, max = ${q(p.max, p.kind)} }`;
    if (p.mode === "step") return `{ min = ${q(p.min, p.kind)}, max = ${q(p.max, p.kind)}, step = "${p.step}" }`;
    return `{ same_as = "${p.other}", times = ${p.times} }`;
  };
  const list = (names) => `[${names.map((m) => spec(by[m])).join(", ")}]`;
  const idx = (key, m, from = 0) => Array.from({ length: m }, (_, i) => `${key}[${i + from}]`);
  const L = ["# written by synth studio", "[transmission]", `type = "${f.transmission}"`];
  if (f.transmission === "linkage") for (let i = 0; i < n - 1; i++) {
    L.push("", "[[transmission.stages]]", ...STAGE_KEYS.map((k) => `${k} = ${spec(by[`stages[${i}].${k}`])}`),
           `assembly_mode = "${f.assembly_mode[i]}"`);
  }
  L.push("", "[parameters]", `lengths = ${list(idx("lengths", n))}`);
  if (f.transmission === "tendon") L.push(`pulley_radii = ${list(idx("pulley_radii", n))}`);
  const base = by["joint1.spring_stiffness"].value !== 0 || by["joint1.spring_neutral_angle"].value !== 0;
  const springs = (key) => list((base ? [`joint1.${key}`] : []).concat(idx(key, n - 1)));
  L.push(`spring_stiffness = ${springs("spring_stiffness")}`, `spring_neutral_angle = ${springs("spring_neutral_angle")}`,
         `actuation_torque = ${spec(by.actuation_torque)}`);
  const lims = (f.base_limits ? [f.base_limits] : []).concat(f.limits);
  if (lims.some((x) => x)) L.push("", "[finger]", "limits = [" + lims.map((x) => x ?
    `[${q(x[0], "angle")}, ${q(x[1], "angle")}]` : "[]").join(", ") + "]");
  for (const t of f.targets) {
    L.push("", "[[targets]]");
    if (t.type === "cylinder") L.push(`diameter = ${q(t.diameter, "length")}`, `center = [${q(t.x, "length")}, ${q(t.y, "length")}]`);
    else L.push(`k = [${t.k.map((x) => q(x, "length")).join(", ")}]`,
                `theta = [${(t.theta[0] || base ? t.theta : t.theta.slice(1)).map((x) => q(x, "angle")).join(", ")}]`);
  }
  if (f.forces.min !== null || f.forces.max !== null) {
    L.push("", "[forces]");
    if (f.forces.min !== null) L.push(`min = "${tidy(f.forces.min)} N"`);
    if (f.forces.max !== null) L.push(`max = "${tidy(f.forces.max)} N"`);
  }
  L.push("", "[objective]", `type = "${f.objective}"`, "");
  return L.join("\n");
}

function formChanged() { $("req-toml").value = formToml(); }

async function loadForm(toml) {
  try { renderForm(await post("/api/requirements", { toml })); showError(""); } catch (err) { showError(err.message); }
  document.body.dataset.forms = Number(document.body.dataset.forms || 0) + 1; // each answer, for tests to wait on
}

async function startDesign() {
  showError("");
  $("design-result").innerHTML = "";
  document.querySelector('.downloads[data-for="design"]').hidden = true;
  try {
    const job = await post("/api/jobs", { toml: $("req-toml").value });
    state.job = job.id;
    $("design-button").disabled = true; $("stop-button").disabled = false;
    poll(job.id);
  } catch (err) { $("design-progress").innerHTML = ""; showError(err.message); }
}

async function poll(id) {
  if (state.job !== id) return;
  let j;
  try { j = await (await fetch(`/api/jobs/${id}`)).json(); } catch (err) { showError(err.message); return; }
  const pr = j.progress ? ` <progress max="${j.progress.total}" value="${j.progress.done}"></progress> ` +
    `${j.progress.done}/${j.progress.total} exact μ* values for the μ* surrogate` : "";
  $("design-progress").innerHTML = `<p>${j.state === "running" || j.state === "queued" ? j.state + " for" : j.state + " in"} ${j.elapsed_s.toFixed(1)} s${pr}</p>`;
  if (j.state === "queued" || j.state === "running") { setTimeout(() => poll(id), 200); return; }
  $("design-button").disabled = false; $("stop-button").disabled = true;
  state.job = null;
  if (j.state === "done") showResult(j.result, j.toml);
  else if (j.state === "stopped") $("design-progress").innerHTML = `<p>stopped after ${j.elapsed_s.toFixed(1)} s</p>`;
  else { $("design-progress").innerHTML = ""; showError(j.error || `the synthesis was ${j.state}`); }
}

const SHOW = { m: [1e3, "mm"], rad: [180 / Math.PI, "deg"], "N*m": [1e3, "N·mm"], "N*m/rad": [1e3, "N·mm/rad"] };
function shown(x, unit) { // a value of the JSON (SI) in the units the page shows
  if (x === undefined || x === null) return "";
  const [k, u] = SHOW[unit] || [1, unit || ""];
  return `${fmt(x * k)} ${u}`;
}

function showResult(r, toml) {
  state.designToml = toml;
  const inexact = r.isotropy && r.isotropy.exact === false;
  const head = r.success ? `<p class="yes" data-testid="verdict">A verified design: it meets every hard requirement.</p>` +
    (inexact ? `<p class="warn">f1 = f2 is not met exactly: max |f1 − f2| = ${fmt(r.verification.isotropy_error)} N is the best achievable.</p>` : "") :
    `<p class="no" data-testid="verdict">No design: ${escapeHtml(r.message)}</p>`;
  const reqs = Object.entries(r.requirements).map(([name, c]) => `<tr><td>${name}</td><td>${c.met ? "<span class='yes'>met</span>" :
    (c.hard === false ? "not met (soft)" : "<span class='no'>NOT met</span>")}</td>` +
    `<td>${shown(c.value, c.unit)}</td><td>${c.comparison || ""} ${shown(c.required, c.unit)}</td></tr>`).join("");
  const chain = state.form && phalanges(state.form) > 2;
  const d = chain ? (r.design ? chainDesignText(r.design) : "") : r.design ? Object.entries(r.design).filter(([k, v]) => typeof v === "number")
    .map(([k, v]) => `${k.replaceAll("_", " ")} = ${fmt(k.includes("angle") || k.startsWith("theta2") ? v * 180 / Math.PI :
      k.includes("stiffness") || k.includes("torque") ? v * 1e3 : k.includes("ratio") ? v : v * 1e3)} ` +
      (k.includes("angle") || k.startsWith("theta2") ? "deg" : k.includes("stiffness") ? "N·mm/rad" : k.includes("torque") ? "N·mm" : k.includes("ratio") ? "" : "mm"))
    .join("; ") : "";
  const iso = r.isotropy && !r.isotropy.exact ? `<p class="small">isotropy: ${escapeHtml(r.isotropy.reason)}; chosen: ${escapeHtml(r.isotropy.fallback)}</p>` : "";
  $("design-result").innerHTML = head + iso +
    `<p class="small">solver ${escapeHtml(r.solver)}: ${escapeHtml(r.status)}, ${r.iterations} iterations, ${(1e3 * r.wall_time_s).toFixed(0)} ms; ` +
    (chain ? `verified max f − min f over the targets = ${fmt(r.verification.isotropy_error)} N</p>` :
      `verified max |f1 − f2| = ${fmt(r.verification.isotropy_error)} N, μ* = ${fmt(r.verification.mu_star)}</p>`) +
    `<table data-testid="requirements-table"><tr><th>requirement</th><th></th><th>value</th><th>required</th></tr>${reqs}</table>` +
    (d ? `<p class="small" data-testid="design-values">${d}</p>` : "") +
    `<div id="design-warnings">${(r.warnings || []).length ? "<p class='small'>The analysis of this design warns:</p><ul>" +
      r.warnings.map((w) => `<li>${escapeHtml(w)}</li>`).join("") + "</ul>" : ""}</div>`;
  document.querySelector('.downloads[data-for="design"]').hidden = !toml;
}

function chainDesignText(d) { // an n-phalanx design (SI lists) in the page's units
  const mm = (xs) => xs.map((x) => fmt(x * 1e3)).join(", ");
  const parts = [`lengths ${mm(d.lengths)} mm`];
  if (d.transmission === "tendon") parts.push(`pulley radii ${mm(d.pulley_radii)} mm`);
  else d.stages.forEach((s, i) => parts.push(`four-bar driving joint ${i + 2}: crank ${fmt(s.crank_length * 1e3)}, ` +
    `coupler ${fmt(s.coupler_length * 1e3)}, output link ${fmt(s.output_length * 1e3)} mm, ψ ${fmt(deg(s.output_angle))}°, ${s.assembly_mode}`));
  if (d.spring_stiffness.some((x) => x)) parts.push(`springs ${d.spring_stiffness.map((x) => fmt(x * 1e3)).join(", ")} ` +
    `N·mm/rad at joints 2 to ${d.phalanges}`);
  parts.push(`Ta = ${fmt(d.actuation_torque * 1e3)} N·mm`);
  return parts.join("; ");
}

// -- start -------------------------------------------------------------------------------------------
function showView(name) {
  for (const v of ["analysis", "design"]) { $(v).hidden = v !== name; $(`tab-${v}`).classList.toggle("active", v === name); }
}

async function main() {
  for (const b of document.querySelectorAll(".tab")) b.addEventListener("click", () => showView(b.dataset.view));
  $("limited").addEventListener("change", sendLimits);
  $("theta2-min").addEventListener("change", sendLimits);
  $("theta2-max").addEventListener("change", sendLimits);
  $("contact").addEventListener("change", () => { state.contact = Number($("contact").value); request({}); });
  $("apply-toml").addEventListener("click", () => {
    state.toml = $("finger-toml").value; state.contact = 0; $("file-name").textContent = "edited finger"; request({});
  });
  for (const b of document.querySelectorAll('.downloads[data-for="finger"] button'))
    b.addEventListener("click", () => download(b.dataset.format, state.toml, "finger"));
  for (const b of document.querySelectorAll('.downloads[data-for="design"] button[data-format]'))
    b.addEventListener("click", () => download(b.dataset.format, state.designToml, "design"));
  $("open-design").addEventListener("click", () => {
    state.toml = state.designToml; state.contact = 0; $("file-name").textContent = "the design found";
    showView("analysis"); request({});
  });
  for (const id of ["req-limited", "req-theta2-min", "req-theta2-max", "req-has-palm", "req-palm", "req-force-min",
                    "req-force-max", "req-cef", "req-mu", "req-objective"]) $(id).addEventListener("change", formChanged);
  $("add-contact").addEventListener("click", () => {
    readForm();
    state.form.targets.push(phalanges(state.form) > 2 ? newChainContact(state.form) : { type: "contact", k1: 20, k2: 15, theta2: 45 });
    (phalanges(state.form) > 2 ? renderChainTargets : renderTargets)(state.form); formChanged();
  });
  $("add-cylinder").addEventListener("click", () => {
    readForm(); state.form.targets.push({ type: "cylinder", diameter: 30, x: 30, y: 25 });
    (phalanges(state.form) > 2 ? renderChainTargets : renderTargets)(state.form); formChanged();
  });
  $("req-apply").addEventListener("click", () => loadForm($("req-toml").value));
  $("design-button").addEventListener("click", startDesign);
  $("stop-button").addEventListener("click", async () => {
    if (state.job) await fetch(`/api/jobs/${state.job}`, { method: "DELETE" });
  });

  const start = await (await fetch("/api/start")).json();
  $("file-name").textContent = start.name;
  if (start.kind === "finger") {
    state.toml = start.toml;
    request({});
    loadForm(start.toml);
  } else { // a requirements file: the design is shown once found
    $("drawing").innerHTML = "<p class='small'>No finger yet: the studio opened on a requirements file. The design " +
      "appears here once the synthesis (Design tab) finds one.</p>";
    await loadForm(start.toml);
    showView("design");
    await startDesign();
    const wait = setInterval(() => {
      if (state.job === null) {
        clearInterval(wait);
        if (state.designToml) { state.toml = state.designToml; request({}); }
      }
    }, 200);
  }
}

main().catch((err) => showError(err.message));
