// What the showroom's pages share (index, room, dress): plain JavaScript, no build step. Loaded
// before each page's own script; its names are globals of the page.
"use strict";

const $ = (id) => document.getElementById(id);
const MAX_LIGHTS = 6;  // lights one physical render job takes (the server's bound)

// fetch, with the server's JSON body; a failed request throws an Error whose message is the
// server's detail (FastAPI's validation list joined as "field: message; …") and whose .status is
// the HTTP status.
async function api(url, options) {
  const r = await fetch(url, options);
  let body = null;
  const type = r.headers.get("content-type") || "";
  if (type.includes("application/json")) body = await r.json();
  if (!r.ok) {
    const detail = body && body.detail;
    let msg = typeof detail === "string" ? detail : `HTTP ${r.status}`;
    if (Array.isArray(detail)) msg = detail.map((d) => `${(d.loc || []).join(".")}: ${d.msg}`).join("; ");
    const err = new Error(msg);
    err.status = r.status;
    throw err;
  }
  return body;
}

// Append <option value=value>label</option> to a <select>.
function option(sel, value, label) {
  const o = document.createElement("option");
  o.value = value;
  o.textContent = label;
  sel.appendChild(o);
}

// Follow a job (/api/jobs/{id}) every `every` ms until it ends, in the page's `${prefix}-job` box
// (`${prefix}-progress`, `${prefix}-stage`). A job that did not finish says so in
// `${prefix}-error` ("The {what} {state}: …"); a finished one is handed to done(job).
async function followJob(id, prefix, what, every, done) {
  $(`${prefix}-job`).hidden = false;
  const job = await api(`/api/jobs/${id}`);
  $(`${prefix}-progress`).value = job.progress || 0;
  $(`${prefix}-stage`).textContent = job.state === "queued" ? `waiting (number ${job.position})` : job.stage;
  if (job.state === "queued" || job.state === "running") {
    setTimeout(() => followJob(id, prefix, what, every, done), every);
    return;
  }
  $(`${prefix}-job`).hidden = true;
  if (job.state !== "done") {
    $(`${prefix}-error`).textContent = `The ${what} ${job.state}: ${job.error || ""}`;
    return;
  }
  done(job);
}

// --- the 3-D view's BRDF: glTF 2.0 Appendix B, as the physical render's ----------------------
// (docs/guide.md §Web showroom and catalogues.) <model-viewer> lights a product by its
// environment only, so three.js (r183, lights_physical_pars_fragment) shades it all in
// RE_IndirectSpecular_Physical, which adds Fdez-Agüera's (2019) multiple-scattering energy to
// the specular lobes (what a rough metal's single-scattering microfacets lose) and weighs the
// diffuse by 1 − (single + multiple scattering) of the dielectric. glTF 2.0 Appendix B's BRDF,
// the physical render's (render/mitsuba/gltf.py), is single scattering:
//   f = (1 − m)·[(1 − F_d)·C/π + F_d·D·V] + m·F_m·D·V,
// so under an environment each lobe reflects its single-scattering albedo E_ss = F0·A + F90·B
// (Karis 2013's split sum; three.js's table, read by showroomDFG) and the diffuse base is
// weighted by 1 − F_d over the cosine-weighted hemisphere (Schlick's F_d of v·h with the
// dielectric's F0: three.js's 1 − E_ss is about 2 % more on rough surfaces, whose microfacets
// shadow part of the specular). On the shoe's part-metallic knit (metallic 0.53, roughness 0.69
// on average) three.js's own made the page 10 % lighter and more chromatic than the physical
// render. Otherwise three.js's function (clear coat and sheen as they are); iridescence keeps
// three.js's own.
const GLTF_APPENDIX_B_GLSL = `
#ifndef USE_IRIDESCENCE
#ifdef SHOWROOM_VIS
// The studio's light as the preview has it (render/preview/shader.py), where the model carries
// the traced visibility (app/server/view_visibility.py: r the key's, g the sky's, b the
// ground's view factor, a the lit ground's) and the stage's emitters (its scene's
// extras.showroomStudio, on the page's scale): the key's irradiance from its 2 × 2 points
// (E = Φ·cosθ·cosθ'/d² each, its fall-off over the product and its soft shadow by r), the
// sky's and the floor's by what the point sees of them (the floor's key light by the lit
// ground, a: the product's own shadow on it), the ambient's light bouncing inside the occluded
// part by Jimenez et al. (2016)'s multi-bounce fit, as the preview's. Not the preview's bounce
// of the key off the product's own surfaces: on the page it made the velvet chair 0.95 L*
// and 4 C* over the physical render (bench_web_fidelity at 120 × 90, 8 spp; 0.82 ΔE00 of the
// region means without it, 1.40 with). Positions in the model's frame (<model-viewer> moves
// the model, not the camera, to its target: showroomRoot).
uniform vec3 showroomKeyPoints[ 4 ];
uniform vec3 showroomKeyNormal;
uniform vec3 showroomKeyPower;
uniform vec3 showroomSky;
uniform vec3 showroomFloorSky;
uniform vec3 showroomFloorKey;
uniform mat4 showroomRoot;
varying vec4 vShowroomVis;
varying vec3 vShowroomWorld;
vec4 showroomVis() { return clamp( vShowroomVis, 0.0, 1.0 ); }
vec3 showroomIrradiance( const in vec3 normalView, const in vec3 albedo ) {
  vec4 vis = showroomVis();
  vec3 n = inverseTransformDirection( normalView, viewMatrix );
  vec3 kn = normalize( mat3( showroomRoot ) * showroomKeyNormal );
  float kernel = 0.0;
  for ( int i = 0; i < 4; i ++ ) {
    vec3 to = ( showroomRoot * vec4( showroomKeyPoints[ i ], 1.0 ) ).xyz - vShowroomWorld;
    float d2 = max( dot( to, to ), 1e-8 );
    vec3 w = to * inversesqrt( d2 );
    kernel += max( dot( w, n ), 0.0 ) * max( - dot( w, kn ), 0.0 ) / d2;
  }
  vec3 key = showroomKeyPower * kernel * vis.r;
  vec3 ambient = showroomSky * vis.g + showroomFloorSky * vis.b + showroomFloorKey * vis.a;
  float ao = clamp( vis.g + vis.b, 0.0, 1.0 );
  vec3 a = 2.0404 * albedo - 0.3324;
  vec3 b = - 4.7951 * albedo + 0.6417;
  vec3 c = 2.7552 * albedo + 0.6903;
  vec3 multi = max( vec3( ao ), ( ( ao * a + b ) * ao + c ) * ao );
  ambient *= multi / max( ao, 1e-3 );
  vec3 e = key + ambient;
  #ifdef USE_ENVMAP
    e *= envMapIntensity;
  #endif
  return e;
}
#endif
// three.js's 16 × 16 split-sum table (A, B of roughness and n·v, height-correlated Smith GGX)
// holds its values at texel centres, (i + ½)/16, and is clamped beyond them: roughness 1 read
// as 0.97, a rough metal 12 % too bright. Extrapolated linearly beyond the outer roughness
// centres and below the first n·v centre (grazing); head-on the table is flat in n·v.
vec2 showroomDFG( const in float roughness, const in float dotNV ) {
  vec2 x = vec2( roughness, dotNV ) * 16.0 - 0.5;
  vec2 c = clamp( x, 0.0, 15.0 );
  vec2 f = texture2D( dfgLUT, ( c + 0.5 ) / 16.0 ).rg;
  float dr = x.x - c.x;
  if ( dr != 0.0 ) {
    vec2 inner = ( c + vec2( - sign( dr ), 0.0 ) + 0.5 ) / 16.0;
    f += abs( dr ) * ( f - texture2D( dfgLUT, inner ).rg );
  }
  float dv = min( x.y, 0.0 );
  if ( dv != 0.0 ) {
    f -= dv * ( f - texture2D( dfgLUT, ( c + vec2( 0.0, 1.0 ) + 0.5 ) / 16.0 ).rg );
  }
  return f;
}
void RE_IndirectSpecular_glTF( const in vec3 radiance, const in vec3 irradiance,
    const in vec3 clearcoatRadiance, const in vec3 geometryPosition, const in vec3 geometryNormal,
    const in vec3 geometryViewDir, const in vec3 geometryClearcoatNormal,
    const in PhysicalMaterial material, inout ReflectedLight reflectedLight ) {
  #ifdef SHOWROOM_VIS
    // the diffuse and the sheen lit by the studio's emitters as the point sees them; the
    // specular lobes by the environment, occluded as the ambient is
    vec3 irr = showroomIrradiance( geometryNormal, material.diffuseContribution );
    vec4 showroomV = showroomVis();
    float specOcclusion = clamp( showroomV.g + showroomV.b, 0.0, 1.0 );
  #else
    vec3 irr = irradiance;
    float specOcclusion = 1.0;
  #endif
  #ifdef USE_CLEARCOAT
    clearcoatSpecularIndirect += specOcclusion * clearcoatRadiance * EnvironmentBRDF(
        geometryClearcoatNormal, geometryViewDir, material.clearcoatF0, material.clearcoatF90,
        material.clearcoatRoughness );
  #endif
  #ifdef USE_SHEEN
    sheenSpecularIndirect += irr * material.sheenColor * IBLSheenBRDF( geometryNormal,
        geometryViewDir, material.sheenRoughness ) * RECIPROCAL_PI;
  #endif
  float dotNV = saturate( dot( geometryNormal, geometryViewDir ) );
  vec2 fab = showroomDFG( material.roughness, dotNV );
  vec3 singleDielectric = material.specularColor * fab.x + material.specularF90 * fab.y;
  vec3 singleMetallic = material.diffuseColor * fab.x + material.specularF90 * fab.y;
  vec3 indirectSpecular = specOcclusion * radiance *
      mix( singleDielectric, singleMetallic, material.metalness );
  #ifdef SHOWROOM_DIFFUSE_ONLY
    indirectSpecular = vec3( 0.0 );  // the page's floor: Lambertian, as the physical stage's
  #endif
  // (1 − F_d) over the cosine-weighted hemisphere: 1 − F0 − (F90 − F0)·G5(μo), G5 the mean of
  // (1 − v·h)⁵ (0.028 at grazing, 0 head-on; fitted within 0.001)
  float g5 = 0.0282 * pow( 1.0 - dotNV, 2.5 );
  vec3 diffuseWeight = 1.0 - material.specularColor -
      ( material.specularF90 - material.specularColor ) * g5;
  #ifdef SHOWROOM_DIFFUSE_ONLY
    diffuseWeight = vec3( 1.0 );
  #endif
  vec3 indirectDiffuse = material.diffuseContribution * diffuseWeight * irr * RECIPROCAL_PI;
  #ifdef USE_SHEEN
    float sheenEnergyComp = 1.0 - max3( material.sheenColor ) *
        IBLSheenBRDF( geometryNormal, geometryViewDir, material.sheenRoughness );
    indirectSpecular *= sheenEnergyComp;
    indirectDiffuse *= sheenEnergyComp;
  #endif
  reflectedLight.indirectSpecular += indirectSpecular;
  reflectedLight.indirectDiffuse += indirectDiffuse;
}
#undef RE_IndirectSpecular
#define RE_IndirectSpecular RE_IndirectSpecular_glTF
#endif
`;
const GLTF_INCLUDE = "#include <lights_physical_pars_fragment>";

// The vertex shader's part where the model carries the traced visibility: it and the
// point's position in the world, for the fragment shader; the glTF occlusion map left out there
// (the traced visibility is the occlusion, as the physical render finds its own:
// render/mitsuba/scene.py reads no occlusion map).
const SHOWROOM_VIS_VERTEX = `
#ifdef SHOWROOM_VIS
attribute vec4 _visibility;
varying vec4 vShowroomVis;
varying vec3 vShowroomWorld;
#endif
void main() {`;
const SHOWROOM_VIS_VERTEX_MAIN = `#include <project_vertex>
#ifdef SHOWROOM_VIS
  vShowroomVis = _visibility;
  vShowroomWorld = ( modelMatrix * vec4( transformed, 1.0 ) ).xyz;
#endif`;

// Each material lit by the traced visibility → its model's root (not in userData: three.js
// clones a material's userData through JSON, and a variant's copy, made by cloning, would carry
// the whole scene).
const studioRoots = new WeakMap();

function gltfBrdf(shader) {
  shader.fragmentShader = shader.fragmentShader.replace(
    GLTF_INCLUDE, `${GLTF_INCLUDE}\n${GLTF_APPENDIX_B_GLSL}`);
  if (!(this && this.defines && "SHOWROOM_VIS" in this.defines)) return;
  const studio = this.userData && this.userData.showroomStudio;
  const root = studioRoots.get(this);
  if (!studio || !root) {
    // a copy of a traced material (a variant made in the page) before shadeAsGltf has found
    // its model: lit by the environment until then (gltfKey keeps the two programs apart)
    shader.vertexShader = `#undef SHOWROOM_VIS\n${shader.vertexShader}`;
    shader.fragmentShader = `#undef SHOWROOM_VIS\n${shader.fragmentShader}`;
    return;
  }
  shader.vertexShader = shader.vertexShader.replace("void main() {", SHOWROOM_VIS_VERTEX)
    .replace("#include <project_vertex>", SHOWROOM_VIS_VERTEX_MAIN);
  shader.fragmentShader = shader.fragmentShader.replace(
    "#include <aomap_fragment>", "#ifndef SHOWROOM_VIS\n#include <aomap_fragment>\n#endif");
  Object.assign(shader.uniforms, {
    showroomKeyPoints: {value: Float32Array.from(studio.keyPoints)},
    showroomKeyNormal: {value: Float32Array.from(studio.keyNormal)},
    showroomKeyPower: {value: Float32Array.from(studio.keyPower)},
    showroomSky: {value: Float32Array.from(studio.sky)},
    showroomFloorSky: {value: Float32Array.from(studio.floorSky)},
    showroomFloorKey: {value: Float32Array.from(studio.floorKey)},
    showroomRoot: {value: root.matrixWorld},
  });
}

// The model's root (the glTF scene's group, whose extras carry the stage's emitters) above a
// mesh; null where there is none.
function studioRoot(o) {
  for (let p = o; p; p = p.parent) {
    if (p.userData && p.userData.showroomStudio) return p;
  }
  return null;
}

function gltfKey() {
  return studioRoots.has(this) ? "showroom-gltf-appendix-b-traced" : "showroom-gltf-appendix-b";
}

// <model-viewer>'s three.js scene (its internal `scene` symbol, <model-viewer> 4.4 of
// package-lock.json); null where it is not found.
function modelScene(mv) {
  const sym = Object.getOwnPropertySymbols(mv).find((s) => s.description === "scene");
  return (sym && mv[sym]) || null;
}

// Resolves true once `mv` has drawn the model `src` in a frame begun after this call: loaded,
// with the variant and materials then on show, shadeAsGltf's patch compiled in (three.js
// compiles a material's program in the render that first draws it) and the pixels in the
// view's canvas (<model-viewer> counts a scene's renders after drawing and copying them). False
// as soon as `src` is no longer the model asked for: a load that another src overtook is not
// the one on show, and the later load's own event follows. A view out of sight is drawn once
// only (<model-viewer> skips it after its first frame): loaded and drawn once is drawn. Not a
// fixed wait: on a loaded machine <model-viewer>'s load event may come before any frame
// (its own wait for two frames gives up after 0.5 s), and the first frame after the patch
// recompiles every material. At most a minute.
function drawnFrame(mv, src) {
  const scene = modelScene(mv);
  if (!scene || typeof scene.renderCount !== "number") {
    return new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(
      () => r(mv.src === src))));
  }
  const start = scene.renderCount;
  const t0 = performance.now();
  scene.queueRender();
  return new Promise((resolve) => {
    const check = () => {
      if (mv.src !== src) return resolve(false);
      const drawn = mv.loaded &&
        (scene.renderCount > start || (!mv.modelIsVisible && scene.renderCount > 0));
      if (drawn || performance.now() - t0 > 60000) return resolve(true);
      requestAnimationFrame(check);
    };
    requestAnimationFrame(check);
  });
}

const gltfCompiled = new WeakSet();  // materials recompiled once the patch was in

// Every standard (and physical) material of three.js shaded with GLTF_APPENDIX_B_GLSL: the
// patch goes on three.js's Material prototype (the class that owns onBeforeCompile), so a
// variant's material or a new model's, compiled later, has it too; the materials on show in
// `mv` are recompiled. A mesh whose model carries the traced visibility (its attribute
// `_visibility`, the server's `_VISIBILITY`, and its scene's extras.showroomStudio) is lit by
// the studio's emitters as the preview lights it (SHOWROOM_VIS above). Returns {materials,
// shaded, traced}: the standard materials on show in `mv`, those that carry the patch and
// those lit by the traced visibility; null where <model-viewer>'s three.js scene is not found
// (its internal `scene` symbol, <model-viewer> 4.4 of package-lock.json).
function shadeAsGltf(mv) {
  const scene = modelScene(mv);
  if (!scene || typeof scene.traverse !== "function") return null;
  let materials = 0;
  let shaded = 0;
  let traced = 0;
  scene.traverse((o) => {
    const list = Array.isArray(o.material) ? o.material : (o.material ? [o.material] : []);
    const root = o.geometry && o.geometry.attributes && o.geometry.attributes._visibility
      ? (studioRoot(o) || o.userData.showroomFloorOf || null) : null;
    for (const m of list) {
      if (!m.isMeshStandardMaterial) continue;
      materials += 1;
      if (root && studioRoots.get(m) !== root) {  // lit by the studio's emitters, traced
        m.userData.showroomStudio = root.userData.showroomStudio;
        studioRoots.set(m, root);
        m.defines = Object.assign({}, m.defines, {SHOWROOM_VIS: ""});
        gltfCompiled.delete(m);
      }
      if (root) traced += 1;
      let owner = Object.getPrototypeOf(m);
      while (owner && !Object.prototype.hasOwnProperty.call(owner, "onBeforeCompile")) {
        owner = Object.getPrototypeOf(owner);
      }
      if (owner && owner.onBeforeCompile !== gltfBrdf) {
        owner.onBeforeCompile = gltfBrdf;
        owner.customProgramCacheKey = gltfKey;
      }
      if (m.onBeforeCompile !== gltfBrdf) continue;  // a material with its own: left as it is
      shaded += 1;
      if (!gltfCompiled.has(m)) {
        gltfCompiled.add(m);
        m.needsUpdate = true;
      }
    }
  });
  if (typeof scene.queueRender === "function") scene.queueRender();
  return {materials, shaded, traced};
}

// The studio's grey-card floor under the model, as the physical stage has it
// (pipeline/studio.py): the grid, its traced visibility (the product's shadow on it) and its
// albedo under the light on show, from the model's extras.showroomStudio.floor
// (app/server/view_visibility.py), drawn beside the model and lit by the same SHOWROOM_VIS
// path, a diffuse card without a specular lobe (as the physical render's "diffuse" floor).
// Not in the model: <model-viewer> frames the camera and its bounds by the model's vertices,
// so the floor is the model root's sibling with its transform, the view's far plane reaching
// the floor's edge, and <model-viewer>'s own contact shadow off while it is drawn (the traced
// shadow is on the floor). One floor a view: the last model's; a model without none.
const studioFloors = new WeakMap();  // view → {mesh, root, shadow: the page's shadow-intensity}

function showroomFloor(mv, THREE, root, floor) {
  const nx = floor.xs.length;
  const nz = floor.zs.length;
  const position = new Float32Array(nx * nz * 3);
  for (let j = 0; j < nz; j += 1) {
    for (let i = 0; i < nx; i += 1) {
      position.set([floor.xs[i], floor.y, floor.zs[j]], (j * nx + i) * 3);
    }
  }
  const index = [];
  for (let j = 0; j + 1 < nz; j += 1) {
    for (let i = 0; i + 1 < nx; i += 1) {
      const a = j * nx + i;
      index.push(a, a + nx, a + 1, a + 1, a + nx, a + nx + 1);
    }
  }
  const raw = atob(floor.visibility);
  const bytes = new Uint8Array(raw.length);
  for (let k = 0; k < raw.length; k += 1) bytes[k] = raw.charCodeAt(k);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(position, 3));
  geometry.setAttribute("normal", new THREE.BufferAttribute(
    new Float32Array(nx * nz * 3).map((_, k) => (k % 3 === 1 ? 1 : 0)), 3));
  geometry.setAttribute("_visibility", new THREE.BufferAttribute(new Float32Array(bytes.buffer), 4));
  geometry.setIndex(index);
  const material = new THREE.Material({color: new THREE.Color(...floor.albedo), roughness: 1,
    metalness: 0});
  material.defines = Object.assign({}, material.defines, {SHOWROOM_DIFFUSE_ONLY: ""});
  const mesh = new THREE.Mesh(geometry, material);
  mesh.name = "showroom-studio-floor";
  mesh.userData.showroomFloorOf = root;
  // Not a thing to point at: the floor is the stage, not the product (as <model-viewer>'s own
  // shadow plane), so a hover or a click over it meets nothing, and the viewer's hit test does
  // not cast its ~100k triangles in JavaScript (21 ms a ray on the shoe, against 1.7 ms).
  mesh.raycast = () => {};
  mesh.position.copy(root.position);
  mesh.quaternion.copy(root.quaternion);
  mesh.scale.copy(root.scale);
  return mesh;
}

// The model's floor on show in `mv` where its model carries one, none otherwise.
function placeFloor(mv) {
  const scene = modelScene(mv);
  const held = studioFloors.get(mv);
  let root = null;
  if (scene && typeof scene.traverse === "function") {
    scene.traverse((o) => { if (!root && o.userData && o.userData.showroomStudio) root = o; });
  }
  const floor = root && root.userData.showroomStudio.floor;
  if (held && held.root === root && floor) return;
  if (held) {
    if (held.mesh.parent) held.mesh.parent.remove(held.mesh);
    held.mesh.geometry.dispose();
    held.mesh.material.dispose();
    delete scene.farRadius;
    mv.shadowIntensity = held.shadow;
    studioFloors.delete(mv);
  }
  const THREE = root && root.parent && floor ? threeOf(root) : null;
  if (!THREE) return;
  const mesh = showroomFloor(mv, THREE, root, floor);
  root.parent.add(mesh);
  studioFloors.set(mv, {mesh, root, shadow: mv.shadowIntensity});
  mv.shadowIntensity = 0;
  // the far plane past the floor's edge (<model-viewer> sets it at twice farRadius)
  const corner = Math.hypot(floor.xs[0] - floor.xs[floor.xs.length - 1],
    floor.zs[0] - floor.zs[floor.zs.length - 1]) / 2 * root.scale.x;
  const own = Object.getPrototypeOf(scene).farRadius;
  scene.farRadius = function farRadius() { return Math.max(own.call(this), corner); };
  const camera = scene.camera || (typeof scene.getCamera === "function" && scene.getCamera());
  if (camera && camera.isPerspectiveCamera && camera.far < 2 * corner) {
    camera.far = 2 * corner;
    camera.near = Math.max(camera.near, camera.far / 1000);
    camera.updateProjectionMatrix();
  }
}

// three.js's classes as <model-viewer> bundles them (no module of its own on the page): the
// constructors of the objects it made for the model (a standard material's, the floor's).
function threeOf(root) {
  let mesh = null;
  root.traverse((o) => {
    const m = o.isMesh && (Array.isArray(o.material) ? o.material[0] : o.material);
    if (!mesh && m && m.isMeshStandardMaterial && m.color) mesh = o;
  });
  if (!mesh) return null;
  const material = Array.isArray(mesh.material) ? mesh.material[0] : mesh.material;
  return {Mesh: mesh.constructor, BufferGeometry: mesh.geometry.constructor,
    BufferAttribute: mesh.geometry.attributes.position.constructor,
    Material: material.constructor, Color: material.color.constructor};
}

// Each 3-D view of the page shaded so after its model loads and after each variant switch;
// window.showroomShading: each view's id → shadeAsGltf's last answer (for the page's tests and
// benchmarks/bench_web_fidelity.py).
window.showroomShading = {};
for (const mv of document.querySelectorAll("model-viewer")) {
  const shade = () => { window.showroomShading[mv.id] = shadeAsGltf(mv); };
  mv.addEventListener("load", () => { placeFloor(mv); shade(); });
  mv.addEventListener("variant-applied", shade);
}
