// The frame in 3-D (three.js): anchors, the cables to the end-effector, the reference path and the
// path flown, the end-effector at a time picked with a slider (the paper's Figures 6-7, but
// interactive: drag to orbit, scroll to zoom). z is up, as in model.md.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

/**
 * In `el`: anchors [[x,y,z],…], the series of POST /v1/simulate (t, position, reference; a platform's
 * orientation [w,x,y,z]) and, for a rigid platform (model.md §9), its attachments b_i relative to the
 * CoM: the platform is drawn as its attachment polygons, oriented, with each cable from A_i to
 * B_i = P + R b_i. Returns a dispose function, or null where the browser has no WebGL.
 */
export function frameView(el, { anchors, series, attachments = null }) {
  el.innerHTML = "";
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch {
    el.innerHTML = `<p class="muted">This browser has no WebGL: no 3-D view.</p>`;
    return null;
  }
  const width = Math.max(320, el.clientWidth || 640), height = 420;
  renderer.setSize(width, height);
  renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
  renderer.setClearColor(0xffffff);
  el.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
  const lo = new THREE.Vector3(Infinity, Infinity, Infinity), hi = new THREE.Vector3(-Infinity, -Infinity, -Infinity);
  for (const a of anchors) { lo.min(new THREE.Vector3(...a)); hi.max(new THREE.Vector3(...a)); }
  lo.z = Math.min(lo.z, 0);
  const centre = lo.clone().add(hi).multiplyScalar(0.5), size = hi.clone().sub(lo).length();
  const camera = new THREE.PerspectiveCamera(45, width / height, size / 100, size * 20);
  camera.up.set(0, 0, 1);
  camera.position.copy(centre.clone().add(new THREE.Vector3(size * 0.62, -size * 0.76, size * 0.48)));  // the frame fills the view
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.copy(centre);
  controls.update();
  scene.add(new THREE.AmbientLight(0xffffff, 0.8));
  const light = new THREE.DirectionalLight(0xffffff, 0.8);
  light.position.set(1, -1, 2);
  scene.add(light);
  // The floor's outline and the frame's bounding box.
  const box = new THREE.Box3Helper(new THREE.Box3(lo, hi), 0xcccccc);
  scene.add(box);
  const grid = new THREE.GridHelper(Math.max(hi.x - lo.x, hi.y - lo.y) * 1.2, 12, 0xdddddd, 0xeeeeee);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(centre.x, centre.y, lo.z);
  scene.add(grid);
  // Axes at the world origin, 1 m long (x red, y green, z blue): the scale.
  const axes = new THREE.AxesHelper(1);
  axes.position.set(0, 0, lo.z);
  scene.add(axes);
  const r = size / 80;
  const anchorMaterial = new THREE.MeshLambertMaterial({ color: 0x222222 });
  for (const a of anchors) {
    const s = new THREE.Mesh(new THREE.SphereGeometry(r, 16, 12), anchorMaterial);
    s.position.set(...a);
    scene.add(s);
  }
  const line = (points, color, dashed = false) => {
    const g = new THREE.BufferGeometry().setFromPoints(points.map((p) => new THREE.Vector3(...p)));
    const m = dashed ? new THREE.LineDashedMaterial({ color, dashSize: size / 60, gapSize: size / 90 }) : new THREE.LineBasicMaterial({ color });
    const l = new THREE.Line(g, m);
    if (dashed) l.computeLineDistances();
    scene.add(l);
    return l;
  };
  const every = Math.max(1, Math.floor(series.t.length / 2000));
  const pick = (a) => a.filter((_, k) => k % every === 0);
  line(pick(series.reference), 0x444444, true);
  line(pick(series.position), 0x1f4e9c);
  const ee = new THREE.Group();  // the end-effector: a point mass's sphere, or the platform's body frame
  ee.add(new THREE.Mesh(new THREE.SphereGeometry(r * (attachments ? 0.8 : 1.6), 20, 14), new THREE.MeshLambertMaterial({ color: 0xd62728 })));
  if (attachments) drawPlatform(ee, attachments, r);
  scene.add(ee);
  const cables = anchors.map(() => line([[0, 0, 0], [0, 0, 0]], 0x2ca02c));
  for (const c of cables) c.frustumCulled = false;  // their geometry moves: no stale bounding sphere
  // A legend, and the time picked with a labelled slider of at most 200 steps.
  const legend = document.createElement("div");
  legend.className = "legend";
  legend.innerHTML = `<span><i style="background:#222"></i>anchors</span><span><i style="background:#2ca02c"></i>cables</span>
    <span><i style="background:#444;height:1px;border-top:2px dashed #444"></i>reference</span><span><i style="background:#1f4e9c"></i>path flown</span>
    <span><i style="background:#d62728"></i>${attachments ? "platform" : "end-effector"}</span><span>axes: 1 m (x red, y green, z blue)</span>
    <span class="muted">drag or arrow keys to orbit, scroll or +/− to zoom</span>`;
  const steps = Math.min(200, series.t.length - 1);
  const at = (v) => Math.round((v * (series.t.length - 1)) / Math.max(1, steps));
  const control = document.createElement("label");
  control.className = "inline";
  control.innerHTML = `<span>time</span>`;
  const slider = document.createElement("input");
  Object.assign(slider, { type: "range", min: 0, max: steps, value: 0, id: "frame-time" });
  slider.style.width = Math.min(width, 600) + "px";
  const label = document.createElement("output");
  label.className = "muted";
  control.append(slider, label);
  el.append(legend, control);
  // Keyboard orbit on the focused canvas: ←/→ around z, ↑/↓ up and down, +/− zoom.
  const canvas = renderer.domElement;
  canvas.tabIndex = 0;
  canvas.setAttribute("role", "img");
  canvas.setAttribute("aria-label", `The frame in 3-D: ${anchors.length} anchors, the reference and the path flown; arrow keys orbit, + and − zoom`);
  canvas.addEventListener("keydown", (e) => {
    const offset = camera.position.clone().sub(controls.target), sph = new THREE.Spherical().setFromVector3(new THREE.Vector3(offset.x, offset.z, -offset.y));
    const turn = { ArrowLeft: [-0.1, 0, 1], ArrowRight: [0.1, 0, 1], ArrowUp: [0, -0.1, 1], ArrowDown: [0, 0.1, 1], "+": [0, 0, 0.9], "=": [0, 0, 0.9], "-": [0, 0, 1.1] }[e.key];
    if (!turn) return;
    e.preventDefault();
    sph.theta += turn[0];
    sph.phi = Math.min(Math.PI - 0.05, Math.max(0.05, sph.phi + turn[1]));
    sph.radius *= turn[2];
    const v = new THREE.Vector3().setFromSpherical(sph);
    camera.position.copy(controls.target).add(new THREE.Vector3(v.x, -v.z, v.y));
    controls.update();
  });
  const place = (k) => {
    const p = series.position[k];
    ee.position.set(...p);
    if (attachments) {
      const [w, x, y, z] = series.orientation[k];
      ee.quaternion.set(x, y, z, w);
      ee.updateMatrixWorld(true);
    }
    const end = (i) => (attachments ? ee.localToWorld(new THREE.Vector3(...attachments[i])) : new THREE.Vector3(...p));
    anchors.forEach((a, i) => cables[i].geometry.setFromPoints([new THREE.Vector3(...a), end(i)]));
    label.textContent = ` t = ${series.t[k].toFixed(2)} s`;
    slider.setAttribute("aria-valuetext", `t = ${series.t[k].toFixed(2)} s`);
  };
  slider.addEventListener("input", () => place(at(+slider.value)));
  place(0);
  let frame = 0;
  const loop = () => { renderer.render(scene, camera); frame = requestAnimationFrame(loop); };
  loop();
  el.dataset.ready = "1";
  return () => {
    cancelAnimationFrame(frame);
    controls.dispose();
    scene.traverse((o) => { o.geometry?.dispose(); o.material?.dispose(); });
    renderer.dispose();
    renderer.forceContextLoss();
  };
}

// The platform in its body frame: a small sphere at each attachment and, per level (attachments at
// about the same body height), the polygon through them in angular order around the CoM, plus the
// edges from each attachment of one level to the nearest of the next: CoGiRo's two squares and the
// struts between them.
function drawPlatform(group, attachments, r) {
  const material = new THREE.LineBasicMaterial({ color: 0xd62728 });
  const dot = new THREE.MeshLambertMaterial({ color: 0x7a271a });
  const points = attachments.map((b) => new THREE.Vector3(...b));
  for (const p of points) {
    const s = new THREE.Mesh(new THREE.SphereGeometry(r * 0.5, 12, 8), dot);
    s.position.copy(p);
    group.add(s);
  }
  const span = Math.max(...points.map((p) => p.length()), 1e-9);
  const levels = [];
  for (const p of [...points].sort((a, b) => a.z - b.z)) {
    const last = levels[levels.length - 1];
    if (last && Math.abs(last[0].z - p.z) < 0.1 * span) last.push(p);
    else levels.push([p]);
  }
  for (const level of levels) {
    level.sort((a, b) => Math.atan2(a.y, a.x) - Math.atan2(b.y, b.x));
    if (level.length > 1) group.add(new THREE.LineLoop(new THREE.BufferGeometry().setFromPoints(level), material));
  }
  for (let l = 0; l + 1 < levels.length; ++l)
    for (const p of levels[l]) {
      const near = levels[l + 1].reduce((a, b) => (a.distanceTo(p) <= b.distanceTo(p) ? a : b));
      group.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints([p, near]), material));
    }
}
