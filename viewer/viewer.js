/* viewer.js - the tlbf view page (docs/views.md): the scene tlbf computed
 * (window.TLBF_SCENE from scene.js) drawn with three.js: bones in their body
 * poses, muscle paths through the computed wrap contacts, translucent wrap
 * surfaces, path points; a time slider and play button over the frames,
 * muscles coloured by a result column, a list to show or hide each muscle,
 * and the plot of the selected muscle. */
(function () {
  'use strict';
  const S = window.TLBF_SCENE;
  const nFrames = S.frames.length, nMuscles = S.muscles.length;
  const view = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xf7f7f5, 1);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 1.1));
  const camera = new THREE.OrthographicCamera(-1, 1, 1, -1, -100, 100);
  const light = new THREE.DirectionalLight(0xffffff, 1.4);
  camera.add(light);
  light.position.set(0.3, 0.5, 1);
  scene.add(camera);

  /* ---------------------------------------------------- bodies and bones */
  const SELECTED = new THREE.Color(0xffc800);
  const bodyGroups = S.bodies.map(function (name) {
    const g = new THREE.Group();
    g.name = name;
    g.matrixAutoUpdate = false;
    scene.add(g);
    return g;
  });
  function setPose(group, X) {
    /* X: R column-major (9), then p (3); Matrix4.set takes rows */
    group.matrix.set(X[0], X[3], X[6], X[9], X[1], X[4], X[7], X[10], X[2], X[5], X[8], X[11], 0, 0, 0, 1);
    group.matrixWorldNeedsUpdate = true;
  }
  const boneMaterial = new THREE.MeshStandardMaterial({ color: 0xe3d9c2, roughness: 0.8, metalness: 0 });
  const bones = S.bones.map(function (b) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.Float32BufferAttribute(b.vertices, 3));
    geo.setIndex(b.triangles);
    geo.computeVertexNormals();
    const mesh = new THREE.Mesh(geo, boneMaterial);
    bodyGroups[b.body].add(mesh);
    return mesh;
  });
  const wrapMaterial = new THREE.MeshStandardMaterial({
    color: 0x5999e6, transparent: true, opacity: 0.3, depthWrite: false, side: THREE.DoubleSide });
  const wraps = S.wraps.map(function (w) {
    let geo;
    if (w.type === 'sphere') geo = new THREE.SphereGeometry(w.radius, 32, 16);
    else if (w.type === 'ellipsoid') {
      geo = new THREE.SphereGeometry(1, 32, 16);
      geo.scale(w.radii[0], w.radii[1], w.radii[2]);
    } else if (w.type === 'cylinder') {
      geo = new THREE.CylinderGeometry(w.radius, w.radius, w.length, 32, 1, true);
      geo.rotateX(Math.PI / 2); /* three's cylinders run along y, OpenSim's along z */
    } else geo = new THREE.TorusGeometry(w.outer_radius, w.inner_radius, 16, 48);
    const mesh = new THREE.Mesh(geo, wrapMaterial);
    mesh.matrixAutoUpdate = false;
    setPose(mesh, w.R.concat(w.p));
    mesh.name = w.name;
    bodyGroups[w.body].add(mesh);
    return mesh;
  });
  const axes = bodyGroups.map(function (g) {
    const a = new THREE.AxesHelper(0.04);
    a.visible = false;
    g.add(a);
    return a;
  });

  /* --------------------------------------------------------- muscles */
  const maxPoints = new Array(nMuscles).fill(2);
  S.frames.forEach(function (f) {
    f.paths.forEach(function (p, i) { maxPoints[i] = Math.max(maxPoints[i], p.length / 3); });
  });
  const lines = S.muscles.map(function (m, i) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3 * maxPoints[i]), 3));
    const line = new THREE.Line(geo, new THREE.LineBasicMaterial({ color: 0xcc1a1a }));
    line.name = m.name;
    line.frustumCulled = false;
    scene.add(line);
    return line;
  });
  const nPoints = S.muscles.reduce(function (s, m) { return s + m.n_points; }, 0);
  const pointGeo = new THREE.BufferGeometry();
  pointGeo.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3 * Math.max(1, nPoints)), 3));
  const points = new THREE.Points(pointGeo, new THREE.PointsMaterial({ color: 0x1a1ab3, size: 4, sizeAttenuation: false }));
  points.frustumCulled = false;
  scene.add(points);

  /* ------------------------------------------------- colour and state */
  let frame = 0, selected = -1, colourBy = -1;
  const colourSelect = document.getElementById('colour-by');
  colourSelect.add(new Option('none (muscle red)', '-1'));
  S.results.forEach(function (r, k) { colourSelect.add(new Option(r.name, String(k))); });
  const resultMax = S.results.map(function (r) {
    let m = 0;
    r.values.forEach(function (row) { row.forEach(function (v) { if (v !== null && v > m) m = v; }); });
    return m;
  });
  function muscleColour(i) {
    if (i === selected) return SELECTED;
    if (colourBy < 0) return new THREE.Color(0xcc1a1a);
    const v = S.results[colourBy].values[frame][i], m = resultMax[colourBy];
    if (v === null || !(m > 0)) return new THREE.Color(0x999999);
    const s = Math.min(1, Math.max(0, v / m));
    return new THREE.Color(0.15 + 0.8 * s, 0.05 + 0.2 * (1 - s), 0.05 + 0.85 * (1 - s));
  }

  function showFrame(k) {
    frame = Math.max(0, Math.min(nFrames - 1, k | 0));
    const F = S.frames[frame];
    F.poses.forEach(function (X, b) { setPose(bodyGroups[b], X); });
    lines.forEach(function (line, i) {
      const p = F.paths[i], attr = line.geometry.getAttribute('position');
      for (let k = 0; k < p.length; ++k) attr.array[k] = p[k];
      attr.needsUpdate = true;
      line.geometry.setDrawRange(0, p.length / 3);
      line.material.color.copy(muscleColour(i));
    });
    const pa = pointGeo.getAttribute('position');
    let n = 0;
    for (let k = 0; k < F.points.length; k += 3) {
      if (F.points[k] === null) continue;
      pa.array[3 * n] = F.points[k]; pa.array[3 * n + 1] = F.points[k + 1]; pa.array[3 * n + 2] = F.points[k + 2];
      ++n;
    }
    pa.needsUpdate = true;
    pointGeo.setDrawRange(0, n);
    document.getElementById('slider').value = String(frame);
    document.getElementById('time').textContent = 't = ' + F.t.toFixed(3) + ' s (frame ' + frame + ' of ' + nFrames + ')';
    drawPlot();
    render();
  }

  /* ---------------------------------------------------------- camera */
  const box = new THREE.Box3();
  S.frames.forEach(function (f) {
    f.paths.forEach(function (p) {
      for (let k = 0; k < p.length; k += 3) box.expandByPoint(new THREE.Vector3(p[k], p[k + 1], p[k + 2]));
    });
  });
  bones.forEach(function (m) { m.updateWorldMatrix(true, false); });
  showFrameNoRender(0);
  scene.updateMatrixWorld(true);
  bones.forEach(function (m) { box.expandByObject(m); });
  if (box.isEmpty()) box.set(new THREE.Vector3(-0.5, -0.5, -0.5), new THREE.Vector3(0.5, 0.5, 0.5));
  const centre = box.getCenter(new THREE.Vector3());
  const radius = 0.55 * box.getSize(new THREE.Vector3()).length();
  let zoom = 1, yaw = 0, pitch = 0.2;
  const pan = new THREE.Vector3();
  const views = { front: [Math.PI / 2, 0], side: [0, 0], top: [Math.PI / 2, Math.PI / 2 - 1e-3], iso: [Math.PI / 4, 0.6] };
  yaw = views.front[0];
  function placeCamera() {
    const w = view.clientWidth || 800, h = view.clientHeight || 600, a = w / h;
    const r = radius / zoom;
    camera.left = -r * a; camera.right = r * a; camera.top = r; camera.bottom = -r;
    camera.near = -10 * radius; camera.far = 10 * radius;
    const dir = new THREE.Vector3(Math.sin(yaw) * Math.cos(pitch), Math.sin(pitch), Math.cos(yaw) * Math.cos(pitch));
    const target = centre.clone().add(pan);
    camera.position.copy(target).addScaledVector(dir, 2 * radius);
    camera.up.set(0, 1, 0);
    camera.lookAt(target);
    camera.updateProjectionMatrix();
  }
  function render() {
    placeCamera();
    renderer.render(scene, camera);
  }
  function resize() {
    renderer.setSize(view.clientWidth || 800, view.clientHeight || 600, false);
    render();
  }
  let drag = null;
  renderer.domElement.addEventListener('pointerdown', function (e) { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey }; });
  window.addEventListener('pointerup', function () { drag = null; });
  window.addEventListener('pointermove', function (e) {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      const s = 2 * radius / zoom / (view.clientHeight || 600);
      const right = new THREE.Vector3().setFromMatrixColumn(camera.matrix, 0);
      const up = new THREE.Vector3().setFromMatrixColumn(camera.matrix, 1);
      pan.addScaledVector(right, -dx * s).addScaledVector(up, dy * s);
    } else {
      yaw -= dx * 0.01;
      pitch = Math.max(-1.55, Math.min(1.55, pitch + dy * 0.01));
    }
    render();
  });
  renderer.domElement.addEventListener('wheel', function (e) {
    e.preventDefault();
    zoom = Math.max(0.2, Math.min(20, zoom * Math.exp(-e.deltaY * 0.001)));
    render();
  }, { passive: false });
  document.querySelectorAll('[data-view]').forEach(function (a) {
    a.addEventListener('click', function (e) {
      e.preventDefault();
      const v = views[a.dataset.view];
      yaw = v[0]; pitch = v[1]; pan.set(0, 0, 0); zoom = 1;
      render();
    });
  });

  /* ------------------------------------------------------------- plot */
  const plotWhat = document.getElementById('plot-what');
  S.coordinates.forEach(function (c, j) { plotWhat.add(new Option('moment arm about ' + c + ' (mm)', 'ma' + j)); });
  plotWhat.add(new Option('path length (mm)', 'len'));
  S.results.forEach(function (r, k) { plotWhat.add(new Option(r.name, 'res' + k)); });
  if (S.results.length) plotWhat.value = 'res0';
  function series(i) {
    const w = plotWhat.value;
    return S.frames.map(function (f, k) {
      if (w === 'len') return f.length[i] === null ? null : 1000 * f.length[i];
      if (w.startsWith('ma')) {
        const v = f.moment_arm[i + nMuscles * Number(w.slice(2))];
        return v === null ? null : 1000 * v;
      }
      return S.results[Number(w.slice(3))].values[k][i];
    });
  }
  function drawPlot() {
    const c = document.getElementById('plot'), g = c.getContext('2d');
    g.clearRect(0, 0, c.width, c.height);
    const text = document.getElementById('plot-text');
    if (selected < 0) { text.textContent = 'Click a muscle name to plot it.'; return; }
    const y = series(selected), t = S.frames.map(function (f) { return f.t; });
    const ok = y.filter(function (v) { return v !== null; });
    if (!ok.length) { text.textContent = S.muscles[selected].name + ': no values'; return; }
    let lo = Math.min.apply(null, ok), hi = Math.max.apply(null, ok);
    if (hi - lo < 1e-9) { lo -= 1; hi += 1; }
    const t0 = t[0], t1 = t[t.length - 1] > t0 ? t[t.length - 1] : t0 + 1;
    const L = 60, R = 16, T = 16, B = 40, W = c.width - L - R, H = c.height - T - B;
    const X = function (v) { return L + W * (v - t0) / (t1 - t0); };
    const Y = function (v) { return T + H * (1 - (v - lo) / (hi - lo)); };
    g.strokeStyle = '#999'; g.lineWidth = 1; g.strokeRect(L, T, W, H);
    g.fillStyle = '#333'; g.font = '20px sans-serif';
    g.fillText(hi.toPrecision(3), 4, T + 16); g.fillText(lo.toPrecision(3), 4, T + H);
    g.fillText(t0.toFixed(2) + ' s', L, c.height - 10); g.fillText(t1.toFixed(2) + ' s', L + W - 70, c.height - 10);
    g.strokeStyle = '#c81a1a'; g.lineWidth = 3; g.beginPath();
    let pen = false;
    y.forEach(function (v, k) {
      if (v === null) { pen = false; return; }
      if (pen) g.lineTo(X(t[k]), Y(v)); else g.moveTo(X(t[k]), Y(v));
      pen = true;
    });
    g.stroke();
    g.strokeStyle = '#2a5bd7'; g.lineWidth = 2; g.beginPath();
    g.moveTo(X(t[frame]), T); g.lineTo(X(t[frame]), T + H); g.stroke();
    const v = y[frame];
    text.textContent = S.muscles[selected].name + ', ' + plotWhat.options[plotWhat.selectedIndex].text +
      ': ' + (v === null ? 'none' : v.toPrecision(4)) + ' at t = ' + S.frames[frame].t.toFixed(3) + ' s';
  }

  /* ------------------------------------------------------ muscle list */
  const list = document.getElementById('muscle-list');
  const boxes = S.muscles.map(function (m, i) {
    const label = document.createElement('label'), cb = document.createElement('input'), name = document.createElement('span');
    cb.type = 'checkbox'; cb.checked = true; cb.dataset.muscle = m.name;
    name.textContent = m.name;
    label.appendChild(cb); label.appendChild(name);
    label.dataset.muscle = m.name;
    list.appendChild(label);
    cb.addEventListener('change', function () { lines[i].visible = cb.checked; render(); });
    name.addEventListener('click', function (e) {
      e.preventDefault(); /* select only: a click in the label would also toggle the box */
      select(selected === i ? -1 : i);
    });
    return cb;
  });
  function select(i) {
    selected = i;
    list.querySelectorAll('label').forEach(function (l, k) { l.classList.toggle('selected', k === i); });
    showFrame(frame);
  }
  function setAll(on) { boxes.forEach(function (cb, i) { cb.checked = on; lines[i].visible = on; }); render(); }
  document.getElementById('all-on').addEventListener('click', function (e) { e.preventDefault(); setAll(true); });
  document.getElementById('all-off').addEventListener('click', function (e) { e.preventDefault(); setAll(false); });
  [['show-bones', bones], ['show-wraps', wraps], ['show-points', [points]], ['show-axes', axes]].forEach(function (s) {
    const cb = document.getElementById(s[0]);
    cb.addEventListener('change', function () { s[1].forEach(function (o) { o.visible = cb.checked; }); render(); });
  });
  colourSelect.addEventListener('change', function () { colourBy = Number(colourSelect.value); showFrame(frame); });
  plotWhat.addEventListener('change', drawPlot);

  /* ------------------------------------------------ slider and play */
  const slider = document.getElementById('slider'), play = document.getElementById('play');
  slider.max = String(nFrames - 1);
  slider.addEventListener('input', function () { showFrame(Number(slider.value)); });
  let playing = false, start = 0, startTime = 0;
  function tick(now) {
    if (!playing) return;
    const t = S.frames[0].t + startTime + (now - start) / 1000;
    let k = frame;
    while (k + 1 < nFrames && S.frames[k + 1].t <= t) ++k;
    if (k !== frame) showFrame(k);
    if (k + 1 >= nFrames) { playing = false; play.textContent = 'play'; return; }
    requestAnimationFrame(tick);
  }
  play.addEventListener('click', function () {
    playing = !playing;
    play.textContent = playing ? 'pause' : 'play';
    if (playing) {
      if (frame + 1 >= nFrames) frame = 0;
      start = performance.now();
      startTime = S.frames[frame].t - S.frames[0].t;
      requestAnimationFrame(tick);
    }
  });
  if (S.results.length) { colourSelect.value = '0'; colourBy = 0; }
  document.getElementById('title').textContent = S.model + ': ' + nMuscles + ' muscles, ' + nFrames + ' frame(s)';
  window.addEventListener('resize', resize);

  function showFrameNoRender(k) {
    frame = k;
    S.frames[k].poses.forEach(function (X, b) { setPose(bodyGroups[b], X); });
  }
  resize();
  showFrame(0);
  /* for tests and the console: the state and the actions a user takes */
  window.tlbfViewer = { showFrame: showFrame, select: select, frames: nFrames, muscles: S.muscles, ready: true };
})();
