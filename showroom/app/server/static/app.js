// showroom page: plain JavaScript, no build step.
// State lives in the URL hash (product, part, colour, lights, job), so a reload or a shared link
// shows the same thing; the running job's id is also kept in localStorage.
"use strict";

// $, api, option and MAX_LIGHTS: common.js.
// base: the product's own variant on show, which a picked colour starts from (null: the file's).
// region: the numbered candidate region the user pointed at (null: the product's automatic one).
// compare: "off", "light" (the second view under compareLight) or "colour" (compareColour).
const state = {product: null, part: null, colour: "original", base: null, region: null, light: "D65",
               lights: ["A"], job: null, details: null, health: null, swatches: {},
               compare: "off", compareLight: "A", compareColour: null};
// Time from a pick to its preview on screen (ms), for benchmarks/bench_server.py.
window.showroomTimings = [];
window.showroomPreviewCount = 0;

// --- the URL hash ---------------------------------------------------------------------------

function readHash() {
  const p = new URLSearchParams(location.hash.slice(1));
  for (const k of ["product", "part", "colour", "base", "light", "job", "compare", "compareLight",
                   "compareColour"]) {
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
  if (state.compare !== "off") {
    p.set("compare", state.compare);
    if (state.compare === "light") p.set("compareLight", state.compareLight);
    else if (state.compareColour) p.set("compareColour", state.compareColour);
  }
  p.set("lights", state.lights.join(","));
  history.replaceState(null, "", "#" + p.toString());
}

// --- catalogue ------------------------------------------------------------------------------

// A <button type=button> (of class `className` where one is given) that calls onClick.
function button(className, onClick) {
  const b = document.createElement("button");
  b.type = "button";
  if (className) b.className = className;
  b.addEventListener("click", onClick);
  return b;
}

async function loadProducts() {
  const {products} = await api("/api/products");
  const ul = $("products");
  ul.textContent = "";
  for (const p of products) {
    const li = document.createElement("li");
    const b = button("product", () => selectProduct(p.id, true));
    b.dataset.id = p.id;
    b.innerHTML = `<img class="thumb" alt=""><strong></strong><span class="small"></span>`;
    b.querySelector("img").dataset.src = `/api/products/${encodeURIComponent(p.id)}/thumbnail.png`;
    b.querySelector("strong").textContent = p.title;
    b.querySelector("span").textContent = `${p.source}${p.variants.length ? " · " + p.variants.length + " variants" : ""}`;
    b.title = p.description;
    li.appendChild(b);
    ul.appendChild(li);
  }
  return products;
}

// The cards' thumbnails (small D65 previews, kept by the server), one request at a time so that
// they queue behind the product on show; a busy server (429) is asked again a little later.
window.showroomThumbs = 0;

async function loadThumbnails() {
  for (const img of document.querySelectorAll("#products img.thumb")) {
    if (img.getAttribute("src")) continue;
    for (let attempt = 0; attempt < 60; attempt += 1) {
      // the visitor's own preview first: a thumbnail waits while one is on its way
      while (previewBusy || previewNext) await new Promise((ok) => setTimeout(ok, 200));
      let r;
      try { r = await fetch(img.dataset.src); } catch (e) { break; }
      if (r.status === 429) { await new Promise((ok) => setTimeout(ok, 1000)); continue; }
      if (r.ok) {
        img.src = URL.createObjectURL(await r.blob());
        await img.decode().catch(() => {});
        window.showroomThumbs += 1;
      }
      break;
    }
  }
}

async function selectProduct(id, userPick) {
  state.product = id;
  for (const b of document.querySelectorAll("button.product")) {
    b.setAttribute("aria-pressed", b.dataset.id === id ? "true" : "false");
  }
  const details = await api(`/api/products/${encodeURIComponent(id)}`);
  state.details = details;
  $("product-title").textContent = details.title;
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
  for (const [key, label] of variants) v.appendChild(swatchButton(key, label, null));
  loadSwatches(id);
  if (userPick && state.colour.startsWith("variant:")) state.colour = "original";
  if (userPick || (state.base && !details.variants.includes(state.base))) state.base = null;
  if (userPick) setRegion(null);
  showColourKey();
  compareChoices();
  loadViewer();
  loadCompare();
  requestPreview();
}

// A swatch: a chip in the colour (null: not yet known, a hatched chip) and its name.
function swatchButton(key, label, hex) {
  const b = button("", () => pickColour(key));
  b.dataset.colour = key;
  const chip = document.createElement("span");
  chip.className = "chip";
  if (hex) chip.style.background = hex;
  b.append(chip, document.createTextNode(label));
  return b;
}

// The colours of the product's own colourways (/api/products/{id}/swatches: the variant's fabric
// mean for a glTF, the colourway's dye for a scene) on their swatches.
async function loadSwatches(id) {
  let answer;
  try { answer = await api(`/api/products/${encodeURIComponent(id)}/swatches`); } catch (e) { return; }
  if (state.product !== id) return;
  for (const sw of answer.swatches) {
    const key = `variant:${sw.variant}`;
    state.swatches[key] = sw;
    const b = document.querySelector(`#variants button[data-colour="${CSS.escape(key)}"]`);
    if (b && sw.hex) {
      b.querySelector(".chip").style.background = sw.hex;
      b.title = `mean colour of the colourway's fabric: L*a*b* ${sw.Lab.join(", ")}`;
    }
  }
  compareChoices();
  showWhatif();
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
  for (const b of document.querySelectorAll("#variants button, #dyes button, #my-colours button")) {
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
  updateCompare();
  requestPreview();
  showWhatif();
}

async function loadDyes() {
  const {dyes} = await api("/api/dyes");
  const box = $("dyes");
  box.textContent = "";
  for (const d of dyes) {
    const b = button("dye", () => { drawSpectrum(d); pickColour(d.id); });
    b.style.background = d.hex;
    b.title = `${d.name} (L*a*b* ${d.Lab.join(", ")})`;
    b.dataset.colour = d.id;
    b.setAttribute("aria-label", d.name);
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
  setupLightSwitch(illuminants);
  const sel = $("illuminant");
  sel.textContent = "";
  for (const ill of illuminants) option(sel, ill.key, ill.label);
  if ([...sel.options].some((o) => o.value === state.light)) sel.value = state.light;
  state.light = sel.value;
  showLightSwitch();
  const keys = new Set(illuminants.map((i) => i.key));
  state.lights = state.lights.filter((k) => keys.has(k) && k !== state.light).slice(0, MAX_LIGHTS - 1);
  lightChoices($("lights2"), illuminants, (key) => state.lights.includes(key), (keys) => {
    const on = keys.filter((k) => k !== state.light);
    if (on.length > MAX_LIGHTS - 1) return false;
    state.lights = on;
    showLightChoices();
    writeHash();
    return true;
  });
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
// A product's own colourway has no one colour; its swatch's mean colour stands in for it.
let whatifSeq = 0;

function whatifColour(colour) {
  const sw = state.swatches[colour];
  if (colour.startsWith("variant:") && sw && sw.Lab) return `lab:${sw.Lab.join(",")}`;
  return colour;
}

async function whatif(colour, light) {
  const p = new URLSearchParams({colour: whatifColour(colour), illuminant: light});
  const w = await api(`/api/whatif?${p}`);
  if (w.available && colour.startsWith("variant:")) w.title_extra = " (from the colourway's mean colour)";
  return w;
}

function whatifTitle(w) {
  return !w.available ? w.note || "" :
    `most likely L*a*b* ${w.Lab.join(", ")} under ${w.illuminant} (${w.observer}); 95 % of real ` +
    "fabrics of this colour fall within the radius" + (w.title_extra || "") +
    (w.reflectance_dE00 == null ? "" : `; this dye's own spectrum lands ${w.reflectance_dE00} ΔE00 from it`);
}

async function showWhatif() {
  const el = $("whatif");
  const seq = ++whatifSeq;
  try {
    const w = await whatif(state.colour, state.light);
    if (seq !== whatifSeq) return;
    el.textContent = w.available ? w.text : "";
    el.title = whatifTitle(w);
  } catch (e) {
    if (seq === whatifSeq) { el.textContent = ""; el.title = e.message; }
  }
  showViewLabels();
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
  // the colourway a picked colour goes over and the region it dyes, as the 3-D view's
  if (isDye(state.colour) && state.base) p.set("base", state.base);
  if (isDye(state.colour) && state.region) p.set("region", state.region);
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
// project's recoloured textures as the variant "showroom pick". A further colour for the same
// part, variant, region and light swaps only that variant's base-colour texture
// (GET /api/products/{id}/texture.png: the bytes the GLB would embed), no new GLB; on a part
// whose colour is its material's factor (the sofa's velvet) it sets that material's factors
// (GET /api/products/{id}/factors: the values the GLB would hold), no texture at all.

const PICK_VARIANT = "showroom pick";
// Timings for benchmarks/bench_server.py: first interactive frame (ms from navigation start),
// each variant switch to its repaint (ms), each model load (ms), each texture swap from the
// colour's pick to its first repaint (ms; swapFetchMs: to its first texture received;
// swapFullMs: to the full texture's repaint after a preview; "swapped": the colour on show by a
// swap; factorSwaps: how many of the swaps set a factor part's values).
window.showroomViewer = {loads: 0, loadMs: [], firstFrameMs: null, switches: [], variants: [],
                         ready: false, error: null, swaps: 0, swapMs: [], swapFetchMs: [],
                         swapFullMs: [], swapped: null, factorSwaps: 0};
let viewerOk = false;
let viewerSrc = null;
let viewerLight = null;     // the light the model on show was asked for
let viewerWant = null;      // the variant to show once the current src has loaded
let viewerTimer = null;
let viewerLoadT0 = 0;
let viewerPickKey = null;   // what the model on show's "showroom pick" was made for (not the colour)
const swapRefused = new Set();  // pick keys whose swap the server refused (the GLB is needed)
// product, part and colourway → "factor" where the part's colour is its material's factor
// (/factors answered; it is asked first from then on), "glb" where neither texture.png nor
// /factors can give the pick (the GLB is loaded at once)
const swapKinds = new Map();
let swapSeq = 0;
let swapBlob = null;

function nextFrame() {
  return new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
}

// Whether the variant `name`'s materials are the ones on show in `mv` (null: any).
function variantShown(mv, name) {
  return name === null || !mv.model ||
    mv.model.materials.some((m) => m.isActive && m.hasVariant(name));
}

function applyVariant(mv, name) {
  // Resolves once <model-viewer> has swapped the materials (its "variant-applied" event) and the
  // variant's materials are the ones on show. Not after a fixed wait: a variant's material loads
  // on its first use (its texture decoded and uploaded), which on a loaded machine took longer
  // than the 5 s this once waited, and the page then measured and showed the old colour as
  // the new one (the knit of a typed colour drawn unchanged). At most a minute.
  const shown = () => variantShown(mv, name);
  const applied = new Promise((resolve) => {
    const t0 = performance.now();
    let seen = (mv.variantName || null) === name;  // no change: no event comes
    const check = () => {
      if (!(seen && shown()) && performance.now() - t0 < 60000) return;
      clearInterval(timer);
      mv.removeEventListener("variant-applied", onEvent);
      resolve();
    };
    const onEvent = () => { seen = true; check(); };
    const timer = setInterval(check, 200);
    mv.addEventListener("variant-applied", onEvent);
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
  mv.addEventListener("load", async (ev) => {
    const sv = window.showroomViewer;
    const src = (ev.detail && ev.detail.url) || mv.src;
    highlight = null;  // a new model: its textures are the server's own
    highlightTextures.clear();
    window.showroomRegion.highlighted = false;
    window.showroomRegion.hovered = null;
    sv.variants = mv.availableVariants || [];
    const want = viewerWant;
    // also where the element's variantName is already the one wanted but not yet on show:
    // <model-viewer> switches a new model to it after its load event may have come (a loaded
    // machine: its wait for two frames gives up after 0.5 s), and until then draws the file's
    // default materials
    if (want !== undefined && (want === null || sv.variants.includes(want)) &&
        ((mv.variantName || null) !== want || !variantShown(mv, want))) {
      await applyVariant(mv, want);
    }
    if (!await drawnFrame(mv, src)) return;  // overtaken by another model: its load is ready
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
  setupHover(mv);
  mv.addEventListener("error", (e) => {
    window.showroomViewer.error = String((e.detail && e.detail.type) || "error");
    $("viewer-status").textContent = "the 3-D view could not load this product";
  });
}

function isDye(colour) {
  return colour !== "original" && !colour.startsWith("variant:");
}

function dyePicked() {
  return isDye(state.colour);
}

function variantOf(colour) {
  if (isDye(colour)) return PICK_VARIANT;
  return colour.startsWith("variant:") ? colour.slice(8) : null;
}

function wantedVariant() {
  return variantOf(state.colour);
}

// The product's GLB for a colour under a light: a dye as the variant "showroom pick" over the
// variant on show, in the region pointed at; the light as illuminant= (base-colour textures
// adapted to that light, where the server makes them; D65, the textures' own, is left out).
function modelUrlFor(colour, light) {
  const base = `/api/products/${encodeURIComponent(state.product)}/model.glb`;
  const p = new URLSearchParams();
  if (isDye(colour)) {
    p.set("colour", colour);
    if (state.part) p.set("part", state.part);
    if (state.base) p.set("base", state.base);
    if (state.region) p.set("region", state.region);
  }
  if (light && light !== "D65") p.set("illuminant", light);
  const q = p.toString();
  return q ? `${base}?${q}` : base;
}

function modelUrl() {
  return modelUrlFor(state.colour, state.light);
}

function setViewerSrc(url, variant) {
  const mv = $("viewer");
  viewerWant = variant;
  if (viewerSrc === url && window.showroomViewer.swapped === null) return false;
  viewerSrc = url;
  viewerLight = state.light;
  viewerPickKey = dyePicked() ? pickKey() : null;
  // The same model again after a texture swap: a new src string (the fragment is not fetched)
  // so that the viewer loads it afresh.
  const again = url === mv.src && window.showroomViewer.swapped !== null;
  window.showroomViewer.swapped = null;
  window.showroomViewer.ready = false;
  viewerLoadT0 = performance.now();
  $("viewer-status").textContent = "loading the 3-D model…";
  mv.src = again ? `${url}#reload-${performance.now()}` : url;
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
    if (viewerSrc && sv.ready && viewerLight === state.light &&
        (want === null || sv.variants.includes(want))) {
      viewerWant = want;
      switchVariant(want);
    } else {
      viewerSrc = null;
      setViewerSrc(modelUrl(), want);
    }
    return;
  }
  // A new colour: its recoloured texture comes from the server (a little later, so that a
  // colour being dragged does not ask for one per step): into the model on show where it has
  // the pick for this part, variant, region and light, else with a new model.
  const t0 = performance.now();
  if (canSwap() || canSwapFirst()) {
    viewerTimer = setTimeout(() => swapColour(state.colour, t0).then((ok) => {
      if (!ok) setViewerSrc(modelUrl(), wantedVariant());
    }), 60);
    return;
  }
  viewerTimer = setTimeout(() => setViewerSrc(modelUrl(), want), 250);
}

function pickKey() {
  return JSON.stringify([state.product, state.part || null, state.base || null,
                         state.region || null, state.light || "D65"]);
}

function textureUrlFor(colour, light) {
  const p = new URLSearchParams({colour});
  if (state.part) p.set("part", state.part);
  if (state.base) p.set("base", state.base);
  if (state.region) p.set("region", state.region);
  if (light && light !== "D65") p.set("illuminant", light);
  return `/api/products/${encodeURIComponent(state.product)}/texture.png?${p}`;
}

function canSwap() {
  const sv = window.showroomViewer;
  return viewerOk && sv.ready && state.details && state.details.kind === "gltf" &&
    viewerPickKey !== null && viewerPickKey === pickKey() && !swapRefused.has(viewerPickKey);
}

// The first colour on a model without the pick (the product's own GLB): the variant "showroom
// pick" made here as the server makes it (a copy of the part's material in the variant on show,
// io/gltf/product.py), where the server says that copy with the pick's texture is the pick's
// material (texture.png's X-Showroom-Material: the material's index), then its texture swapped
// in: the 12 MB GLB of the pick is not needed (docs/web.md §Speed).
const firstRefused = new Set();  // pick keys whose first colour needs the pick's GLB

function canSwapFirst() {
  const sv = window.showroomViewer;
  const mv = $("viewer");
  return viewerOk && sv.ready && state.details && state.details.kind === "gltf" &&
    viewerPickKey === null && viewerLight === state.light && mv.model &&
    !mv.model.hasVariant(PICK_VARIANT) && !firstRefused.has(pickKey());
}

async function makePick(mv, index) {
  const model = mv.model;
  const source = Number.isInteger(index) ? model.materials[index] : null;
  if (!source || model.hasVariant(PICK_VARIANT)) return false;
  await source.ensureLoaded();
  const made = model.createMaterialInstanceForVariant(index, `${source.name} ${PICK_VARIANT}`,
                                                      PICK_VARIANT, false);
  window.showroomViewer.variants = mv.availableVariants || [];
  return made !== null && pickMaterials(mv).length > 0;
}

function pickMaterials(mv) {
  // The variant "showroom pick"'s materials (named "<material> showroom pick" by the server,
  // and by makePick).
  const mats = (mv.model && mv.model.materials) || [];
  return mats.filter((m) => (m.name || "").endsWith(" " + PICK_VARIANT));
}

function pickSlots(mv) {
  // The base-colour texture slots of the variant "showroom pick"'s materials.
  return pickMaterials(mv).map((m) => m.pbrMetallicRoughness.baseColorTexture)
    .filter((info) => info && info.texture);
}

function copySampler(from, to) {
  // The slot's placement (KHR_texture_transform) and wrapping kept on the new texture.
  if (!from || !to) return;
  to.setWrapS(from.wrapS);
  to.setWrapT(from.wrapT);
  to.setMinFilter(from.minFilter);
  to.setMagFilter(from.magFilter);
  to.setRotation(from.rotation);
  to.setScale(from.scale);
  to.setOffset(from.offset);
}

// The colour on the model on show: its pick's texture swapped (true), or false where that is
// not possible (the page then loads the model for the colour). Progressive: the server's
// preview first (the new texture at a quarter of its side, each texel the mean of the ones it
// stands for: the colour on show at once, its finest detail not yet), then the full texture,
// the bytes the GLB would embed (docs/web.md §Speed).
async function fetchTexture(url, key) {
  const r = await fetch(url);
  if (!r.ok) {  // 422: the pick is more than a texture here; else (busy, gone) only this once
    if (r.status === 422) swapRefused.add(key);
    return r.status === 422 ? "refused" : null;
  }
  const material = r.headers.get("X-Showroom-Material");
  return {blob: URL.createObjectURL(await r.blob()),
          preview: r.headers.get("X-Showroom-Preview") === "1",
          material: material === null ? null : Number(material)};
}

async function showTexture(mv, got, seq, key) {
  // The fetched texture into the pick's slots: true once on show (or overtaken by a newer
  // swap), false where the viewer cannot make it.
  const tex = await mv.createTexture(got.blob);
  if (!tex) { URL.revokeObjectURL(got.blob); swapRefused.add(key); return false; }
  if (seq !== swapSeq || key !== viewerPickKey) { URL.revokeObjectURL(got.blob); return true; }
  clearHighlight();  // the slots' own textures back first
  for (const info of pickSlots(mv)) {
    copySampler(info.texture.sampler, tex.sampler);
    info.setTexture(tex);
  }
  if (swapBlob) URL.revokeObjectURL(swapBlob);
  swapBlob = got.blob;
  await nextFrame();
  return true;
}

async function swapColour(colour, t0) {
  const mv = $("viewer");
  const sv = window.showroomViewer;
  const seq = ++swapSeq;
  const first = viewerPickKey === null;  // the model on show has no pick yet (canSwapFirst)
  const key = first ? pickKey() : viewerPickKey;
  if (!first) {
    if ((mv.variantName || null) !== PICK_VARIANT) await applyVariant(mv, PICK_VARIANT);
    if (!pickMaterials(mv).length) { swapRefused.add(key); return false; }
  }
  const kind = partKey(key);
  if (swapKinds.get(kind) === "glb") { if (first) firstRefused.add(key); return false; }
  if (swapKinds.get(kind) === "factor") return swapFactors(mv, colour, t0, seq, first, key);
  const url = textureUrlFor(colour, state.light);
  let got = await fetchTexture(`${url}&preview=true`, key);
  if (got === "refused") {  // perhaps a factor part: its material's values instead
    swapRefused.delete(key);
    return swapFactors(mv, colour, t0, seq, first, key);
  }
  if (!got) { if (first) firstRefused.add(key); return false; }
  const fetched = performance.now() - t0;
  if (first) {
    if (seq !== swapSeq) { URL.revokeObjectURL(got.blob); return true; }
    if (key !== pickKey() || !mv.model || mv.model.hasVariant(PICK_VARIANT) ||
        !await makePick(mv, got.material) || !pickSlots(mv).length) {
      URL.revokeObjectURL(got.blob);
      firstRefused.add(key);
      return false;
    }
    viewerPickKey = key;
    await applyVariant(mv, PICK_VARIANT);
  }
  if (!await showTexture(mv, got, seq, key)) return false;
  if (seq !== swapSeq) return true;
  swapShown(mv, colour, t0, fetched);
  if (got.preview) {
    $("viewer-status").textContent = "the new colour, its texture at a quarter of its size: " +
      "the full texture follows";
    mv.dataset.texture = "preview";
    got = await fetchTexture(url, key);
    if (seq !== swapSeq) return true;
    if (!got || !await showTexture(mv, got, seq, key)) {
      $("viewer-status").textContent = "the full texture did not come: the view shows the " +
        "new colour at a quarter of its texture's size";
      return true;
    }
    if (seq !== swapSeq) return true;
    sv.swapFullMs.push(performance.now() - t0);
  }
  mv.dataset.texture = "full";
  $("viewer-status").textContent = "";
  return true;
}

// A swap of `colour` now on show (texture or factors), `fetched` ms after its pick at t0: the
// page's stamps (window.showroomViewer's swaps, swapMs, swapFetchMs, swapped) and the element's
// data-variant and data-colour, which the tests read.
function swapShown(mv, colour, t0, fetched) {
  const sv = window.showroomViewer;
  sv.swaps += 1;
  sv.swapMs.push(performance.now() - t0);
  sv.swapFetchMs.push(fetched);
  sv.swapped = colour;
  mv.dataset.variant = mv.variantName || "";
  mv.dataset.colour = colour;
}

function partKey(key) {
  // a pick key's product, part and colourway (not its region or light)
  return JSON.stringify(JSON.parse(key).slice(0, 3));
}

function factorsUrlFor(colour, key) {
  // the pick key's product, part, colourway and light (a factor part has no region)
  const [product, part, base, , light] = JSON.parse(key);
  const p = new URLSearchParams({colour});
  if (part) p.set("part", part);
  if (base) p.set("base", base);
  if (light && light !== "D65") p.set("illuminant", light);
  return `/api/products/${encodeURIComponent(product)}/factors?${p}`;
}

// A factor part's fields the page sets (glTF material paths, GET /api/products/{id}/factors'
// "set") by model-viewer's material API; another field: the page loads the GLB.
const FACTOR_SETTERS = {
  "pbrMetallicRoughness.baseColorFactor": (m, v) => m.pbrMetallicRoughness.setBaseColorFactor(v),
  "pbrMetallicRoughness.metallicFactor": (m, v) => m.pbrMetallicRoughness.setMetallicFactor(v),
  "pbrMetallicRoughness.roughnessFactor": (m, v) => m.pbrMetallicRoughness.setRoughnessFactor(v),
  "emissiveFactor": (m, v) => m.setEmissiveFactor(v),
  "extensions.KHR_materials_sheen.sheenColorFactor": (m, v) => m.setSheenColorFactor(v),
  "extensions.KHR_materials_sheen.sheenRoughnessFactor": (m, v) => m.setSheenRoughnessFactor(v),
};

// The colour on a factor part (the sofa's velvet): the values the product flow's factor stage
// writes into the pick's material, under the light on show (the server adapts them as it
// adapts the GLB), set on the pick's material of the model on show (for the first colour, the
// variant made here by makePick from the material the answer names): no GLB, no texture
// (docs/web.md §Speed). False where the server refuses (the page loads the GLB).
async function swapFactors(mv, colour, t0, seq, first, key) {
  const sv = window.showroomViewer;
  let f = null;
  try {
    const r = await fetch(factorsUrlFor(colour, key));
    if (r.ok) f = await r.json();
    else if (r.status !== 422) return false;  // busy or gone: only this once
  } catch (e) { return false; }
  if (!f || !Object.keys(f.set).every((k) => k in FACTOR_SETTERS)) {
    swapKinds.set(partKey(key), "glb");
    swapRefused.add(key);
    if (first) firstRefused.add(key);
    return false;
  }
  swapKinds.set(partKey(key), "factor");
  const fetched = performance.now() - t0;
  if (seq !== swapSeq) return true;
  if (first) {
    if (key !== pickKey() || !mv.model || mv.model.hasVariant(PICK_VARIANT) ||
        !await makePick(mv, f.material)) {
      firstRefused.add(key);
      return false;
    }
    viewerPickKey = key;
  }
  if (seq !== swapSeq || key !== viewerPickKey) return true;
  for (const m of pickMaterials(mv)) {
    await m.ensureLoaded();
    for (const [field, value] of Object.entries(f.set)) FACTOR_SETTERS[field](m, value);
  }
  if ((mv.variantName || null) !== PICK_VARIANT) await applyVariant(mv, PICK_VARIANT);
  await nextFrame();
  if (seq !== swapSeq) return true;
  swapShown(mv, colour, t0, fetched);
  sv.factorSwaps += 1;
  mv.dataset.texture = "factors";  // what the swap put on show: the material's values
  $("viewer-status").textContent = "";
  return true;
}

// --- picking by pointing ---------------------------------------------------------------------
// A click on the product asks the server which numbered candidate region (docs/regions.md) lies
// under the texture coordinate there (model-viewer's positionAndNormalFromPoint gives the hit's
// glTF uv), shows that region highlighted on the part's texture, and from then on a picked colour
// dyes that region only (region= of model.glb and export.glb); then the colour is applied.

window.showroomRegion = {picks: 0, answer: null, highlighted: false, error: null, hovered: null,
                         hover: null};
// {info: the texture slot, original: its texture, hover: shown while pointing, not clicked}
let highlight = null;
const highlightTextures = new Map();  // highlight URL → texture made for the model on show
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
  window.showroomRegion.hovered = null;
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

async function highlightTexture(url) {
  if (!highlightTextures.has(url)) highlightTextures.set(url, await $("viewer").createTexture(url));
  return highlightTextures.get(url);
}

// The region's highlight in the texture slot (the slot's own texture kept, to restore).
async function showHighlight(info, url, hover) {
  const tex = await highlightTexture(url);
  if (highlight && highlight.info !== info) clearHighlight();
  if (!highlight) highlight = {info, original: info.texture, hover};
  highlight.hover = hover;
  info.setTexture(tex);
}

// Pointing without a click: the region under the pointer is highlighted and named (the same
// answer a click gives, /api/products/{id}/region), a clicked region's highlight left alone.
let hoverTimer = null;
let hoverSeq = 0;
const HOVER_AFTER_MS = 120;

function setupHover(mv) {
  mv.addEventListener("pointermove", (ev) => {
    if (ev.buttons) return;  // turning the product
    clearTimeout(hoverTimer);
    const [x, y] = [ev.clientX, ev.clientY];
    hoverTimer = setTimeout(() => hoverAt(x, y).catch(() => {}), HOVER_AFTER_MS);
  });
  mv.addEventListener("pointerleave", () => { clearTimeout(hoverTimer); endHover(); });
}

function endHover() {
  hoverSeq += 1;
  $("hover-info").textContent = "";
  window.showroomRegion.hovered = null;
  if (highlight && highlight.hover) clearHighlight();
}

async function hoverAt(x, y) {
  const mv = $("viewer");
  if (!state.details || state.details.kind !== "gltf" || !window.showroomViewer.ready) return;
  if (highlight && !highlight.hover) return;  // a clicked region is on show
  const hit = mv.positionAndNormalFromPoint(x, y);
  if (!hit || !hit.uv) { endHover(); return; }
  const material = mv.materialFromPoint(x, y);
  const info = material && material.pbrMetallicRoughness.baseColorTexture;
  const p = new URLSearchParams({u: hit.uv.u, v: hit.uv.v});
  if (state.part) p.set("part", state.part);
  if (state.base) p.set("base", state.base);
  const seq = ++hoverSeq;
  const r = await api(`/api/products/${encodeURIComponent(state.product)}/region?${p}`);
  if (seq !== hoverSeq) return;
  window.showroomRegion.hover = r;
  if (r.number === null) { endHover(); return; }
  $("hover-info").textContent = `Pointing at region ${r.number}: ${r.label} — ` +
    `${r.fabric ? "fabric" : "not fabric"}${r.auto ? " (the one a colour dyes)" : ""}`;
  if (!info || !r.highlight || window.showroomRegion.hovered === r.number) return;
  await highlightTexture(r.highlight);
  if (seq !== hoverSeq || (highlight && !highlight.hover)) return;
  await showHighlight(info, r.highlight, true);
  await nextFrame();
  window.showroomRegion.hovered = r.number;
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
  hoverSeq += 1;  // a hover answer still on its way is not shown over the click's
  clearHighlight();
  const info = material && material.pbrMetallicRoughness.baseColorTexture;
  if (info && r.highlight) {
    await showHighlight(info, r.highlight, false);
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

// --- side by side: a second view, turned with the first ------------------------------------
// Two lights (the colour on show under a second light) or two colourways (a second colour under
// the light on show). Each view is its own GLB; a turn or zoom of one is copied to the other.

window.showroomCompare = {loads: 0, ready: false, src: null, synced: 0};
let compareSrc = null;
let compareWant = null;
let syncing = false;

function compareColour() {
  return state.compare === "colour" ? (state.compareColour || "original") : state.colour;
}

function compareLight() {
  return state.compare === "light" ? state.compareLight : state.light;
}

function compareChoices() {
  // The second colourway: the product's own and the visitor's colours.
  const sel = $("compare-colour");
  const keep = state.compareColour;
  sel.textContent = "";
  for (const b of document.querySelectorAll("#variants button, #my-colours button")) {
    option(sel, b.dataset.colour, b.textContent);
  }
  const keys = [...sel.options].map((o) => o.value);
  if (keep && keys.includes(keep)) sel.value = keep;
  else {
    // another than the one on show: the next of the list
    const i = keys.indexOf(state.colour);
    sel.value = keys[(i + 1) % Math.max(keys.length, 1)] || "";
  }
  state.compareColour = sel.value || null;
}

function showCompareControls() {
  $("compare-mode").value = state.compare;
  $("compare-light-label").hidden = state.compare !== "light";
  $("compare-colour-label").hidden = state.compare !== "colour";
  $("compare-figure").hidden = state.compare === "off" || !viewerOk;
  $("views-3d").classList.toggle("two", state.compare !== "off");
}

function loadCompare() {
  compareSrc = null;
  updateCompare();
}

function updateCompare() {
  showCompareControls();
  if (!viewerOk || !state.product || state.compare === "off") return;
  const colour = compareColour();
  const url = modelUrlFor(colour, compareLight());
  compareWant = variantOf(colour);
  const mv = $("viewer-b");
  const cs = window.showroomCompare;
  if (compareSrc === url) {
    if (cs.ready && (mv.variantName || null) !== compareWant) applyVariant(mv, compareWant);
    showViewLabels();
    return;
  }
  compareSrc = url;
  cs.ready = false;
  $("viewer-b-status").textContent = "loading…";
  mv.src = url;
  showViewLabels();
}

function copyCamera(from, to) {
  // cameraOrbit, cameraTarget and field of view, as <model-viewer> states them
  syncing = true;
  to.cameraOrbit = from.getCameraOrbit().toString();
  to.cameraTarget = from.getCameraTarget().toString();
  to.fieldOfView = `${from.getFieldOfView()}deg`;
  to.jumpCameraToGoal();
  window.showroomCompare.synced += 1;
  requestAnimationFrame(() => { syncing = false; });
}

function setupCompare() {
  const a = $("viewer"), b = $("viewer-b");
  b.addEventListener("load", async (ev) => {
    const cs = window.showroomCompare;
    const src = (ev.detail && ev.detail.url) || b.src;
    if ((compareWant === null || (b.availableVariants || []).includes(compareWant)) &&
        ((b.variantName || null) !== compareWant || !variantShown(b, compareWant))) {
      await applyVariant(b, compareWant);  // as the main view's: the new model's switch to it
    }
    copyCamera(a, b);
    if (!await drawnFrame(b, src)) return;  // overtaken by another model: its load is ready
    cs.loads += 1;
    cs.ready = true;
    cs.src = src;
    b.dataset.variant = b.variantName || "";
    $("viewer-b-status").textContent = "";
  });
  b.addEventListener("error", () => { $("viewer-b-status").textContent = "could not load"; });
  for (const [from, to] of [[a, b], [b, a]]) {
    from.addEventListener("camera-change", (ev) => {
      if (syncing || state.compare === "off" || ev.detail.source !== "user-interaction") return;
      copyCamera(from, to);
    });
  }
  $("compare-mode").addEventListener("change", () => {
    state.compare = $("compare-mode").value;
    writeHash();
    updateCompare();
  });
  $("compare-light").addEventListener("change", () => {
    state.compareLight = $("compare-light").value;
    writeHash();
    updateCompare();
    showWhatif();
  });
  $("compare-colour").addEventListener("change", () => {
    state.compareColour = $("compare-colour").value;
    writeHash();
    updateCompare();
  });
}

// Each view's label: its colourway and light, and what the light does to the colour.
let labelSeq = 0;

function colourName(colour) {
  const b = document.querySelector(`#variants button[data-colour="${CSS.escape(colour)}"], ` +
                                   `#my-colours button[data-colour="${CSS.escape(colour)}"]`);
  if (b) return b.textContent;
  if (colour.startsWith("lab:")) return `CIELAB ${colour.slice(4).split(",").join(", ")}`;
  return colour;
}

// The 3-D view's measured distance from the physical render under this light (the fidelity
// benchmark's figure, GET /api/products/{id} 'fidelity'); nothing where it was not measured.
function fidelityText(light) {
  const f = state.details && state.details.fidelity;
  const w = f && f.views && f.views.webgl && f.views.webgl[light];
  return w && w.text ? ` · 3-D view ${w.text} (fabric mean, measured)` : "";
}

async function showViewLabels() {
  const seq = ++labelSeq;
  const views = [["viewer-label", state.colour, state.light]];
  if (state.compare !== "off") views.push(["viewer-b-label", compareColour(), compareLight()]);
  for (const [id, colour, light] of views) {
    let text = `${colourName(colour)} under ${light}`;
    try {
      const w = await whatif(colour, light);
      if (w.available && light !== "D65") text += ` — likely within ±${w.radius_dE00.toFixed(1)} ΔE00`;
    } catch (e) { /* the label without the what-if */ }
    text += fidelityText(light);
    if (seq !== labelSeq) return;
    $(id).textContent = text;
  }
}

// --- the light switcher -----------------------------------------------------------------------
// Four lights a fabric meets: daylight D65, incandescent A, the shop's tri-band fluorescent FL11
// (TL84-like) and a white LED; any other from the list beside.

const SWITCH_LIGHTS = {"D65": "D65 daylight", "A": "A incandescent", "FL11": "FL11 (TL84-like)",
                       "LED-B3": "LED (LED-B3)"};

function setupLightSwitch(illuminants) {
  const box = $("light-switch");
  box.textContent = "";
  const byKey = Object.fromEntries(illuminants.map((i) => [i.key, i]));
  for (const [key, label] of Object.entries(SWITCH_LIGHTS)) {
    if (!byKey[key]) continue;
    const b = button("", () => setLight(key));
    b.dataset.light = key;
    b.textContent = label;
    b.title = byKey[key].label;
    box.appendChild(b);
  }
  const sel = $("compare-light");
  sel.textContent = "";
  for (const ill of illuminants) option(sel, ill.key, ill.label);
  if (byKey[state.compareLight]) sel.value = state.compareLight;
  state.compareLight = sel.value;
  showLightSwitch();
}

function showLightSwitch() {
  for (const b of $("light-switch").querySelectorAll("button")) {
    b.setAttribute("aria-pressed", b.dataset.light === state.light ? "true" : "false");
  }
}

function setLight(key) {
  state.light = key;
  $("illuminant").value = key;
  state.lights = state.lights.filter((k) => k !== state.light);
  showLightChoices();
  showLightSwitch();
  updateViewer();
  updateCompare();
  requestPreview();
  showWhatif();
}

// --- a visitor's own colour: typed, or from a photo of the fabric ----------------------------

function addMyColour(answer, label) {
  const box = $("my-colours");
  let b = box.querySelector(`button[data-colour="${CSS.escape(answer.colour)}"]`);
  if (!b) {
    b = swatchButton(answer.colour, label, answer.hex);
    b.title = `L*a*b* ${answer.Lab.join(", ")}`;
    box.appendChild(b);
  }
  $("my-colours-title").hidden = false;
  compareChoices();
  pickColour(answer.colour);
}

function setupColourEntry() {
  $("colour-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const text = $("colour-text").value.trim();
    if (!text) return;
    $("colour-status").textContent = "";
    try {
      const r = await api(`/api/colour?${new URLSearchParams({text})}`);
      addMyColour(r, r.name || text);
    } catch (e) {
      $("colour-status").textContent = e.message;
    }
  });
  $("fabric-photo-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const up = await upload("/api/uploads/photo", $("fabric-photo-file"), $("colour-status"));
    if (!up) return;
    try {
      const r = await api(`/api/colour/photo?${new URLSearchParams({photo: up.id})}`);
      $("colour-status").textContent = `the photo's mean colour: ${r.hex}`;
      addMyColour(r, `photo ${up.name || ""}`.trim());
    } catch (e) {
      $("colour-status").textContent = e.message;
    }
  });
}

// --- physical render jobs -------------------------------------------------------------------

async function submitJob() {
  const [w, h] = $("job-size").value.split("x").map(Number);
  const body = {product: state.product, colour: state.colour, part: state.part,
                illuminants: jobLights(), width: w, height: h,
                spp: Number($("job-spp").value)};
  // the colourway a picked colour goes over and the region it dyes, as the 3-D view's
  if (isDye(state.colour) && state.base) body.base = state.base;
  if (isDye(state.colour) && state.region) body.region = Number(state.region);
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
      await loadIlluminants();
      setLight(r.id);
    }
  });
  $("glb-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const r = await upload("/api/uploads/glb", $("glb-file"), $("glb-status"));
    if (r) {
      await loadProducts();
      await selectProduct(r.product.id, true);
      loadThumbnails();
    }
  });
}

// --- start ----------------------------------------------------------------------------------

async function start() {
  readHash();
  $("region-clear").hidden = state.region === null;
  setupTabs();
  setupUploads();
  setupColourEntry();
  $("part").addEventListener("change", () => { state.part = $("part").value; updateViewer(); requestPreview(); });
  $("illuminant").addEventListener("change", () => setLight($("illuminant").value));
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
  if (viewerOk) setupCompare();
  const [products] = await Promise.all([loadProducts(), loadDyes(), loadIlluminants()]);
  // Opens on the product the hash names, else the first with colourways of its own in a glTF
  // (a real product), else the first.
  const first = products.find((p) => p.id === state.product) ||
    products.find((p) => p.kind === "gltf" && p.variants.length) || products[0];
  if (first) await selectProduct(first.id, false);
  showWhatif();
  const job = state.job || localStorage.getItem("showroom.job");
  if (job) followJob(job);
  document.body.dataset.ready = "true";
  loadThumbnails();
}

start().catch((e) => { $("preview-status").textContent = `could not start: ${e.message}`; });
