// The 3D replay of one co-simulation run (results/<scenario>/replay.html).
//
// tools/amfmu/replay.py writes the page: this file and vendor/three-bundle.min.js (global
// THREE) inlined as classic scripts, and the run's data as JSON in <script id="replay-data">:
// the poses of every body (helicopter, arm links, end-effector frame) at the display frames,
// computed with Pinocchio from the run's base pose and joint angles (no kinematics here), the
// paths, the CoM, the external wrenches, the joint-limit flags, and |ee_err| at every sample
// for the plot. Positions are stored relative to `origin` as float32 and added back in float64.
//
// window.replay: state(), seek(t), play(), pause(), setSpeed(x), setFollow(on), screen(body).
(function () {
  'use strict';

  const D = JSON.parse(document.getElementById('replay-data').textContent);
  const $ = (id) => document.getElementById(id);

  function decode(b64, Type) {
    const bin = atob(b64);
    const n = bin.length;
    const bytes = new Uint8Array(n);
    for (let i = 0; i < n; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  // ---- the run's data ----
  const F = D.frames;
  const nF = F.n;
  const T = decode(F.t, Float64Array); // frame times, s (exact CSV times)
  const ROW = decode(F.row, Int32Array); // each frame's row of the time series
  const POSE = decode(F.poses, Float32Array); // nF x nBodies x (p - origin, quaternion xyzw)
  const EE = decode(F.ee, Float32Array); // nF x 3, the end-effector frame's position - origin
  const EE_REF = decode(F.ee_ref, Float32Array);
  const COM = decode(F.com, Float32Array);
  const COM_REF = F.com_ref ? decode(F.com_ref, Float32Array) : null;
  const Q = decode(F.q, Float32Array); // nF x nJ, rad
  const LIMIT = decode(F.limit_mask, Uint8Array); // bit k: joint k outside its URDF limits
  const O = D.origin;
  const bodies = D.bodies;
  const nB = bodies.length;
  const joints = D.joints;
  const nJ = joints.length;
  const P = D.plot;
  const ERR = decode(P.err, Float32Array); // |ee_err| at every row of the time series, m
  const nS = ERR.length;
  const PT = P.t ? decode(P.t, Float64Array) : null; // the sample times when not uniform
  const sampleTime = PT ? (j) => PT[j] : (j) => P.t0 + j * P.dt;
  const wrenches = D.wrenches.map((w) => ({
    ...w,
    F: decode(w.force, Float32Array),
    M: w.moment ? decode(w.moment, Float32Array) : null,
  }));
  const t0 = T[0];
  const tEnd = T[nF - 1];

  // ---- scene ----
  const view = $('view');
  let needsRender = true; // something changed since the last frame drawn
  let renderer = null;
  let webgl = true;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true });
  } catch (e) {
    webgl = false;
    $('nogl').style.display = 'block';
    $('nogl').textContent = 'WebGL is not available in this browser: only the plot is shown (' + e.message + ').';
  }
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xe9eef4);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.02, 200);
  camera.up.set(0, 0, 1);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(3, -4, 8);
  scene.add(sun);
  scene.add(new THREE.AmbientLight(0xffffff, 0.25));

  // everything is drawn relative to the run's origin (float32 on the GPU)
  const world = new THREE.Group();
  scene.add(world);
  const ground = -O[2];
  const grid = new THREE.GridHelper(20, 40, 0x8a96a3, 0xc3ccd6);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(Math.round(-O[0]), Math.round(-O[1]), ground);
  world.add(grid);
  // world axes at the origin of the world frame (x red, y green, z blue), 0.5 m
  for (const [dir, col] of [[[1, 0, 0], 0xd62728], [[0, 1, 0], 0x2ca02c], [[0, 0, 1], 0x1f77b4]]) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array([-O[0], -O[1], ground,
      -O[0] + 0.5 * dir[0], -O[1] + 0.5 * dir[1], ground + 0.5 * dir[2]]), 3));
    world.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: col })));
  }

  const COLOURS = D.colours;
  const mat = {};
  for (const [role, c] of Object.entries(COLOURS.roles)) {
    const opts = { color: new THREE.Color(c.color), roughness: c.roughness ?? 0.6, metalness: c.metalness ?? 0.1 };
    if (c.opacity !== undefined) {
      // see-through: the rotor discs (both faces, no depth), the fuselage (its inside shows)
      Object.assign(opts, { transparent: true, opacity: c.opacity, depthWrite: !!c.depth_write,
        side: c.depth_write ? THREE.FrontSide : THREE.DoubleSide });
    }
    mat[role] = new THREE.MeshStandardMaterial(opts);
  }
  const outside = new THREE.MeshStandardMaterial({
    color: new THREE.Color(COLOURS.limit), emissive: new THREE.Color(COLOURS.limit), emissiveIntensity: 0.45, roughness: 0.5,
  });

  const Y = new THREE.Vector3(0, 1, 0);
  function along(mesh, from, to) {
    // a mesh built along +y, centred, of unit length: placed from `from` to `to`
    const a = new THREE.Vector3(...from);
    const d = new THREE.Vector3(...to).sub(a);
    const len = d.length();
    mesh.position.copy(a).addScaledVector(d, 0.5);
    if (len > 0) mesh.quaternion.setFromUnitVectors(Y, d.clone().normalize());
    return len;
  }
  function shapeMesh(s) {
    const m = mat[s.role];
    let mesh;
    if (s.kind === 'cylinder') {
      const len = Math.hypot(s.to[0] - s.from[0], s.to[1] - s.from[1], s.to[2] - s.from[2]);
      mesh = new THREE.Mesh(new THREE.CylinderGeometry(s.radius, s.radius, len, 28), m);
      along(mesh, s.from, s.to);
    } else if (s.kind === 'cone') {
      const len = Math.hypot(s.to[0] - s.from[0], s.to[1] - s.from[1], s.to[2] - s.from[2]);
      mesh = new THREE.Mesh(new THREE.ConeGeometry(s.radius, len, 24), m);
      along(mesh, s.from, s.to);
    } else if (s.kind === 'box') {
      mesh = new THREE.Mesh(new THREE.BoxGeometry(...s.size), m);
      mesh.position.set(...s.center);
      if (s.rotation) mesh.quaternion.set(...s.rotation);
    } else if (s.kind === 'sphere') {
      mesh = new THREE.Mesh(new THREE.SphereGeometry(s.radius, 32, 16), m);
      mesh.position.set(...s.center);
    } else if (s.kind === 'disc') {
      // a rotor disc: thin translucent cylinder and its rim
      mesh = new THREE.Group();
      const disc = new THREE.Mesh(new THREE.CylinderGeometry(s.radius, s.radius, 0.006, 72), m);
      const rim = new THREE.Mesh(new THREE.TorusGeometry(s.radius, 0.007, 6, 120), mat[s.rim_role || 'rotor_rim']);
      rim.rotation.x = Math.PI / 2; // torus normal z -> y, the disc's axis
      mesh.add(disc, rim);
      const a = new THREE.Vector3(...s.axis).normalize();
      mesh.quaternion.setFromUnitVectors(Y, a);
      mesh.position.set(...s.center);
    } else {
      throw new Error('unknown shape kind ' + s.kind);
    }
    return mesh;
  }
  const bodyGroups = bodies.map((b) => {
    const g = new THREE.Group();
    g.name = b.name;
    g.userData.meshes = [];
    for (const s of b.shapes) {
      const m = shapeMesh(s);
      if (s.role === 'link' || s.role === 'joint' || s.role === 'flange') g.userData.meshes.push([m, mat[s.role]]);
      g.add(m);
    }
    world.add(g);
    return g;
  });
  // a joint outside its limits: its link turns red and a halo marks the joint
  const halos = joints.map((j) => {
    const h = new THREE.Mesh(new THREE.SphereGeometry(0.085, 24, 12),
      new THREE.MeshBasicMaterial({ color: COLOURS.limit, transparent: true, opacity: 0.28, depthWrite: false }));
    h.visible = false;
    bodyGroups[j.body].add(h);
    return h;
  });
  const bodyIndex = Object.fromEntries(bodies.map((b, i) => [b.name, i]));
  const BASE = bodyIndex[D.base_body];
  const EEB = bodyIndex[D.ee_body];

  // the helicopter's shadow on the ground: a depth cue
  const shadow = new THREE.Mesh(new THREE.CircleGeometry(0.5, 48),
    new THREE.MeshBasicMaterial({ color: 0x000000, transparent: true, opacity: 0.12, depthWrite: false }));
  world.add(shadow);

  // the paths as wide lines (a few pixels whatever the zoom); one frame alone: a point
  function polyline(arr, color, width, dashed) {
    const pts = arr.length >= 6 ? arr : new Float32Array([...arr, ...arr]);
    const g = new THREE.LineGeometry();
    g.setPositions(pts);
    const m = new THREE.LineMaterial({ color, linewidth: width, dashed: !!dashed, dashSize: 0.03, gapSize: 0.02, worldUnits: false });
    const line = new THREE.Line2(g, m);
    if (dashed) line.computeLineDistances();
    world.add(line);
    return line;
  }
  const refPath = polyline(EE_REF, COLOURS.ee_ref, 1.6, true);
  const eePath = polyline(EE, COLOURS.ee_path, 2.6, false);
  const nSeg = Math.max(nF - 1, 1);
  const comBall = new THREE.Mesh(new THREE.SphereGeometry(0.045, 32, 16), new THREE.MeshStandardMaterial({ color: COLOURS.com, roughness: 0.4 }));
  world.add(comBall);
  const comRefBall = new THREE.Mesh(new THREE.SphereGeometry(0.06, 20, 10),
    new THREE.MeshBasicMaterial({ color: COLOURS.com, wireframe: true, transparent: true, opacity: 0.5 }));
  world.add(comRefBall);
  comRefBall.visible = !!COM_REF;
  const eeRefBall = new THREE.Mesh(new THREE.SphereGeometry(0.018, 16, 8), new THREE.MeshBasicMaterial({ color: COLOURS.ee_ref }));
  world.add(eeRefBall);
  // the mission's waypoints (a source's commanded poses), as small cubes on the reference path
  const waypointMarks = (D.waypoints || []).map((w) => {
    const m = new THREE.Mesh(new THREE.BoxGeometry(0.04, 0.04, 0.04), new THREE.MeshBasicMaterial({ color: COLOURS.waypoint }));
    m.position.set(w.p[0], w.p[1], w.p[2]);
    world.add(m);
    return m;
  });

  // a thick arrow along +y: shaft and one or two heads (two: a moment, right-hand rule)
  function arrow(color, heads) {
    const g = new THREE.Group();
    const m = new THREE.MeshStandardMaterial({ color, roughness: 0.45, emissive: color, emissiveIntensity: 0.25 });
    const shaft = new THREE.Mesh(new THREE.CylinderGeometry(1, 1, 1, 16), m);
    g.add(shaft);
    const hs = [];
    for (let k = 0; k < heads; k++) {
      const h = new THREE.Mesh(new THREE.ConeGeometry(1, 1, 20), m);
      g.add(h);
      hs.push(h);
    }
    world.add(g);
    g.visible = false;
    return {
      group: g,
      // from `tail` along `vec` (scene units)
      set(tail, vec, radius) {
        const len = vec.length();
        if (!(len > 1e-9)) {
          g.visible = false;
          return;
        }
        g.visible = true;
        const head = Math.min(0.35 * len, 6 * radius);
        const hr = 2.4 * radius;
        const shaftLen = len - heads * head * 0.8;
        g.position.copy(tail);
        g.quaternion.setFromUnitVectors(Y, vec.clone().normalize());
        shaft.scale.set(radius, Math.max(shaftLen, 1e-4), radius);
        shaft.position.set(0, shaftLen / 2, 0);
        hs.forEach((h, k) => {
          h.scale.set(hr, head, hr);
          h.position.set(0, len - head / 2 - k * head * 0.8, 0);
        });
      },
    };
  }
  for (const w of wrenches) {
    w.forceArrow = arrow(new THREE.Color(w.color), 1);
    w.momentArrow = w.M ? arrow(new THREE.Color(w.moment_color), 2) : null;
  }

  // ---- the state shown ----
  let frame = 0;
  let simT = t0;
  let playing = false;
  let speed = 1;
  let follow = true;
  const target = new THREE.Vector3();
  const tmp = new THREE.Vector3();
  const tmp2 = new THREE.Vector3();

  function bodyPos(i, b, out) {
    const o = (i * nB + b) * 7;
    return out.set(POSE[o], POSE[o + 1], POSE[o + 2]);
  }

  function frameAt(t) {
    // the last frame at or before t (frames are sorted)
    if (!(t > t0)) return 0;
    if (t >= tEnd) return nF - 1;
    let lo = 0;
    let hi = nF - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (T[mid] <= t + 1e-9) lo = mid;
      else hi = mid;
    }
    return lo;
  }

  function applyFrame(i) {
    frame = i;
    for (let b = 0; b < nB; b++) {
      const o = (i * nB + b) * 7;
      const g = bodyGroups[b];
      g.position.set(POSE[o], POSE[o + 1], POSE[o + 2]);
      g.quaternion.set(POSE[o + 3], POSE[o + 4], POSE[o + 5], POSE[o + 6]);
    }
    const mask = LIMIT[i];
    for (let k = 0; k < nJ; k++) {
      const out = (mask >> k) & 1;
      for (const [m, normal] of bodyGroups[joints[k].body].userData.meshes) m.material = out ? outside : normal;
      halos[k].visible = !!out;
    }
    bodyPos(i, BASE, tmp);
    shadow.position.set(tmp.x, tmp.y, ground + 0.002);
    eePath.geometry.instanceCount = Math.min(i, nSeg); // the path up to the frame shown
    comBall.position.set(COM[3 * i], COM[3 * i + 1], COM[3 * i + 2]);
    if (COM_REF) comRefBall.position.set(COM_REF[3 * i], COM_REF[3 * i + 1], COM_REF[3 * i + 2]);
    eeRefBall.position.set(EE_REF[3 * i], EE_REF[3 * i + 1], EE_REF[3 * i + 2]);
    for (const w of wrenches) {
      const at = w.at === 'ee' ? tmp2.set(EE[3 * i], EE[3 * i + 1], EE[3 * i + 2]) : bodyPos(i, bodyIndex[w.body], tmp2);
      const f = new THREE.Vector3(w.F[3 * i], w.F[3 * i + 1], w.F[3 * i + 2]).multiplyScalar(D.force_scale);
      // the force pushes: the arrow ends where it acts (short of the body's surface: `gap`)
      const fl = f.length();
      const gap = fl > 0 ? f.clone().multiplyScalar(w.gap / fl) : f;
      w.forceArrow.set(at.clone().sub(f).sub(gap), f, w.radius);
      if (w.momentArrow) {
        const m = new THREE.Vector3(w.M[3 * i], w.M[3 * i + 1], w.M[3 * i + 2]).multiplyScalar(D.moment_scale);
        w.momentArrow.set(at.clone(), m, 0.75 * w.radius);
      }
    }
    if (follow) {
      followPoint(i, tmp);
      const d = tmp.clone().sub(target);
      target.copy(tmp);
      camera.position.add(d);
      if (controls) controls.target.copy(target);
    }
    updateHud();
    $('slider').value = String(i);
    $('time').textContent = T[i].toFixed(3) + ' s';
  }

  // ---- camera ----
  let controls = null;
  function followPoint(i, out) {
    // between the helicopter and the end-effector: both stay in view
    bodyPos(i, BASE, out);
    return out.set((out.x + EE[3 * i]) / 2, (out.y + EE[3 * i + 1]) / 2, (out.z + EE[3 * i + 2]) / 2);
  }
  function resetView() {
    followPoint(frame, target);
    camera.position.copy(target).add(new THREE.Vector3(...D.camera_offset));
    camera.lookAt(target);
    if (controls) {
      controls.target.copy(target);
      controls.update();
    }
  }
  if (webgl) {
    view.appendChild(renderer.domElement);
    controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.enableDamping = true;
    controls.dampingFactor = 0.12;
    controls.addEventListener('change', () => { needsRender = true; });
  }

  // ---- HUD ----
  function fmtLen(x) {
    const a = Math.abs(x);
    if (a >= 0.1) return (x).toFixed(3) + ' m';
    if (a >= 1e-3) return (1e3 * x).toFixed(2) + ' mm';
    return (1e6 * x).toFixed(1) + ' µm';
  }
  function eeWorld(i) {
    return [O[0] + EE[3 * i], O[1] + EE[3 * i + 1], O[2] + EE[3 * i + 2]];
  }
  function activeWrenches(i) {
    const out = [];
    for (const w of wrenches) {
      const f = [w.F[3 * i], w.F[3 * i + 1], w.F[3 * i + 2]];
      const m = w.M ? [w.M[3 * i], w.M[3 * i + 1], w.M[3 * i + 2]] : [0, 0, 0];
      if (Math.hypot(...f) > 0 || Math.hypot(...m) > 0) out.push({ label: w.label, force: f, moment: w.M ? m : null });
    }
    return out;
  }
  function outsideJoints(i) {
    const out = [];
    for (let k = 0; k < nJ; k++) {
      if ((LIMIT[i] >> k) & 1) out.push({ joint: joints[k].label, q_deg: (Q[i * nJ + k] * 180) / Math.PI, lower_deg: joints[k].lower_deg, upper_deg: joints[k].upper_deg });
    }
    return out;
  }
  const v3 = (v, d = 1) => '(' + v.map((x) => x.toFixed(d)).join(', ') + ')';
  function updateHud() {
    const i = frame;
    const ee = eeWorld(i);
    const lines = [];
    lines.push(`<b>t = ${T[i].toFixed(3)} s</b> &nbsp; |e<sub>ee</sub>| = ${fmtLen(ERR[ROW[i]])}`);
    lines.push(`EE (${ee.map((x) => x.toFixed(4)).join(', ')}) m`);
    for (const w of activeWrenches(i)) {
      let s = `<span class="sw" style="background:${wrenches.find((x) => x.label === w.label).color}"></span>${w.label}: F = ${v3(w.force)} N`;
      if (w.moment && Math.hypot(...w.moment) > 0) s += `, M = ${v3(w.moment)} N m`;
      lines.push(s);
    }
    for (const j of outsideJoints(i)) {
      lines.push(`<span class="sw" style="background:${COLOURS.limit}"></span>${j.joint} = ${j.q_deg.toFixed(0)}° outside [${j.lower_deg.toFixed(0)}°, ${j.upper_deg.toFixed(0)}°]`);
    }
    $('hud-state').innerHTML = lines.join('<br>');
    drawCursor();
  }

  // ---- the EE error plot: every sample, min/max per pixel column, log scale ----
  const plot = $('plot');
  const cursor = $('cursor');
  let plotGeom = null;
  function plotLayout() {
    const w = plot.clientWidth;
    const h = plot.clientHeight;
    const dpr = window.devicePixelRatio || 1;
    for (const c of [plot, cursor]) {
      c.width = Math.round(w * dpr);
      c.height = Math.round(h * dpr);
    }
    const left = 58;
    const right = 10;
    const top = 8;
    const bottom = 20;
    let lo = Infinity;
    let hi = 0;
    for (let j = 0; j < nS; j++) {
      const e = ERR[j];
      if (e > 0 && e < lo) lo = e;
      if (e > hi) hi = e;
    }
    if (!(hi > 0)) { lo = 1e-6; hi = 1e-3; }
    lo = Math.max(lo, hi * 1e-6, 1e-9);
    const d0 = Math.floor(Math.log10(lo));
    const d1 = Math.max(Math.ceil(Math.log10(hi)), d0 + 1);
    plotGeom = { w, h, dpr, left, right, top, bottom, d0, d1 };
  }
  const xOf = (t) => plotGeom.left + ((t - P.t0) / Math.max(sampleTime(nS - 1) - P.t0, 1e-9)) * (plotGeom.w - plotGeom.left - plotGeom.right);
  const yOf = (e) => {
    const { top, bottom, h, d0, d1 } = plotGeom;
    const l = Math.log10(Math.max(e, 10 ** d0));
    return top + (1 - (l - d0) / (d1 - d0)) * (h - top - bottom);
  };
  function drawPlot() {
    plotLayout();
    const g = plotGeom;
    const c = plot.getContext('2d');
    c.setTransform(g.dpr, 0, 0, g.dpr, 0, 0);
    c.clearRect(0, 0, g.w, g.h);
    c.fillStyle = '#fff';
    c.fillRect(g.left, g.top, g.w - g.left - g.right, g.h - g.top - g.bottom);
    // the windows of the external wrenches, shaded as in Figs 3-6
    for (const w of wrenches) {
      c.fillStyle = w.color + '30';
      for (const [a, b] of w.windows) c.fillRect(xOf(a), g.top, Math.max(xOf(b) - xOf(a), 1), g.h - g.top - g.bottom);
    }
    c.font = '11px sans-serif';
    c.fillStyle = '#333';
    c.strokeStyle = '#e3e7ec';
    c.lineWidth = 1;
    const names = { '-9': '1 nm', '-8': '10 nm', '-7': '0.1 µm', '-6': '1 µm', '-5': '10 µm', '-4': '0.1 mm', '-3': '1 mm', '-2': '1 cm', '-1': '10 cm', 0: '1 m', 1: '10 m' };
    const step = g.d1 - g.d0 > 6 ? 2 : 1;
    c.textAlign = 'right';
    c.textBaseline = 'middle';
    for (let d = g.d0; d <= g.d1; d += step) {
      const y = yOf(10 ** d);
      c.beginPath(); c.moveTo(g.left, y); c.lineTo(g.w - g.right, y); c.stroke();
      c.fillText(names[d] || `1e${d} m`, g.left - 4, y);
    }
    c.textAlign = 'center';
    c.textBaseline = 'top';
    const span = sampleTime(nS - 1) - P.t0;
    const tick = [0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500].find((s) => span / s <= 12) || 1000;
    for (let t = Math.ceil(P.t0 / tick) * tick; t <= P.t0 + span + 1e-9; t += tick) {
      const x = xOf(t);
      c.beginPath(); c.moveTo(x, g.top); c.lineTo(x, g.h - g.bottom); c.stroke();
      c.textAlign = x > g.w - g.right - 14 ? 'right' : 'center'; // the last label stays inside
      c.fillText(`${+t.toFixed(3)} s`, c.textAlign === 'right' ? g.w - 2 : x, g.h - g.bottom + 3);
    }
    c.save();
    c.translate(11, (g.top + g.h - g.bottom) / 2);
    c.rotate(-Math.PI / 2);
    c.textBaseline = 'middle';
    c.fillText('|ee_err|', 0, 0);
    c.restore();
    // the samples: min and max of every pixel column (peaks kept whatever the run's length)
    const cols = Math.max(1, Math.round((g.w - g.left - g.right) * g.dpr));
    const mn = new Float64Array(cols).fill(Infinity);
    const mx = new Float64Array(cols).fill(-Infinity);
    const first = new Float64Array(cols).fill(NaN);
    const last = new Float64Array(cols).fill(NaN);
    const gap = new Uint8Array(cols); // a column with a sample that is not a number: the line breaks
    for (let j = 0; j < nS; j++) {
      const e = ERR[j];
      const k = Math.min(cols - 1, Math.floor(((sampleTime(j) - P.t0) / Math.max(span, 1e-9)) * cols));
      if (!Number.isFinite(e)) { gap[k] = 1; continue; }
      if (e < mn[k]) mn[k] = e;
      if (e > mx[k]) mx[k] = e;
      if (Number.isNaN(first[k])) first[k] = e;
      last[k] = e;
    }
    // one continuous line: into each column at its first sample, down to its minimum, up to
    // its maximum, out at its last sample
    c.strokeStyle = COLOURS.plot;
    c.lineWidth = 1.2;
    c.lineJoin = 'round';
    c.beginPath();
    let open = false;
    for (let k = 0; k < cols; k++) {
      if (gap[k]) open = false;
      if (Number.isNaN(first[k])) continue; // fewer samples than columns: the line goes on
      const x = g.left + (k + 0.5) / g.dpr;
      if (open) c.lineTo(x, yOf(first[k])); else c.moveTo(x, yOf(first[k]));
      c.lineTo(x, yOf(mn[k]));
      c.lineTo(x, yOf(mx[k]));
      c.lineTo(x, yOf(last[k]));
      open = true;
    }
    c.stroke();
    drawCursor();
  }
  function drawCursor() {
    if (!plotGeom) return;
    const g = plotGeom;
    const c = cursor.getContext('2d');
    c.setTransform(g.dpr, 0, 0, g.dpr, 0, 0);
    c.clearRect(0, 0, g.w, g.h);
    const x = xOf(T[frame]);
    c.strokeStyle = '#d62728';
    c.lineWidth = 1.5;
    c.beginPath(); c.moveTo(x, g.top); c.lineTo(x, g.h - g.bottom); c.stroke();
    const e = ERR[ROW[frame]];
    if (Number.isFinite(e)) {
      c.fillStyle = '#d62728';
      c.beginPath(); c.arc(x, yOf(e), 3.5, 0, 2 * Math.PI); c.fill();
    }
  }
  function plotSeek(ev) {
    const r = cursor.getBoundingClientRect();
    const f = (ev.clientX - r.left - plotGeom.left) / (plotGeom.w - plotGeom.left - plotGeom.right);
    seek(P.t0 + Math.min(Math.max(f, 0), 1) * (sampleTime(nS - 1) - P.t0));
  }
  let dragging = false;
  cursor.addEventListener('pointerdown', (ev) => { dragging = true; cursor.setPointerCapture(ev.pointerId); plotSeek(ev); });
  cursor.addEventListener('pointermove', (ev) => { if (dragging) plotSeek(ev); });
  cursor.addEventListener('pointerup', () => { dragging = false; });

  // ---- controls ----
  const slider = $('slider');
  slider.max = String(nF - 1);
  slider.addEventListener('input', () => { pause(); show(+slider.value); });
  $('play').addEventListener('click', () => (playing ? pause() : play()));
  $('speed').addEventListener('change', () => setSpeed(+$('speed').value));
  $('follow').addEventListener('change', () => setFollow($('follow').checked));
  $('reset').addEventListener('click', () => { resetView(); needsRender = true; });
  $('paths').addEventListener('change', () => {
    refPath.visible = eePath.visible = $('paths').checked;
    needsRender = true;
  });
  // buttons and check boxes give the focus back, so that the keys below keep working
  for (const id of ['play', 'reset', 'follow', 'paths']) $(id).addEventListener('click', (ev) => ev.currentTarget.blur());
  window.addEventListener('keydown', (ev) => {
    if (ev.target.tagName === 'SELECT' || ev.target.tagName === 'BUTTON' || ev.target.type === 'range') return;
    if (ev.key === ' ') { ev.preventDefault(); playing ? pause() : play(); }
    else if (ev.key === 'ArrowRight') { pause(); show(Math.min(frame + 1, nF - 1)); }
    else if (ev.key === 'ArrowLeft') { pause(); show(Math.max(frame - 1, 0)); }
    else if (ev.key === 'Home') { pause(); show(0); }
    else if (ev.key === 'End') { pause(); show(nF - 1); }
    else if (ev.key === 'f') setFollow(!follow);
  });

  function render() {
    if (!webgl) return;
    if (controls) controls.update();
    renderer.render(scene, camera);
    needsRender = false;
  }
  function show(i) {
    simT = T[i];
    applyFrame(i);
    needsRender = true;
  }
  function seek(t) {
    const i = frameAt(+t);
    show(i);
    render();
    return state();
  }
  function play() {
    if (frame >= nF - 1) show(0);
    playing = true;
    lastNow = null;
    $('play').textContent = '❚❚';
    $('play').title = 'pause (space)';
  }
  function pause() {
    playing = false;
    $('play').textContent = '▶';
    $('play').title = 'play (space)';
  }
  function setSpeed(x) {
    speed = +x;
    $('speed').value = String(speed);
  }
  function setFollow(on) {
    follow = !!on;
    $('follow').checked = follow;
    if (follow) { show(frame); }
  }
  function resize() {
    const w = view.clientWidth;
    const h = view.clientHeight;
    if (webgl) {
      renderer.setPixelRatio(window.devicePixelRatio || 1);
      renderer.setSize(w, h, true);
    }
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    drawPlot();
    needsRender = true;
  }
  window.addEventListener('resize', resize);

  let lastNow = null;
  function tick(now) {
    if (playing) {
      if (lastNow !== null) {
        simT = Math.min(simT + ((now - lastNow) / 1000) * speed, tEnd);
        const i = frameAt(simT);
        const keep = simT;
        if (i !== frame) applyFrame(i);
        simT = keep;
        needsRender = true;
        if (simT >= tEnd) pause();
      }
      lastNow = now;
    }
    if (controls && controls.enableDamping) controls.update();
    if (needsRender) render();
    requestAnimationFrame(tick);
  }

  function state() {
    const i = frame;
    const base = bodyPos(i, BASE, new THREE.Vector3());
    return {
      t: T[i],
      frame: i,
      frames: nF,
      row: ROW[i],
      ee: eeWorld(i),
      ee_err: ERR[ROW[i]],
      base: [O[0] + base.x, O[1] + base.y, O[2] + base.z],
      playing,
      speed,
      follow,
      webgl,
      wrenches: activeWrenches(i),
      outside_limits: outsideJoints(i),
      t_start: t0,
      t_end: tEnd,
    };
  }
  function screen(name) {
    // where a body's origin is drawn, in CSS pixels of the page
    const b = bodyIndex[name ?? D.base_body];
    const p = bodyPos(frame, b, new THREE.Vector3()).project(camera);
    const r = view.getBoundingClientRect();
    return { x: r.left + ((p.x + 1) / 2) * r.width, y: r.top + ((1 - p.y) / 2) * r.height, visible: p.z > -1 && p.z < 1 };
  }

  $('title').textContent = D.title;
  $('subtitle').textContent = D.subtitle;
  document.title = D.title + ' — replay';
  $('legend').innerHTML = D.legend.map(([c, s]) => `<span class="sw" style="background:${c}"></span>${s}`).join('<br>');
  resize();
  applyFrame(0);
  resetView();
  applyFrame(0);
  render();
  window.replay = { state, seek, play, pause, setSpeed, setFollow, screen, ready: true, data: { frames: nF, samples: nS, bodies: bodies.map((b) => b.name) } };
  requestAnimationFrame(tick);
})();
