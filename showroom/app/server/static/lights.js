// The lights a page offers for a physical render (index, room, dress): plain JavaScript, no build
// step. Loaded after common.js by every page (pages/page.html); its names are globals of the page.
"use strict";

// One ticked box a light in `box` (label.light-choice: the box, then the light's name), for each
// of `illuminants` (GET /api/illuminants): ticked where ticked(key). On a change, allow(keys), the
// keys ticked now, says whether the page takes it; where it does not (too many lights) the tick is
// taken back.
function lightChoices(box, illuminants, ticked, allow) {
  box.textContent = "";
  for (const ill of illuminants) {
    const label = document.createElement("label");
    label.className = "light-choice";
    const cb = document.createElement("input");
    cb.type = "checkbox";
    cb.value = ill.key;
    cb.checked = ticked(ill.key);
    cb.addEventListener("change", () => {
      if (!allow([...box.querySelectorAll("input:checked")].map((i) => i.value))) cb.checked = false;
    });
    label.append(cb, " ", ill.label);
    box.appendChild(label);
  }
}
