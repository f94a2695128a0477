// The platform in 3-D (three.js): base,
// the six legs of platform.kinematics coloured by their stroke usage, the moving platform with a
// schematic cockpit, and the workspace envelope (the per-DOF translation box of platform.limits
// around the neutral pose). Drawn when asked (view.update(): main.js at most 12.5 times a second, a
// replay's steps), only when the pose or the legs' usage changed, the camera moved, and the view is
// on screen; at most every MIN_INTERVAL_MS. Frames: docs/design/frames.md (x forward, y right, z down); three.js is y up.
// Its own bundle (web/build.mjs), loaded by main.js after the live page is up; it is handed what it
// draws (mountView3d's arguments) and imports nothing of the page.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

// Software GL (no GPU here, or a blocklisted one) renders the antialiased scene in the GPU
// process: each picture costs. At most one every 60 ms: asked by main.js's redraws (70 ms and more
// apart), it draws in their animation frame, the page's one lifecycle of that frame.
const MIN_INTERVAL_MS = 60;

// World (x fwd, y right, z down) → three.js (X right, Y up, Z backward): a proper rotation.
const toThree = (v) => new THREE.Vector3(v[1], -v[2], -v[0]);

// R = Rz(yaw)·Ry(pitch)·Rx(roll), body to inertial (docs/design/frames.md).
function rotate(p, roll, pitch, yaw) {
  const cr = Math.cos(roll), sr = Math.sin(roll), cp = Math.cos(pitch), sp = Math.sin(pitch);
  const cy = Math.cos(yaw), sy = Math.sin(yaw);
  const [x, y, z] = p;
  return [
    cy * cp * x + (cy * sp * sr - sy * cr) * y + (cy * sp * cr + sy * sr) * z,
    sy * cp * x + (sy * sp * sr + cy * cr) * y + (sy * sp * cr - cy * sr) * z,
    -sp * x + cp * sr * y + cp * cr * z,
  ];
}

function webglAvailable() {
  try {
    const c = document.createElement('canvas');
    return !!(c.getContext('webgl2') || c.getContext('webgl'));
  } catch (e) { return false; }
}

function usageColor(u) {
  const c = new THREE.Color();
  const k = Math.max(0, Math.min(1, u));
  // green (0) → amber (0.7) → red (1)
  if (k < 0.7) c.setRGB(0.12 + 0.66 * (k / 0.7), 0.62 - 0.16 * (k / 0.7), 0.33 - 0.33 * (k / 0.7));
  else c.setRGB(0.78 + 0.06 * ((k - 0.7) / 0.3), 0.46 - 0.19 * ((k - 0.7) / 0.3), 0.0 + 0.27 * ((k - 0.7) / 0.3));
  return c;
}

// Draws into `host` (the canvas) and `info` (a caption) the rig of `config` (GET /api/config:
// kinematics, limits) at the pose of `latest()`'s frame: {n: frames received, f: the newest}.
// Returns the view's state {ready, frames, legLengths, frameLegs, pose, error, off}.
export function mountView3d({ host, info, config, latest }) {
  const view = { ready: false, legLengths: null, frames: 0, error: null, off: false };
  const kin = config.kinematics;
  if (!webglAvailable()) {
    view.error = 'WebGL is not available in this browser: the 3-D view is off (the 2-D views below remain)';
    info.textContent = view.error;
    host.hidden = true;
    return view;
  }
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(getComputedStyle(document.body).getPropertyValue('--panel').trim() || '#ffffff');
  const camera = new THREE.PerspectiveCamera(35, 2, 0.1, 50);
  host.appendChild(renderer.domElement);
  scene.add(new THREE.AmbientLight(0xffffff, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(2, 5, 3);
  scene.add(sun);

  const b2p = kin.base_to_platform_m;
  // Base plate and floor grid.
  const baseShape = new THREE.BufferGeometry().setFromPoints(kin.base_joints_m.concat([kin.base_joints_m[0]]).map(toThree));
  scene.add(new THREE.Line(baseShape, new THREE.LineBasicMaterial({ color: 0x52606d })));
  const grid = new THREE.GridHelper(3, 12, 0xc9d2dc, 0xe4e7eb);
  grid.position.y = -0.001;
  scene.add(grid);

  // Workspace envelope: the translation box of platform.limits around the neutral platform origin.
  const lim = config.limits;
  const lo = [lim.x.min, lim.y.min, lim.z.min], hi = [lim.x.max, lim.y.max, lim.z.max];
  const corners = [];
  for (const ix of [0, 1]) for (const iy of [0, 1]) for (const iz of [0, 1]) {
    corners.push([b2p[0] + (ix ? hi[0] : lo[0]), b2p[1] + (iy ? hi[1] : lo[1]), b2p[2] + (iz ? hi[2] : lo[2])]);
  }
  const edges = [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]];
  const envGeom = new THREE.BufferGeometry().setFromPoints(edges.flatMap(([a, b]) => [toThree(corners[a]), toThree(corners[b])]));
  const envelope = new THREE.LineSegments(envGeom, new THREE.LineDashedMaterial({ color: 0x2563eb, dashSize: 0.04, gapSize: 0.03 }));
  envelope.computeLineDistances();
  scene.add(envelope);
  const refPoint = new THREE.Mesh(new THREE.SphereGeometry(0.025, 12, 8), new THREE.MeshBasicMaterial({ color: 0x2563eb }));
  scene.add(refPoint);

  // Legs: one cylinder each, placed per frame.
  const legs = [];
  for (let i = 0; i < 6; i++) {
    const m = new THREE.Mesh(new THREE.CylinderGeometry(0.035, 0.035, 1, 10), new THREE.MeshLambertMaterial({ color: 0x1f9d55 }));
    scene.add(m);
    legs.push(m);
  }
  // The moving platform: its joint hexagon and a schematic cockpit (seat, back, wheel) on it.
  const top = new THREE.Group();
  scene.add(top);
  const deckShape = new THREE.Shape(kin.platform_joints_m.map((p) => new THREE.Vector2(p[1], p[0])));
  const deck = new THREE.Mesh(new THREE.ShapeGeometry(deckShape), new THREE.MeshLambertMaterial({ color: 0x9fb3c8, side: THREE.DoubleSide }));
  // ShapeGeometry lies in its XY plane: (y right, x forward) → three (X right, -Z forward): rotate about X.
  deck.rotation.x = -Math.PI / 2;
  top.add(deck);
  const cockpitMat = new THREE.MeshLambertMaterial({ color: 0x334e68 });
  const seat = new THREE.Mesh(new THREE.BoxGeometry(0.5, 0.12, 0.55), cockpitMat);
  seat.position.set(0, 0.12, 0.1);
  const back = new THREE.Mesh(new THREE.BoxGeometry(0.5, 0.65, 0.1), cockpitMat);
  back.position.set(0, 0.45, 0.38);
  const dash = new THREE.Mesh(new THREE.BoxGeometry(0.9, 0.3, 0.12), new THREE.MeshLambertMaterial({ color: 0x52606d }));
  dash.position.set(0, 0.45, -0.55);
  const nose = new THREE.Mesh(new THREE.ConeGeometry(0.06, 0.16, 12), new THREE.MeshBasicMaterial({ color: 0xd64545 }));
  nose.rotation.x = -Math.PI / 2;
  nose.position.set(0, 0.05, -0.8);
  top.add(seat, back, dash, nose);

  function size() {
    const w = Math.max(240, host.clientWidth || 400);
    const h = Math.round(Math.min(320, Math.max(200, w * 0.55)));
    renderer.setSize(w, h, true);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  // The whole rig in view: base to cockpit top is about |base_to_platform| + 0.8 m.
  const height = Math.abs(b2p[2]) + 0.8;
  const centre = toThree([b2p[0], b2p[1], -height / 2]);
  const dist = (height / 2) / Math.tan((camera.fov / 2) * Math.PI / 180) * 1.25;
  const dir = new THREE.Vector3(0.55, 0.32, 0.77).normalize();
  camera.position.copy(centre).addScaledVector(dir, dist);
  camera.lookAt(centre);
  // Orbitable: drag to turn about the rig, wheel to zoom, right-drag to pan; double-click: back.
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.copy(centre);
  controls.enableDamping = false;
  controls.update();
  controls.saveState();
  controls.addEventListener('change', () => { view.orbits++; redraw = true; requestAnimationFrame(draw); });
  renderer.domElement.addEventListener('dblclick', () => { controls.reset(); redraw = true; requestAnimationFrame(draw); });
  view.orbits = 0;
  view.camera = () => camera.position.toArray();
  let redraw = false;
  size();
  window.addEventListener('resize', () => { size(); redraw = true; update(); });

  // On screen or not (scrolled away, the wall view): nothing is drawn while it is not.
  let visible = true;
  if (typeof IntersectionObserver === 'function') {
    new IntersectionObserver((entries) => {
      visible = entries[entries.length - 1].isIntersecting;
      if (visible) { redraw = true; update(); }
    }).observe(host);
  }

  const up = new THREE.Vector3(0, 1, 0);
  let drawnFrame = -1;
  let drawnKey = '';
  let lastDraw = -Infinity;
  let pending = false;
  // Something may have changed: draw in an animation frame, MIN_INTERVAL_MS after the last picture;
  // at once when called from one (`now`: its time) and the last picture is old enough.
  function update(now) {
    if (view.off) return;
    if (typeof now === 'number' && performance.now() - lastDraw >= MIN_INTERVAL_MS) { draw(now); return; }
    if (pending) return;
    pending = true;
    const wait = lastDraw + MIN_INTERVAL_MS - performance.now();
    if (wait > 0) setTimeout(() => requestAnimationFrame(draw), wait);
    else requestAnimationFrame(draw);
  }
  view.update = update;
  function draw(now) {
    pending = false;
    const { n, f } = latest();
    if ((n === drawnFrame && !redraw) || !f || view.off || !visible) return;
    drawnFrame = n;
    const pose = (f.command && f.command.pose) || [0, 0, 0, 0, 0, 0];
    const usage = (f.legs && f.legs.usage && f.legs.usage.length) || [];
    view.frameLegs = f.legs && f.legs.length ? f.legs.length.slice() : null;   // the server's, same frame
    // The same pose and leg colours make the same picture: not drawn again (a parked platform).
    const key = pose.join(',') + ';' + (Array.isArray(usage) ? usage.map((u) => (typeof u === 'number' ? u.toFixed(3) : '')).join(',') : '');
    if (key === drawnKey && !redraw) return;
    drawnKey = key;
    redraw = false;
    lastDraw = performance.now();
    const [x, y, z, roll, pitch, yaw] = pose.map((v) => (typeof v === 'number' && isFinite(v) ? v : 0));
    const origin = [b2p[0] + x, b2p[1] + y, b2p[2] + z];
    const lengths = [];
    for (let i = 0; i < 6; i++) {
      const r = rotate(kin.platform_joints_m[i], roll, pitch, yaw);
      const pj = [origin[0] + r[0], origin[1] + r[1], origin[2] + r[2]];
      const bj = kin.base_joints_m[i];
      lengths.push(Math.hypot(pj[0] - bj[0], pj[1] - bj[1], pj[2] - bj[2]));
      const a = toThree(bj), b = toThree(pj);
      const d = new THREE.Vector3().subVectors(b, a);
      const leg = legs[i];
      leg.position.copy(a).addScaledVector(d, 0.5);
      leg.scale.set(1, d.length(), 1);
      leg.quaternion.setFromUnitVectors(up, d.clone().normalize());
      leg.material.color.copy(usageColor(typeof usage[i] === 'number' ? usage[i] : 0));
    }
    view.legLengths = lengths;
    view.pose = pose.slice();
    // The platform frame in three.js: the same rotation, conjugated by the axis map.
    top.position.copy(toThree(origin));
    const m = new THREE.Matrix4();
    const e = (p) => toThree(rotate(p, roll, pitch, yaw));
    const ex = e([0, 1, 0]), ey = e([0, 0, -1]), ez = e([-1, 0, 0]);   // three's X, Y, Z axes of the platform
    m.makeBasis(ex, ey, ez);
    top.quaternion.setFromRotationMatrix(m);
    refPoint.position.copy(toThree(origin));
    renderer.render(scene, camera);
    view.frames++;
  }
  view.ready = true;
  info.textContent = 'legs coloured by stroke used (green → red) · dashed: translation envelope of platform.limits · drag to orbit, wheel to zoom, double-click: back';
  update();
  return view;
}
