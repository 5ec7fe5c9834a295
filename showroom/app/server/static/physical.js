// The progressive physical picture of a dress or room job: plain JavaScript, no build step.
// Loaded after common.js by the dress and room pages, whose job boxes are pages/physical.html's
// job_result (`${prefix}-job`, `-error`, `-physical`, `-renders`). The job's status (/api/jobs/{id}) names
// its latest picture (physical.image, served at /api/jobs/{id}/physical/pass-NNN.png) with its
// samples and measured noise floor, and `physical.pictures` every picture so far; each one not
// yet shown is decoded off screen and swapped into `#${prefix}-physical`, in order, until the
// picture is final.
"use strict";

// The page's own stamps, for the tests and the benchmark: ms from the request to each picture.
window.showroomPhysical = {t0: null, firstMs: null, finalMs: null, shown: []};

function physicalCaption(p) {
  let text = `${p.label}: ${p.spp} samples a pixel (${p.passes} pass${p.passes === 1 ? "" : "es"})`;
  if (p.floor_dE00 != null) {
    text += ` · noise floor ${p.floor_dE00.toFixed(2)} ΔE00 of the region means` +
      ` (per pixel ${p.pixel_floor_dE00.toFixed(2)})`;
  }
  return text + (p.final ? ` · final (${p.stop})` : " · refining…");
}

async function followPhysical(id, prefix, every) {
  const fig = $(`${prefix}-physical`);
  const img = fig.querySelector("img");
  img.hidden = false;  // a room's finished renders hide the last job's picture
  const stamps = window.showroomPhysical;
  stamps.t0 = performance.now();
  stamps.firstMs = stamps.finalMs = null;
  stamps.shown = [];
  fig.hidden = true;
  let shown = null;
  const tick = async () => {
    let job;
    try {
      job = await api(`/api/jobs/${id}`);
    } catch (e) {
      return;  // the job's own follower reports errors
    }
    const p = job.physical;
    if (p && p.image !== shown) {
      // Every picture written since the last poll, oldest first (the status's `pictures`),
      // so that each refinement is seen even when several passes finish between two polls.
      const seen = new Set(stamps.shown.map((s) => s.image));
      const queue = (p.pictures || []).filter((q) => !seen.has(q.image) && q.image !== p.image);
      queue.push({image: p.image, spp: p.spp});
      for (const q of queue) {
        const next = new Image();
        next.src = `/api/jobs/${id}/${q.image}`;
        try { await next.decode(); } catch (e) { continue; /* the next one is newer */ }
        img.src = next.src;
        fig.hidden = false;
        const ms = performance.now() - stamps.t0;
        if (stamps.firstMs == null) stamps.firstMs = ms;
        stamps.shown.push({image: q.image, spp: q.spp, ms,
                           floor: q.image === p.image ? p.floor_dE00 : null});
      }
      shown = p.image;
      fig.querySelector("figcaption").textContent = physicalCaption(p);
      fig.querySelector(".physical-note").textContent = `How: ${p.method}. Noise floor: ${p.estimator}.`;
      if (p.final) {
        stamps.finalMs = performance.now() - stamps.t0;
        fig.dataset.final = "true";
      }
    }
    if (p && p.final) return;
    if (job.state === "queued" || job.state === "running") setTimeout(tick, every);
  };
  delete fig.dataset.final;
  tick();
}

// Send a physical render job and follow it: POST `url` with the JSON body that makeBody() makes
// (it may upload first), then the job's progressive picture (unless the body asks for previews
// only) and the job itself (common.js's followJob every `every` ms, "The {what} …" where it did
// not finish), whose result goes to show(id, result). What is refused on the way is said in
// `#${prefix}-error`.
async function submitPhysical(url, makeBody, prefix, what, every, show) {
  try {
    const body = await makeBody();
    const job = await api(url, {method: "POST", headers: {"content-type": "application/json"},
                                body: JSON.stringify(body)});
    if (!body.preview_only) followPhysical(job.id, prefix, 250);
    followJob(job.id, prefix, what, every, (done) => show(job.id, done.result));
  } catch (e) {
    $(`${prefix}-error`).textContent = e.message;
  }
}
