// Dress a product with your own photo: plain JavaScript, no build step. Upload the photo
// (/api/uploads/photo), optionally a painted region (/api/uploads/mask), then one job
// (/api/dress/jobs) running the project's product flow; follow it and show its measured errors,
// its physical picture at once and refined (physical.js).
"use strict";

// $, api, option and MAX_LIGHTS: common.js; lightChoices: lights.js; submitPhysical: physical.js.
const state = {photo: null, photoImage: null, painted: false};
window.showroomDress = {uploadMs: null, firstPreviewMs: null, t0: null};

async function loadParts() {
  const d = await api(`/api/products/${encodeURIComponent($("dress-product").value)}`);
  const sel = $("dress-part");
  sel.textContent = "";
  // the value is the object's own name (what the product flow's --part takes); the label is readable
  for (const p of d.parts) if (!p.id.startsWith("*")) option(sel, p.id.split("/").pop(), p.label);
  option(sel, "", "automatic (the product's only textured part)");
}

function colourwayRow(name, colour) {
  const row = document.createElement("div");
  row.className = "cw-row";
  const n = document.createElement("input");
  n.className = "cw-name";
  n.value = name;
  n.size = 12;
  n.setAttribute("aria-label", "Colourway name");
  const c = document.createElement("input");
  c.className = "cw-colour";
  c.value = colour;
  c.size = 22;
  c.setAttribute("aria-label", "Colourway colour (hex, lab:L,a,b, colorchecker:NAME)");
  const pick = document.createElement("input");
  pick.type = "color";
  pick.value = /^#[0-9a-f]{6}$/i.test(colour) ? colour : "#808080";
  pick.addEventListener("input", () => { c.value = pick.value; });
  row.append(n, " ", c, " ", pick);
  return row;
}

// --- painting the region over the photo (a mask in the photo's pixels = texture space) -------

function setupPaint() {
  const cv = $("paint");
  const g = cv.getContext("2d");
  let down = false;
  const dot = (ev) => {
    const r = cv.getBoundingClientRect();
    const x = ((ev.clientX - r.left) / r.width) * cv.width;
    const y = ((ev.clientY - r.top) / r.height) * cv.height;
    state.mask.beginPath();
    state.mask.arc(x, y, Math.max(4, cv.width / 24), 0, 2 * Math.PI);
    state.mask.fill();
    state.painted = true;
    drawPaint();
  };
  cv.addEventListener("pointerdown", (ev) => { down = true; dot(ev); document.querySelector("input[name=region][value=paint]").checked = true; });
  cv.addEventListener("pointermove", (ev) => { if (down) dot(ev); });
  window.addEventListener("pointerup", () => { down = false; });
  $("paint-clear").addEventListener("click", () => {
    state.mask.clearRect(0, 0, cv.width, cv.height);
    state.painted = false;
    drawPaint();
  });
  state.paintCtx = g;
}

function newMask(w, h) {
  const m = document.createElement("canvas");
  m.width = w;
  m.height = h;
  const g = m.getContext("2d");
  g.fillStyle = "#fff";
  state.maskCanvas = m;
  state.mask = g;
}

function drawPaint() {
  const cv = $("paint");
  const g = state.paintCtx;
  g.clearRect(0, 0, cv.width, cv.height);
  if (state.photoImage) g.drawImage(state.photoImage, 0, 0, cv.width, cv.height);
  g.globalAlpha = 0.45;
  g.drawImage(state.maskCanvas, 0, 0);
  g.globalAlpha = 1;
}

async function maskBlob(w, h) {
  // The painting at the photo's own size: white = recolour, black = keep.
  const out = document.createElement("canvas");
  out.width = w;
  out.height = h;
  const g = out.getContext("2d");
  g.fillStyle = "#000";
  g.fillRect(0, 0, w, h);
  g.drawImage(state.maskCanvas, 0, 0, w, h);
  return new Promise((r) => out.toBlob(r, "image/png"));
}

async function uploadPhoto(ev) {
  if (ev) ev.preventDefault();
  const file = $("photo-file").files[0];
  if (!file) { $("photo-status").textContent = "choose a photo first"; return; }
  const form = new FormData();
  form.append("file", file);
  $("photo-status").textContent = "uploading…";
  const t0 = performance.now();
  try {
    const r = await api("/api/uploads/photo", {method: "POST", body: form});
    state.photo = r;
    window.showroomDress.uploadMs = performance.now() - t0;
    $("photo-status").textContent = `uploaded: ${r.name}, ${r.width} × ${r.height} pixels`;
    const img = new Image();
    img.onload = () => { state.photoImage = img; drawPaint(); };
    img.src = URL.createObjectURL(file);
  } catch (e) {
    state.photo = null;
    $("photo-status").textContent = e.status === 413 ? `too large: ${e.message}` : `refused: ${e.message}`;
  }
}

async function dress() {
  $("dress-error").textContent = "";
  if (!state.photo) { $("dress-error").textContent = "upload a photo first"; return; }
  await submitPhysical("/api/dress/jobs", dressBody, "dress", "job", 400, show);
}

// The dress job's request, with the painted region uploaded first where there is one.
async function dressBody() {
  const region = document.querySelector("input[name=region]:checked").value;
  const colourways = {};
  for (const row of document.querySelectorAll(".cw-row")) {
    const n = row.querySelector(".cw-name").value.trim();
    const c = row.querySelector(".cw-colour").value.trim();
    if (n && c) colourways[n] = c;
  }
  const [w, h] = $("dress-size").value.split("x").map(Number);
  const body = {product: $("dress-product").value, photo: state.photo.id, colourways,
                illuminants: [...$("dress-lights").querySelectorAll("input:checked")].map((i) => i.value),
                width: w, height: h, spp: Number($("dress-spp").value),
                preview_only: $("preview-only").checked};
  if ($("dress-part").value) body.part = $("dress-part").value;
  if (region === "auto") body.regions = "auto";
  if (region === "paint") {
    if (!state.painted) throw new Error("paint the region on the photo first");
    const form = new FormData();
    form.append("file", await maskBlob(state.photo.width, state.photo.height), "region.png");
    body.mask = (await api("/api/uploads/mask", {method: "POST", body: form})).id;
  }
  window.showroomDress.t0 = performance.now();
  return body;
}

function show(id, res) {
  const base = `/api/jobs/${id}/product/`;
  const box = $("dress-renders");
  box.textContent = "";
  for (const r of res.product.renders) {
    const src = r.png || r.preview;
    if (!src) continue;
    const f = document.createElement("figure");
    const img = document.createElement("img");
    img.src = base + src;
    img.alt = `${r.colourway} under ${r.illuminant}`;
    img.className = "dress-render";
    const c = document.createElement("figcaption");
    c.textContent = `${r.colourway} · ${r.illuminant}` + (r.png ? " (physical)" : " (preview, for looking)");
    f.append(img, c);
    box.appendChild(f);
  }
  const body = $("dress-errors").querySelector("tbody");
  body.textContent = "";
  for (const r of res.product.crossval) {
    const tr = document.createElement("tr");
    const cells = [r.colourway, r.illuminant, r.route,
                   r.dE00_mean == null ? "—" : r.dE00_mean.toFixed(2),
                   r.noise_floor == null ? "—" : r.noise_floor.toFixed(2),
                   r.within_tolerance == null ? "—" : (r.within_tolerance ? "yes" : "no")];
    for (const v of cells) { const td = document.createElement("td"); td.textContent = String(v); tr.appendChild(td); }
    if (r.why) tr.title = r.why;
    body.appendChild(tr);
  }
  $("dress-errors").hidden = res.product.crossval.length === 0;
  if (res.contact_sheet) {
    $("contact-sheet").href = base + res.contact_sheet;
    $("contact-sheet").hidden = false;
  }
  if (window.showroomDress.t0 != null) window.showroomDress.firstPreviewMs = performance.now() - window.showroomDress.t0;
  document.body.dataset.dressed = id;
}

async function start() {
  const [{products}, {illuminants}] = await Promise.all([api("/api/products"), api("/api/illuminants")]);
  for (const p of products) option($("dress-product"), p.id, p.title);
  const want = products.find((p) => p.id === "gltf-sheenchair") || products.find((p) => p.kind === "gltf") || products[0];
  if (want) $("dress-product").value = want.id;
  $("dress-product").addEventListener("change", loadParts);
  await loadParts();
  $("colourways").append(colourwayRow("sage", "#6f8f72"), colourwayRow("madder", "#8a3324"),
                         colourwayRow("", ""), colourwayRow("", ""));
  lightChoices($("dress-lights"), illuminants, (key) => key === "D65", (keys) => keys.length <= MAX_LIGHTS);
  newMask($("paint").width, $("paint").height);
  setupPaint();
  drawPaint();
  $("photo-form").addEventListener("submit", uploadPhoto);
  $("dress-btn").addEventListener("click", dress);
  document.body.dataset.ready = "true";
}

start().catch((e) => { $("dress-error").textContent = `could not start: ${e.message}`; });
