// showroom page: plain JavaScript, no build step.
// State lives in the URL hash (product, part, colour, lights, job), so a reload or a shared link
// shows the same thing; the running job's id is also kept in localStorage.
"use strict";

// $, api, option and MAX_LIGHTS: common.js.
// base: the product's own variant on show, which a picked colour starts from (null: the file's).
// region: the numbered candidate region the user pointed at (null: the product's automatic one).
const state = {product: null, part: null, colour: "original", base: null, region: null, light: "D65",
               lights: ["A"], job: null, details: null, health: null};
// Time from a pick to its preview on screen (ms), for benchmarks/bench_server.py.
window.showroomTimings = [];
window.showroomPreviewCount = 0;

// --- the URL hash ---------------------------------------------------------------------------

function readHash() {
  const p = new URLSearchParams(location.hash.slice(1));
  for (const k of ["product", "part", "colour", "base", "light", "job"]) {
    if (p.has(k)) state[k] = p.get(k);
  }
  if (p.has("region") && /^\d+$/.test(p.get("region"))) state.region = Number(p.get("region"));
  // "lights": the other lights of a physical render, comma separated ("light2": one, as before).
  if (p.has("lights")) state.lights = p.get("lights").split(",").filter(Boolean);
  else if (p.has("light2")) state.lights = [p.get("light2")];
}

function writeHash() {
  const p = new URLSearchParams();
  for (const k of ["product", "part", "colour", "base", "region", "light", "job"]) {
    if (state[k]) p.set(k, state[k]);
  }
  p.set("lights", state.lights.join(","));
  history.replaceState(null, "", "#" + p.toString());
}

// --- catalogue ------------------------------------------------------------------------------

async function loadProducts() {
  const {products} = await api("/api/products");
  const ul = $("products");
  ul.textContent = "";
  for (const p of products) {
    const li = document.createElement("li");
    const b = document.createElement("button");
    b.type = "button";
    b.className = "product";
    b.dataset.id = p.id;
    b.innerHTML = `<strong></strong><span class="small"></span>`;
    b.querySelector("strong").textContent = p.title;
    b.querySelector("span").textContent = `${p.source}${p.variants.length ? " · " + p.variants.length + " variants" : ""}`;
    b.title = p.description;
    b.addEventListener("click", () => selectProduct(p.id, true));
    li.appendChild(b);
    ul.appendChild(li);
  }
  return products;
}

async function selectProduct(id, userPick) {
  state.product = id;
  for (const b of document.querySelectorAll("button.product")) {
    b.setAttribute("aria-pressed", b.dataset.id === id ? "true" : "false");
  }
  const details = await api(`/api/products/${encodeURIComponent(id)}`);
  state.details = details;
  const sel = $("part");
  sel.textContent = "";
  for (const part of details.parts) {
    const o = document.createElement("option");
    o.value = part.id;
    o.textContent = part.label;
    sel.appendChild(o);
  }
  if (!userPick && state.part && details.parts.some((p) => p.id === state.part)) sel.value = state.part;
  state.part = sel.value;
  const v = $("variants");
  v.textContent = "";
  const variants = [["original", "as the file has it"], ...details.variants.map((n) => [`variant:${n}`, n])];
  for (const [key, label] of variants) {
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = label;
    b.dataset.colour = key;
    b.addEventListener("click", () => pickColour(key));
    v.appendChild(b);
  }
  if (userPick && state.colour.startsWith("variant:")) state.colour = "original";
  if (userPick || (state.base && !details.variants.includes(state.base))) state.base = null;
  if (userPick) setRegion(null);
  showColourKey();
  loadViewer();
  requestPreview();
}

// --- colour ---------------------------------------------------------------------------------

function labToHex(L, a, b) {
  // CIE 15:2004 inverse CIELAB (white D65 2°), IEC 61966-2-1 to sRGB: an approximate swatch.
  const fy = (L + 16) / 116, fx = fy + a / 500, fz = fy - b / 200;
  const inv = (t) => (t > 6 / 29 ? t ** 3 : 3 * (6 / 29) ** 2 * (t - 4 / 29));
  const X = 0.95047 * inv(fx), Y = inv(fy), Z = 1.08883 * inv(fz);
  const lin = [3.2406 * X - 1.5372 * Y - 0.4986 * Z, -0.9689 * X + 1.8758 * Y + 0.0415 * Z,
               0.0557 * X - 0.2040 * Y + 1.0570 * Z];
  const enc = (c) => { c = Math.min(1, Math.max(0, c)); return c <= 0.0031308 ? 12.92 * c : 1.055 * c ** (1 / 2.4) - 0.055; };
  return "#" + lin.map((c) => Math.round(enc(c) * 255).toString(16).padStart(2, "0")).join("");
}

function labColour() {
  const L = Number($("lab-L").value), a = Number($("lab-a").value), b = Number($("lab-b").value);
  $("lab-swatch").style.background = labToHex(L, a, b);
  return `lab:${L},${a},${b}`;
}

function showColourKey() {
  $("colour-key").textContent = state.colour;
  for (const b of document.querySelectorAll("#variants button, #dyes button")) {
    b.setAttribute("aria-pressed", b.dataset.colour === state.colour ? "true" : "false");
  }
}

function pickColour(key) {
  const base = state.base;
  state.colour = key;
  if (key === "original") state.base = null;
  else if (key.startsWith("variant:")) state.base = key.slice(8);
  // Regions are numbered in the variant on show: another variant, another numbering.
  if (state.base !== base) setRegion(null);
  clearHighlight();
  showColourKey();
  updateViewer();
  requestPreview();
  showWhatif();
}

async function loadDyes() {
  const {dyes} = await api("/api/dyes");
  const box = $("dyes");
  box.textContent = "";
  for (const d of dyes) {
    const b = document.createElement("button");
    b.type = "button";
    b.className = "dye";
    b.style.background = d.hex;
    b.title = `${d.name} (L*a*b* ${d.Lab.join(", ")})`;
    b.dataset.colour = d.id;
    b.setAttribute("aria-label", d.name);
    b.addEventListener("click", () => { drawSpectrum(d); pickColour(d.id); });
    box.appendChild(b);
  }
}

function drawSpectrum(d) {
  const pts = d.wavelengths.map((w, i) => {
    const x = 30 + (265 * (w - 380)) / 400, y = 90 - 85 * Math.min(1, d.values[i]);
    return `${x.toFixed(1)},${y.toFixed(1)}`;
  });
  $("spectrum-line").setAttribute("points", pts.join(" "));
  $("spectrum-line").style.stroke = d.hex;
  $("dye-name").textContent = d.name;
}

function setupTabs() {
  for (const b of document.querySelectorAll(".tabs button")) {
    b.addEventListener("click", () => {
      for (const o of document.querySelectorAll(".tabs button")) o.setAttribute("aria-selected", o === b ? "true" : "false");
      for (const t of document.querySelectorAll(".tab")) t.hidden = t.id !== `tab-${b.dataset.tab}`;
    });
  }
  for (const id of ["lab-L", "lab-a", "lab-b"]) $(id).addEventListener("input", () => pickColour(labColour()));
  $("hex-picker").addEventListener("input", () => { $("hex-text").value = $("hex-picker").value; pickColour($("hex-picker").value.toLowerCase()); });
  $("hex-text").addEventListener("change", () => {
    const v = $("hex-text").value.trim();
    if (/^#[0-9a-fA-F]{6}$/.test(v)) { $("hex-picker").value = v; pickColour(v.toLowerCase()); }
  });
  labColour();
}

// --- lights ---------------------------------------------------------------------------------

async function loadIlluminants() {
  const {illuminants} = await api("/api/illuminants");
  const sel = $("illuminant");
  sel.textContent = "";
  for (const ill of illuminants) {
    const o = document.createElement("option");
    o.value = ill.key;
    o.textContent = ill.label;
    sel.appendChild(o);
  }
  if ([...sel.options].some((o) => o.value === state.light)) sel.value = state.light;
  state.light = sel.value;
  const keys = new Set(illuminants.map((i) => i.key));
  state.lights = state.lights.filter((k) => keys.has(k) && k !== state.light).slice(0, MAX_LIGHTS - 1);
  const box = $("lights2");
  box.textContent = "";
  for (const ill of illuminants) {
    const label = document.createElement("label");
    label.className = "light-choice";
    const cb = document.createElement("input");
    cb.type = "checkbox";
    cb.value = ill.key;
    cb.checked = state.lights.includes(ill.key);
    cb.addEventListener("change", () => {
      const on = [...box.querySelectorAll("input:checked")].map((i) => i.value).filter((k) => k !== state.light);
      if (on.length > MAX_LIGHTS - 1) { cb.checked = false; return; }
      state.lights = on;
      showLightChoices();
      writeHash();
    });
    label.append(cb, " ", ill.label);
    box.appendChild(label);
  }
  showLightChoices();
}

function showLightChoices() {
  // The main light is always rendered: its box is ticked and fixed; at most MAX_LIGHTS in all.
  const full = state.lights.length >= MAX_LIGHTS - 1;
  for (const cb of $("lights2").querySelectorAll("input")) {
    const main = cb.value === state.light;
    cb.disabled = main || (full && !cb.checked);
    if (main) cb.checked = true;
    else cb.checked = state.lights.includes(cb.value);
  }
}

// The what-if beside the light (docs/whatif.md): the picked colour under that light from its
// coordinates alone, and the ΔE00 radius that holds a real fabric of that colour with 95 %
// probability (/api/whatif). Only the latest answer is shown.
let whatifSeq = 0;

async function showWhatif() {
  const el = $("whatif");
  const seq = ++whatifSeq;
  const p = new URLSearchParams({colour: state.colour, illuminant: state.light});
  try {
    const w = await api(`/api/whatif?${p}`);
    if (seq !== whatifSeq) return;
    el.textContent = w.available ? w.text : "";
    el.title = !w.available ? w.note || "" :
      `most likely L*a*b* ${w.Lab.join(", ")} under ${w.illuminant} (${w.observer}); 95 % of real ` +
      "fabrics of this colour fall within the radius" +
      (w.reflectance_dE00 == null ? "" : `; this dye's own spectrum lands ${w.reflectance_dE00} ΔE00 from it`);
  } catch (e) {
    if (seq === whatifSeq) { el.textContent = ""; el.title = e.message; }
  }
}

function jobLights() {
  return [state.light, ...state.lights.filter((k) => k !== state.light)].slice(0, MAX_LIGHTS);
}

// --- the preview ----------------------------------------------------------------------------

let previewBusy = false;
let previewNext = null;
let previewObjectUrl = null;

function previewUrl() {
  const p = new URLSearchParams({product: state.product, colour: state.colour,
                                 illuminant: state.light, width: 400, height: 300,
                                 adapt: $("adapt").checked ? "true" : "false"});
  if (state.part) p.set("part", state.part);
  return `/api/preview.png?${p}`;
}

function requestPreview() {
  if (!state.product) return;
  writeHash();
  updateGlbLink();
  // One preview at a time per page: the latest pick waits and replaces any older waiting one.
  previewNext = {url: previewUrl(), t0: performance.now()};
  if (!previewBusy) pumpPreview();
}

async function pumpPreview() {
  if (!previewNext) return;
  const {url, t0} = previewNext;
  previewNext = null;
  previewBusy = true;
  $("preview-status").textContent = "rendering…";
  try {
    const r = await fetch(url);
    if (!r.ok) {
      let msg = `HTTP ${r.status}`;
      try { const j = await r.json(); msg = Array.isArray(j.detail) ? j.detail.map((d) => d.msg).join("; ") : j.detail; } catch (e) { /* not JSON */ }
      throw new Error(msg);
    }
    const blob = await r.blob();
    const objectUrl = URL.createObjectURL(blob);
    const img = $("preview");
    await new Promise((resolve, reject) => { img.onload = resolve; img.onerror = reject; img.src = objectUrl; });
    if (previewObjectUrl) URL.revokeObjectURL(previewObjectUrl);
    previewObjectUrl = objectUrl;
    img.dataset.request = url;
    img.dataset.etag = r.headers.get("etag") || "";
    window.showroomPreviewCount += 1;
    window.showroomTimings.push(performance.now() - t0);
    const clipped = r.headers.get("x-showroom-clipped");
    $("preview-status").textContent = clipped ? `(${clipped})` : "";
  } catch (e) {
    $("preview-status").textContent = `preview failed: ${e.message}`;
  } finally {
    previewBusy = false;
    if (previewNext) pumpPreview();
  }
}

// --- GLB download ---------------------------------------------------------------------------

function updateGlbLink() {
  const a = $("glb-link");
  const dye = state.colour !== "original" && !state.colour.startsWith("variant:");
  a.hidden = !(state.health && state.health.glb_export && dye);
  if (!a.hidden) {
    const p = new URLSearchParams({product: state.product, colour: state.colour});
    if (state.part) p.set("part", state.part);
    if (state.base) p.set("base", state.base);
    if (state.region) p.set("region", state.region);
    a.href = `/api/export.glb?${p}`;
  }
}

// --- the 3-D view (WebGL: <model-viewer>, served by this server) ----------------------------
// The product's GLB carries its own variants (KHR_materials_variants): switching one is a
// property change in the browser, no request. A new colour loads the GLB once more with the
// project's recoloured textures as the variant "showroom pick".

const PICK_VARIANT = "showroom pick";
// Timings for benchmarks/bench_server.py: first interactive frame (ms from navigation start),
// each variant switch to its repaint (ms), each model load (ms).
window.showroomViewer = {loads: 0, loadMs: [], firstFrameMs: null, switches: [], variants: [],
                         ready: false, error: null};
let viewerOk = false;
let viewerSrc = null;
let viewerWant = null;      // the variant to show once the current src has loaded
let viewerTimer = null;
let viewerLoadT0 = 0;

function nextFrame() {
  return new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
}

function applyVariant(mv, name) {
  // Resolves once <model-viewer> has swapped the materials (its "variant-applied" event).
  const applied = new Promise((r) => {
    mv.addEventListener("variant-applied", r, {once: true});
    setTimeout(r, 5000);
  });
  mv.variantName = name;
  return applied;
}

function setupViewer() {
  const v = state.health.viewer || {available: false, message: "no 3-D viewer"};
  const mv = $("viewer");
  if (!v.available || window.showroomViewerMissing || !customElements) {
    $("viewer-status").textContent = v.message || "the 3-D viewer script did not load";
    $("viewer-figure").classList.add("missing");
    return;
  }
  viewerOk = true;
  mv.addEventListener("load", async () => {
    const sv = window.showroomViewer;
    highlight = null;  // a new model: its textures are the server's own
    window.showroomRegion.highlighted = false;
    sv.variants = mv.availableVariants || [];
    const want = viewerWant;
    if (want !== undefined && (mv.variantName || null) !== want &&
        (want === null || sv.variants.includes(want))) {
      await applyVariant(mv, want);
    }
    await nextFrame();
    sv.loads += 1;
    sv.loadMs.push(performance.now() - viewerLoadT0);
    if (sv.firstFrameMs === null) sv.firstFrameMs = performance.now();
    sv.ready = true;
    sv.error = null;
    mv.dataset.src = mv.src;
    mv.dataset.variant = mv.variantName || "";
    $("viewer-status").textContent = "";
  });
  setupPointing(mv);
  mv.addEventListener("error", (e) => {
    window.showroomViewer.error = String((e.detail && e.detail.type) || "error");
    $("viewer-status").textContent = "the 3-D view could not load this product";
  });
}

function dyePicked() {
  return state.colour !== "original" && !state.colour.startsWith("variant:");
}

function wantedVariant() {
  if (dyePicked()) return PICK_VARIANT;
  return state.colour.startsWith("variant:") ? state.colour.slice(8) : null;
}

function modelUrl() {
  const base = `/api/products/${encodeURIComponent(state.product)}/model.glb`;
  if (!dyePicked()) return base;
  const p = new URLSearchParams({colour: state.colour});
  if (state.part) p.set("part", state.part);
  if (state.base) p.set("base", state.base);
  if (state.region) p.set("region", state.region);
  return `${base}?${p}`;
}

function setViewerSrc(url, variant) {
  const mv = $("viewer");
  viewerWant = variant;
  if (viewerSrc === url) return false;
  viewerSrc = url;
  window.showroomViewer.ready = false;
  viewerLoadT0 = performance.now();
  $("viewer-status").textContent = "loading the 3-D model…";
  mv.src = url;
  return true;
}

function loadViewer() {
  if (!viewerOk || !state.product) return;
  clearTimeout(viewerTimer);
  viewerSrc = null;
  setViewerSrc(modelUrl(), wantedVariant());
}

async function switchVariant(name) {
  // In the browser, no request: the GLB has every variant.
  const mv = $("viewer");
  if ((mv.variantName || null) === name) return;
  const t0 = performance.now();
  await applyVariant(mv, name);
  await nextFrame();
  window.showroomViewer.switches.push(performance.now() - t0);
  mv.dataset.variant = mv.variantName || "";
}

function updateViewer() {
  if (!viewerOk || !state.product) return;
  clearTimeout(viewerTimer);
  const want = wantedVariant();
  if (!dyePicked()) {
    const sv = window.showroomViewer;
    if (viewerSrc && sv.ready && (want === null || sv.variants.includes(want))) {
      viewerWant = want;
      switchVariant(want);
    } else {
      viewerSrc = null;
      setViewerSrc(modelUrl(), want);
    }
    return;
  }
  // A new colour: its recoloured textures come from the server (a little later, so that a
  // colour being dragged does not load a model per step).
  viewerTimer = setTimeout(() => setViewerSrc(modelUrl(), want), 250);
}

// --- picking by pointing ---------------------------------------------------------------------
// A click on the product asks the server which numbered candidate region (docs/regions.md) lies
// under the texture coordinate there (model-viewer's positionAndNormalFromPoint gives the hit's
// glTF uv), shows that region highlighted on the part's texture, and from then on a picked colour
// dyes that region only (region= of model.glb and export.glb); then the colour is applied.

window.showroomRegion = {picks: 0, answer: null, highlighted: false, error: null};
let highlight = null;  // {texture: the original ModelViewerTexture holder, original: its texture}
let pointDown = null;
const APPLY_AFTER_MS = 900;  // the highlight shows this long before a picked colour is applied

function setRegion(n) {
  state.region = n;
  $("region-clear").hidden = n === null;
  if (n === null) $("region-info").textContent = "Click the product to choose the region a picked colour dyes (default: the product's own fabric region).";
}

function clearHighlight() {
  if (!highlight) return;
  try { highlight.info.setTexture(highlight.original); } catch (e) { /* the model was replaced */ }
  highlight = null;
  window.showroomRegion.highlighted = false;
}

function setupPointing(mv) {
  mv.addEventListener("pointerdown", (ev) => { pointDown = [ev.clientX, ev.clientY]; });
  mv.addEventListener("click", (ev) => {
    // A drag turns the product; only a click (no movement) points at it.
    if (pointDown && Math.hypot(ev.clientX - pointDown[0], ev.clientY - pointDown[1]) > 4) return;
    pointAt(ev.clientX, ev.clientY).catch((e) => {
      window.showroomRegion.error = e.message;
      $("region-info").textContent = `could not find the region there: ${e.message}`;
    });
  });
  $("region-clear").addEventListener("click", () => {
    setRegion(null);
    clearHighlight();
    writeHash();
    updateGlbLink();
    if (dyePicked()) { viewerSrc = null; setViewerSrc(modelUrl(), wantedVariant()); }
  });
}

async function pointAt(x, y) {
  const mv = $("viewer");
  if (!state.details || state.details.kind !== "gltf") {
    $("region-info").textContent = "pointing at regions works on glTF products' textures";
    return;
  }
  const hit = mv.positionAndNormalFromPoint(x, y);
  if (!hit) return;  // the background
  if (!hit.uv) { $("region-info").textContent = "no texture under the pointer"; return; }
  const material = mv.materialFromPoint(x, y);
  const p = new URLSearchParams({u: hit.uv.u, v: hit.uv.v});
  if (state.part) p.set("part", state.part);
  if (state.base) p.set("base", state.base);
  $("region-info").textContent = "finding the region under the pointer…";
  const r = await api(`/api/products/${encodeURIComponent(state.product)}/region?${p}`);
  window.showroomRegion.answer = r;
  window.showroomRegion.picks += 1;
  if (r.number === null) { $("region-info").textContent = r.reason; return; }
  const share = r.share === null ? "" : `, ${(100 * r.share).toFixed(1)} % of the texture`;
  $("region-info").textContent = `Region ${r.number}: ${r.label} — ${r.fabric ? "fabric" : "not fabric"}${share}: ` +
    `${r.why}${r.auto ? " (the automatic choice)" : ""}. A picked colour dyes this region only.`;
  clearHighlight();
  const info = material && material.pbrMetallicRoughness.baseColorTexture;
  if (info && r.highlight) {
    const tex = await mv.createTexture(r.highlight);
    highlight = {info, original: info.texture};
    info.setTexture(tex);
    await nextFrame();
    window.showroomRegion.highlighted = true;
  }
  setRegion(r.number);
  writeHash();
  updateGlbLink();
  if (dyePicked()) {
    // The highlight first, then the colour on that region only.
    clearTimeout(viewerTimer);
    viewerTimer = setTimeout(() => { setViewerSrc(modelUrl(), wantedVariant()); }, APPLY_AFTER_MS);
  }
}

// --- physical render jobs -------------------------------------------------------------------

async function submitJob() {
  const [w, h] = $("job-size").value.split("x").map(Number);
  const body = {product: state.product, colour: state.colour, part: state.part,
                illuminants: jobLights(), width: w, height: h,
                spp: Number($("job-spp").value)};
  $("job-error").textContent = "";
  try {
    const job = await api("/api/jobs", {method: "POST", headers: {"content-type": "application/json"},
                                        body: JSON.stringify(body)});
    followJob(job.id);
  } catch (e) {
    $("job-error").textContent = e.status === 429 ? `The render queue is full: ${e.message}` :
      e.status === 503 ? `Rendering is unavailable: ${e.message}` : e.message;
  }
}

let pollTimer = null;

function followJob(id) {
  state.job = id;
  localStorage.setItem("showroom.job", id);
  writeHash();
  $("job").hidden = false;
  $("comparison").hidden = true;
  $("verdict").textContent = "";
  $("downloads").textContent = "";
  clearTimeout(pollTimer);
  poll();
}

async function poll() {
  if (!state.job) return;
  let job;
  try {
    job = await api(`/api/jobs/${state.job}`);
  } catch (e) {
    $("job-error").textContent = e.status === 404 ? "That render job is no longer known to the server." : e.message;
    $("job").hidden = true;
    localStorage.removeItem("showroom.job");
    return;
  }
  $("job-progress").value = job.progress == null ? 0 : job.progress;
  $("job-stage").textContent = job.state === "queued" ? `waiting (number ${job.position} in the queue)` : job.stage;
  $("cancel-btn").hidden = !(job.state === "queued" || job.state === "running");
  if (job.state === "queued" || job.state === "running") {
    pollTimer = setTimeout(poll, 400);
    return;
  }
  localStorage.removeItem("showroom.job");
  if (job.state === "done") showResult(job);
  else $("job-error").textContent = `The render ${job.state}: ${job.error || ""}`;
}

function figure(src, alt, caption) {
  const f = document.createElement("figure");
  const img = document.createElement("img");
  img.src = src;
  img.alt = alt;
  const c = document.createElement("figcaption");
  c.textContent = caption;
  f.append(img, c);
  return f;
}

function showResult(job) {
  const res = job.result;
  const files = Object.fromEntries(res.files.map((f) => [f.name, f]));
  const box = $("comparison");
  box.textContent = "";
  box.hidden = false;
  res.illuminants.forEach((ill, i) => {
    const f = figure(files[`render-${i + 1}.png`].url, `Render under ${ill.label}`, ill.label);
    f.querySelector("img").id = `render-${i + 1}`;
    box.appendChild(f);
  });
  const v = $("verdict");
  v.textContent = "";
  v.className = "";
  const table = $("pairs");
  table.hidden = true;
  if (res.inconstancy) {
    const pairs = res.pairs ? res.pairs.pairs : [res.inconstancy];
    const worst = pairs.reduce((a, b) => (b.mean_colour_dE00 > a.mean_colour_dE00 ? b : a));
    const keys = worst.keys || [res.illuminants[0].key, res.illuminants[1].key];
    const first = res.inconstancy;
    const map = figure(files["delta-e.png"].url, "Colour difference map",
                       `ΔE00 per pixel, ${res.illuminants[0].key} vs ${res.illuminants[1].key}, after adaptation`);
    map.querySelector("img").id = "delta-e";
    box.appendChild(map);
    const warn = pairs.some((p) => p.warning);
    v.className = warn ? "warning" : "ok";
    const p = document.createElement("p");
    p.textContent = warn
      ? `Metamerism risk: the part's colour changes by ΔE00 ${worst.mean_colour_dE00.toFixed(2)} from ${keys[0]} to ${keys[1]} after adaptation (tolerance ${worst.tolerance}).`
      : `Colour holds: at most ΔE00 ${worst.mean_colour_dE00.toFixed(2)} (${keys[0]} to ${keys[1]}) after adaptation (tolerance ${worst.tolerance}).`;
    v.appendChild(p);
    const q = document.createElement("p");
    q.className = "small";
    q.textContent = `Per pixel (${first.region}), ${res.illuminants[0].key} vs ${res.illuminants[1].key}: mean ${first.pixel_dE00.mean.toFixed(2)}, 95th percentile ${first.pixel_dE00.p95.toFixed(2)} — includes render noise at ${res.render.spp} spp.` +
      (first.dye_alone_dE00 != null ? ` The dye alone (flat patch, from its spectrum): ${first.dye_alone_dE00.toFixed(2)}.` : "") +
      (first.dye_note ? ` Note: ${first.dye_note}.` : "");
    v.appendChild(q);
    if (res.pairs) showPairs(res, table);
  }
  const ul = $("downloads");
  ul.textContent = "";
  for (const f of res.files) {
    const li = document.createElement("li");
    const a = document.createElement("a");
    a.href = `${f.url}?download=1`;
    a.textContent = f.name;
    a.setAttribute("download", "");
    li.appendChild(a);
    li.append(` — ${f.what}`);
    ul.appendChild(li);
  }
}

function showPairs(res, table) {
  // The n × n matrix of colour inconstancy between the lights; beyond the tolerance: warned.
  const keys = res.illuminants.map((i) => i.key);
  const m = res.pairs.matrix_dE00;
  const tol = res.pairs.tolerance;
  const head = table.querySelector("thead");
  const body = table.querySelector("tbody");
  head.textContent = "";
  body.textContent = "";
  const hr = document.createElement("tr");
  hr.appendChild(document.createElement("th"));
  for (const k of keys) { const th = document.createElement("th"); th.textContent = k; hr.appendChild(th); }
  head.appendChild(hr);
  keys.forEach((k, i) => {
    const tr = document.createElement("tr");
    const th = document.createElement("th");
    th.textContent = k;
    tr.appendChild(th);
    keys.forEach((_, j) => {
      const td = document.createElement("td");
      if (i !== j) {
        td.textContent = m[i][j].toFixed(2);
        if (m[i][j] > tol) { td.className = "warn"; td.title = "above the tolerance: metamerism risk"; }
      } else td.textContent = "—";
      tr.appendChild(td);
    });
    body.appendChild(tr);
  });
  table.hidden = false;
}

async function cancelJob() {
  if (!state.job) return;
  try { await api(`/api/jobs/${state.job}`, {method: "DELETE"}); } catch (e) { $("job-error").textContent = e.message; }
}

// --- uploads --------------------------------------------------------------------------------

async function upload(url, input, status) {
  const file = input.files[0];
  if (!file) { status.textContent = "choose a file first"; return null; }
  const form = new FormData();
  form.append("file", file);
  status.textContent = "uploading…";
  try {
    const r = await api(url, {method: "POST", body: form});
    status.textContent = "uploaded";
    return r;
  } catch (e) {
    status.textContent = e.status === 413 ? `too large: ${e.message}` : `refused: ${e.message}`;
    return null;
  }
}

function setupUploads() {
  $("spd-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const r = await upload("/api/uploads/spd", $("spd-file"), $("spd-status"));
    if (r) {
      state.light = r.id;
      await loadIlluminants();
      $("illuminant").value = r.id;
      state.light = r.id;
      requestPreview();
      showWhatif();
    }
  });
  $("glb-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const r = await upload("/api/uploads/glb", $("glb-file"), $("glb-status"));
    if (r) {
      await loadProducts();
      selectProduct(r.product.id, true);
    }
  });
}

// --- start ----------------------------------------------------------------------------------

async function start() {
  readHash();
  $("region-clear").hidden = state.region === null;
  setupTabs();
  setupUploads();
  $("part").addEventListener("change", () => { state.part = $("part").value; updateViewer(); requestPreview(); });
  $("illuminant").addEventListener("change", () => {
    state.light = $("illuminant").value;
    state.lights = state.lights.filter((k) => k !== state.light);
    showLightChoices();
    requestPreview();
    showWhatif();
  });
  $("adapt").addEventListener("change", requestPreview);
  $("render-btn").addEventListener("click", submitJob);
  $("cancel-btn").addEventListener("click", cancelJob);
  state.health = await api("/api/health");
  $("glb-limit").textContent = `${Math.round(state.health.limits.glb_bytes / (1 << 20))} MB`;
  $("max-lights").textContent = String(state.health.limits.job_lights || MAX_LIGHTS);
  const pe = state.health.preview_error;
  if (pe) {
    $("preview-error").textContent = `The instant preview, measured against it (${pe.scene}): ` +
      `mean ΔE00 ${pe.mean_dE00}, max ${pe.max_dE00_in_gamut} in the sRGB gamut; ` +
      `${pe.products_text || "not measured on real products"}.`;
  }
  setupViewer();
  const [products] = await Promise.all([loadProducts(), loadDyes(), loadIlluminants()]);
  const first = products.find((p) => p.id === state.product) || products[0];
  if (first) await selectProduct(first.id, false);
  showWhatif();
  const job = state.job || localStorage.getItem("showroom.job");
  if (job) followJob(job);
  document.body.dataset.ready = "true";
}

start().catch((e) => { $("preview-status").textContent = `could not start: ${e.message}`; });
