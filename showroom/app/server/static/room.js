// The room view: plain JavaScript, no build step. Lists rooms and products (/api/rooms), sends
// one render job (/api/room/jobs), follows it (/api/jobs/{id}) and shows every light's picture,
// the first one at once and refined (physical.js).
"use strict";

// $, api, option and MAX_LIGHTS: common.js; lightChoices: lights.js; submitPhysical: physical.js.
let listing = null;

function fillRoomColours() {
  const room = listing.rooms.find((r) => r.id === $("room").value);
  const sel = $("room-colour");
  sel.textContent = "";
  option(sel, "original", "as the scene has it");
  for (const v of (room ? room.variants : [])) option(sel, `variant:${v}`, v);
}

function itemRow(i, defaultId, defaultVariant) {
  // One placed product: which, its colourway (a variant, or a colour on a part).
  const row = document.createElement("fieldset");
  row.className = "room-item";
  row.dataset.index = String(i);
  const legend = document.createElement("legend");
  legend.textContent = `Product ${i + 1}`;
  const prod = document.createElement("select");
  prod.className = "item-product";
  option(prod, "", "(none)");
  for (const p of listing.products) option(prod, p.id, p.title);
  prod.value = defaultId || "";
  const colour = document.createElement("select");
  colour.className = "item-colour";
  const part = document.createElement("select");
  part.className = "item-part";
  const custom = document.createElement("input");
  custom.className = "item-custom";
  custom.placeholder = "or a colour: #7a3b52, lab:45,30,-20, colorchecker:blue";
  custom.size = 34;
  const fill = () => {
    const p = listing.products.find((q) => q.id === prod.value);
    colour.textContent = "";
    part.textContent = "";
    option(colour, "original", "as the file has it");
    if (p) {
      for (const v of p.variants) option(colour, `variant:${v}`, v);
      for (const q of p.parts) option(part, q.id, q.label);
    }
    if (defaultVariant && p && p.variants.includes(defaultVariant)) colour.value = `variant:${defaultVariant}`;
    defaultVariant = null;
  };
  prod.addEventListener("change", fill);
  fill();
  const l1 = document.createElement("label");
  l1.append("Product ", prod);
  const l2 = document.createElement("label");
  l2.append(" Colourway ", colour);
  const l3 = document.createElement("label");
  l3.append(" Part ", part, " ", custom);
  row.append(legend, l1, l2, l3);
  return row;
}

function items() {
  const out = [];
  for (const row of document.querySelectorAll(".room-item")) {
    const product = row.querySelector(".item-product").value;
    if (!product) continue;
    const custom = row.querySelector(".item-custom").value.trim();
    const item = {product, colour: custom || row.querySelector(".item-colour").value};
    if (custom) item.part = row.querySelector(".item-part").value;
    out.push(item);
  }
  return out;
}

function lights() {
  return [...$("room-lights").querySelectorAll("input:checked")].map((i) => i.value);
}

async function start() {
  const [rooms, ills] = await Promise.all([api("/api/rooms"), api("/api/illuminants")]);
  listing = rooms;
  $("max-products").textContent = String(rooms.max_products);
  for (const r of rooms.rooms) option($("room"), r.id, r.title);
  const params = new URLSearchParams(location.hash.slice(1));
  if (params.get("room")) $("room").value = params.get("room");
  else if (rooms.rooms.some((r) => r.id === "scene-room")) $("room").value = "scene-room";
  $("room").addEventListener("change", fillRoomColours);
  fillRoomColours();
  // By default: the chair and the velvet sofa where the catalogue has them.
  const wanted = ["gltf-sheenchair", "gltf-glamvelvetsofa"].filter((id) => rooms.products.some((p) => p.id === id));
  for (let i = 0; i < rooms.max_products; i++) $("items").appendChild(itemRow(i, wanted[i], null));
  lightChoices($("room-lights"), ills.illuminants, (key) => key === "D65" || key === "A",
               (keys) => keys.length <= MAX_LIGHTS);
  $("room-render").addEventListener("click", render);
  document.body.dataset.ready = "true";
}

async function render() {
  const [w, h] = $("room-size").value.split("x").map(Number);
  const body = {room: $("room").value, room_colour: $("room-colour").value, items: items(),
                illuminants: lights(), width: w, height: h, spp: Number($("room-spp").value)};
  $("room-error").textContent = "";
  $("room-renders").textContent = "";
  $("room-verdict").textContent = "";
  await submitPhysical("/api/room/jobs", () => body, "room", "render", 500, show);
}

function show(id, res) {
  const files = Object.fromEntries(res.files.map((f) => [f.name, f.url]));
  // The finished renders replace the progressive picture (the first is made of its passes);
  // its caption (samples, noise floor, how) stays.
  $("room-physical").querySelector("img").hidden = true;
  res.illuminants.forEach((ill, i) => {
    const f = document.createElement("figure");
    const img = document.createElement("img");
    img.src = files[`render-${i + 1}.png`];
    img.alt = `The room under ${ill.label}`;
    img.className = "room-render";
    const c = document.createElement("figcaption");
    c.textContent = ill.label;
    f.append(img, c);
    $("room-renders").appendChild(f);
  });
  if (res.pairs) {
    const p = res.pairs;
    $("room-verdict").textContent = (p.warning ? "Metamerism risk: " : "Colour holds: ") +
      `the placed products' colour changes by at most ΔE00 ${p.worst_dE00.toFixed(2)} (${p.worst.join(" to ")}) after adaptation (tolerance ${p.tolerance}).`;
  }
  const placed = (res.request.placements || []).map((q) => `${q.title}${q.scaled ? ` (scaled ×${q.scale} to fit its place)` : ""}`);
  $("room-notes").textContent = placed.length ? `Placed: ${placed.join(", ")}. ${res.render.spp} spp, ${res.render.width} × ${res.render.height}.` : "";
  document.body.dataset.rendered = id;
}

start().catch((e) => { $("room-error").textContent = `could not start: ${e.message}`; });
