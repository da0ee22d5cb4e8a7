// The 3D view of report.html (docs/viewer.md); embedded into the page at build time. Reads the
// meta data (#viewer-meta) and the base64 cloud (#viewer-cloud) that pipeline/report_viewer.cc
// writes, draws them with three.js (global THREE, inlined before this script) and reports
// "viewer-ready" or "viewer-error: ..." in #viewer-status (window.__viewerStatus).
(function () {
  'use strict';
  const t0 = performance.now();
  const $ = (id) => document.getElementById(id);
  const statusEl = $('viewer-status');
  const msgEl = $('viewer-msg');
  function setStatus(kind, text) {
    if (statusEl.getAttribute('data-status') === 'error') return;  // the first error stays
    statusEl.setAttribute('data-status', kind);
    statusEl.textContent = text;
    window.__viewerStatus = text;
  }
  function fail(m) {
    msgEl.textContent = '3D view failed: ' + m;
    msgEl.style.display = '';
    if (window.__viewerNote) window.__viewerNote(m);
    else setStatus('error', 'viewer-error: ' + m);
  }
  const fmtInt = (n) => Math.round(n).toLocaleString('en-US');

  function decode(meta) {
    const text = $('viewer-cloud').textContent.replace(/\s+/g, '');
    const bin = atob(text);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
    const n = meta.points;
    if (bytes.length !== 10 * n + Math.ceil(n / 8))
      throw new Error('cloud payload has ' + bytes.length + ' bytes for ' + n + ' points');
    const q = new Int16Array(bytes.buffer, 0, 3 * n);  // little endian, as written
    const pos = new Float32Array(3 * n);
    const sum = [0, 0, 0];
    for (let i = 0; i < n; ++i)
      for (let k = 0; k < 3; ++k) {
        const v = q[3 * i + k] * meta.step[k];
        pos[3 * i + k] = v;
        sum[k] += v;
      }
    // The encoder's sums of the same products in the same order: equal unless the payload is corrupt.
    for (let k = 0; k < 3; ++k)
      if (Math.abs(sum[k] - meta.sum[k]) > 1e-9 * Math.max(1, Math.abs(meta.sum[k])))
        throw new Error('cloud payload check failed on axis ' + k + ': ' + sum[k] + ' != ' + meta.sum[k]);
    const bits = new Uint8Array(bytes.buffer, 10 * n, Math.ceil(n / 8));
    let cracks = 0;
    for (let i = 0; i < n; ++i) cracks += (bits[i >> 3] >> (i & 7)) & 1;
    if (cracks !== meta.crack_points) throw new Error('cloud payload has ' + cracks + ' crack points, meta ' + meta.crack_points);
    return {n: n, pos: pos, rgb: new Uint8Array(bytes.buffer, 6 * n, 3 * n),
            prob: new Uint8Array(bytes.buffer, 9 * n, n), bits: bits};
  }

  // Crack probability ramp (dark blue, purple, red, orange, light yellow).
  const RAMP = [[40, 44, 60], [90, 50, 140], [200, 60, 80], [245, 150, 42], [250, 250, 150]];
  function ramp(t) {
    const x = Math.min(Math.max(t, 0), 1) * (RAMP.length - 1), i = Math.min(Math.floor(x), RAMP.length - 2), f = x - i;
    return [0, 1, 2].map((k) => RAMP[i][k] + f * (RAMP[i + 1][k] - RAMP[i][k]));
  }

  function main() {
    if (typeof THREE === 'undefined') throw new Error('three.js is missing from the page');
    const meta = JSON.parse($('viewer-meta').textContent);
    const cloud = decode(meta);
    const N = cloud.n;
    const box = $('viewer-box');
    const canvasW = () => Math.max(box.clientWidth, 50), canvasH = () => Math.max(box.clientHeight, 50);
    let renderer;
    try {
      renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
    } catch (e) {
      throw new Error('no WebGL (' + (e && e.message ? e.message : e) + ')');
    }
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(canvasW(), canvasH(), false);
    renderer.setClearColor(0x1e2228, 1);
    box.insertBefore(renderer.domElement, box.firstChild);
    const canvas = renderer.domElement;
    const scene = new THREE.Scene();

    // Box of the kept points (local frame: the box centre is the origin).
    let radius = 0;
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let i = 0; i < N; ++i)
      for (let k = 0; k < 3; ++k) {
        const v = cloud.pos[3 * i + k];
        if (v < lo[k]) lo[k] = v;
        if (v > hi[k]) hi[k] = v;
      }
    if (N === 0) for (let k = 0; k < 3; ++k) lo[k] = hi[k] = 0;
    radius = Math.max(0.05, 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
    // The views frame the 1-99 % box of the points (a sample), so stray points and far ground do
    // not shrink the member.
    const flo = lo.slice(), fhi = hi.slice();
    if (N > 100) {
      const stride = Math.max(1, Math.floor(N / 20000));
      for (let k = 0; k < 3; ++k) {
        const v = [];
        for (let i = 0; i < N; i += stride) v.push(cloud.pos[3 * i + k]);
        v.sort((a, b) => a - b);
        flo[k] = v[Math.floor(0.01 * (v.length - 1))];
        fhi[k] = v[Math.ceil(0.99 * (v.length - 1))];
      }
    }
    const frameRadius = Math.max(0.05, 0.5 * Math.hypot(fhi[0] - flo[0], fhi[1] - flo[1], fhi[2] - flo[2]));
    const centre = new THREE.Vector3((flo[0] + fhi[0]) / 2, (flo[1] + fhi[1]) / 2, (flo[2] + fhi[2]) / 2);

    const up = new THREE.Vector3().fromArray(meta.up).normalize();
    const camera = new THREE.PerspectiveCamera(45, canvasW() / canvasH(), radius * 1e-4, radius * 50);
    camera.up.copy(up);
    const tanHalf = Math.tan(THREE.Math.degToRad(camera.fov / 2));
    const controls = new THREE.OrbitControls(camera, canvas);
    controls.screenSpacePanning = true;
    controls.zoomSpeed = 1.5;
    controls.minDistance = radius * 1e-3;
    controls.maxDistance = radius * 20;

    // ---- points
    const colours = new Uint8Array(3 * N);
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(cloud.pos, 3));
    const colourAttr = new THREE.BufferAttribute(colours, 3, true);
    geometry.setAttribute('color', colourAttr);
    const material = new THREE.PointsMaterial({size: 0.01, sizeAttenuation: true, vertexColors: THREE.VertexColors});
    const points = new THREE.Points(geometry, material);
    points.frustumCulled = false;
    scene.add(points);

    let colourMode = 'rgb';
    function setColourMode(mode) {
      if (['rgb', 'prob', 'label', 'grey'].indexOf(mode) < 0) mode = 'rgb';
      colourMode = mode;
      const rgb = cloud.rgb, prob = cloud.prob, bits = cloud.bits;
      for (let i = 0, j = 0; i < N; ++i, j += 3) {
        const lum = 0.299 * rgb[j] + 0.587 * rgb[j + 1] + 0.114 * rgb[j + 2];
        if (mode === 'rgb') {
          colours[j] = rgb[j]; colours[j + 1] = rgb[j + 1]; colours[j + 2] = rgb[j + 2];
        } else if (mode === 'prob') {
          const c = ramp(prob[i] / 255);
          colours[j] = c[0]; colours[j + 1] = c[1]; colours[j + 2] = c[2];
        } else if ((bits[i >> 3] >> (i & 7)) & 1 && mode === 'label') {
          colours[j] = 255; colours[j + 1] = 40; colours[j + 2] = 40;
        } else {
          const g = mode === 'grey' ? 40 + 0.7 * lum : 60 + 0.35 * lum;
          colours[j] = colours[j + 1] = colours[j + 2] = g;
        }
      }
      colourAttr.needsUpdate = true;
      document.querySelectorAll('input[name=vcolor]').forEach((r) => { r.checked = r.value === mode; });
      $('vlegend-prob').hidden = mode !== 'prob';
      $('vlegend-label').hidden = mode !== 'label';
      requestRender();
    }

    // Level of detail: a prefix of the points. Its spacing from the surface area the coarse levels
    // show (one point per occupied voxel: area ~ count x voxel^2; the median over the levels that
    // hold at most a quarter of the points, where voxels are well above the point spacing):
    // spacing(n) = sqrt(area / n). The finest levels say nothing about spacing (one point each).
    const levels = meta.levels.length ? meta.levels : [{end: N, voxel: radius / 4}];
    const areas = levels.filter((L) => L.end <= N / 4).map((L) => L.end * L.voxel * L.voxel).sort((a, b) => a - b);
    const area = areas.length ? areas[Math.floor(areas.length / 2)] : levels[0].end * levels[0].voxel * levels[0].voxel;
    function spacingAt(n) { return Math.sqrt(area / Math.max(n, 1)); }
    let shown = Math.min(meta.initial_points, N), pointScale = 1.5, autoLod = true, overviewDistance = radius * 2.5;
    const slider = $('vpoints');
    slider.max = String(N);
    slider.min = String(Math.min(N, Math.max(1000, Math.round(N / 100))));
    slider.step = String(Math.max(1, Math.round(N / 1000)));
    function splatSize() { return pointScale * spacingAt(shown); }
    function setShown(n) {
      shown = Math.max(Math.min(Math.round(n), N), Math.min(N, 1));
      geometry.setDrawRange(0, shown);
      material.size = splatSize() / tanHalf;  // three: gl_PointSize = size * (height / 2) / depth
      slider.value = String(shown);
      updateCrackOffsets();
      updateInfo();
    }
    function updateInfo() {
      const left = meta.source_points - N;
      $('viewer-info').textContent = 'Showing ' + fmtInt(shown) + ' of the ' + fmtInt(N) + ' points in this page (spacing about ' +
        (spacingAt(shown) * 1e3).toFixed(1) + ' mm); the cloud has ' + fmtInt(meta.source_points) + ' points' +
        (left > 0 ? ', ' + fmtInt(left) + ' of them left out of the page (budget ' + fmtInt(meta.max_points) + ')' : ', all in the page') +
        '; ' + fmtInt(meta.crack_points) + ' crack points, ' + meta.cracks.length + ' cracks.';
    }

    // ---- cracks: fat lines, lifted off the surface by about one splat so the points do not hide them
    const cracks = [], byId = {};
    const classColour = {};
    for (const c of meta.classes) classColour[c.cls] = new THREE.Color(c.colour);
    const widthClass = (w) => {
      if (w === null || w === undefined || !isFinite(w)) return -1;
      let k = 0;
      while (k < meta.edges.length && w >= meta.edges[k]) ++k;
      return k;
    };
    let crackColourMode = 'local', crackLift = -1;
    const crackGroup = new THREE.Group();
    scene.add(crackGroup);
    for (const c of meta.cracks) {
      const g = new THREE.LineGeometry();
      const m = new THREE.LineMaterial({linewidth: 3, vertexColors: THREE.VertexColors});
      const line = new THREE.Line2(g, m);
      line.frustumCulled = false;
      const item = {meta: c, geometry: g, material: m, line: line, local: null};
      crackGroup.add(line);
      cracks.push(item);
      byId[c.id] = item;
    }
    function crackColours() {
      for (const it of cracks) {
        const col = [];
        for (let i = 0; i < it.meta.points.length; ++i) {
          const w = crackColourMode === 'max' ? it.meta.max_width_mm : it.meta.width[i];
          const c = classColour[widthClass(w)];
          col.push(c.r, c.g, c.b);
        }
        it.geometry.setColors(col);
      }
      requestRender();
    }
    function updateCrackOffsets() {
      const lift = 0.6 * splatSize() + 5e-4;
      if (crackLift > 0 && Math.abs(lift / crackLift - 1) < 0.2) return;
      crackLift = lift;
      for (const it of cracks) {
        const p = [], P = it.meta.points, Nn = it.meta.normal;
        for (let i = 0; i < P.length; ++i)
          for (let k = 0; k < 3; ++k) p.push(P[i][k] + lift * Nn[i][k]);
        it.local = p;
        it.geometry.setPositions(p);
      }
      crackColours();
    }

    // ---- camera path and keyframes
    const pathGroup = new THREE.Group();
    scene.add(pathGroup);
    if (meta.path.length > 1) {
      const g = new THREE.LineGeometry();
      g.setPositions([].concat.apply([], meta.path));
      const line = new THREE.Line2(g, new THREE.LineMaterial({color: 0x4fc3f7, linewidth: 2}));
      line.frustumCulled = false;
      pathGroup.add(line);
    }
    if (meta.keyframes.length) {
      const g = new THREE.BufferGeometry(), s = new THREE.BufferGeometry();
      const c = [], a = [], L = radius * 0.06;
      for (const k of meta.keyframes) {
        c.push(k.p[0], k.p[1], k.p[2]);
        a.push(k.p[0], k.p[1], k.p[2], k.p[0] + L * k.axis[0], k.p[1] + L * k.axis[1], k.p[2] + L * k.axis[2]);
      }
      g.setAttribute('position', new THREE.Float32BufferAttribute(c, 3));
      s.setAttribute('position', new THREE.Float32BufferAttribute(a, 3));
      pathGroup.add(new THREE.Points(g, new THREE.PointsMaterial({color: 0xffffff, size: 5, sizeAttenuation: false})));
      pathGroup.add(new THREE.LineSegments(s, new THREE.LineBasicMaterial({color: 0xffffff})));
    }

    // ---- measurement: two clicked points
    const measureGroup = new THREE.Group();
    scene.add(measureGroup);
    const labelEl = $('viewer-label');
    let measuring = false, picks = [];
    function clearMeasure() {
      while (measureGroup.children.length) measureGroup.remove(measureGroup.children[0]);
      labelEl.style.display = 'none';
      $('viewer-measure').hidden = true;
    }
    function drawMeasure() {
      clearMeasure();
      if (!picks.length) return;
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute([].concat.apply([], picks.map((p) => p.toArray())), 3));
      measureGroup.add(new THREE.Points(g, new THREE.PointsMaterial({color: 0xffff00, size: 9, sizeAttenuation: false, depthTest: false})));
      if (picks.length === 2) {
        const lg = new THREE.LineGeometry();
        lg.setPositions(picks[0].toArray().concat(picks[1].toArray()));
        const line = new THREE.Line2(lg, new THREE.LineMaterial({color: 0xffff00, linewidth: 2, depthTest: false}));
        measureGroup.add(line);
        const d = picks[0].distanceTo(picks[1]) * 1e3;
        labelEl.textContent = d.toFixed(1) + ' mm';
        labelEl.style.display = '';
        const w = (p) => '(' + p.toArray().map((v, k) => (v + meta.centre[k]).toFixed(4)).join(', ') + ')';
        const m = $('viewer-measure');
        m.textContent = 'Measured: ' + d.toFixed(1) + ' mm between ' + w(picks[0]) + ' and ' + w(picks[1]) + ' m in ' + meta.frame +
          ' (points of the cloud, so within about a point spacing of the surface).';
        m.dataset.mm = d.toFixed(3);
        m.hidden = false;
      }
      requestRender();
    }

    // ---- picking (screen space, on the CPU: the front-most point within a few pixels)
    function projector() {
      camera.updateMatrixWorld();
      const m = new THREE.Matrix4().multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
      return m.elements;
    }
    function pickPoint(cx, cy) {
      const e = projector(), w = canvasW(), h = canvasH();
      const nx = cx / w * 2 - 1, ny = 1 - cy / h * 2;
      const r = Math.max(4, 0.5 * material.size * tanHalf), rx = 2 * r / w, ry = 2 * r / h;
      const P = cloud.pos;
      let best = -1, bestW = Infinity;
      for (let i = 0; i < shown; ++i) {
        const x = P[3 * i], y = P[3 * i + 1], z = P[3 * i + 2];
        const cw = e[3] * x + e[7] * y + e[11] * z + e[15];
        if (cw <= 0 || cw >= bestW) continue;
        const px = (e[0] * x + e[4] * y + e[8] * z + e[12]) / cw;
        if (Math.abs(px - nx) > rx) continue;
        const py = (e[1] * x + e[5] * y + e[9] * z + e[13]) / cw;
        if (Math.abs(py - ny) > ry) continue;
        best = i;
        bestW = cw;
      }
      return best < 0 ? null : {p: new THREE.Vector3(P[3 * best], P[3 * best + 1], P[3 * best + 2]), depth: bestW};
    }
    function toScreen(e, x, y, z) {
      const cw = e[3] * x + e[7] * y + e[11] * z + e[15];
      if (cw <= 0) return null;
      return [((e[0] * x + e[4] * y + e[8] * z + e[12]) / cw + 1) / 2 * canvasW(),
              (1 - (e[1] * x + e[5] * y + e[9] * z + e[13]) / cw) / 2 * canvasH(), cw];
    }
    function pickCrack(cx, cy) {
      if (!crackGroup.visible) return null;
      const e = projector();
      let best = null, bestD = 8;  // px
      for (const it of cracks) {
        const p = it.local;
        let prev = null;
        for (let i = 0; i < p.length; i += 3) {
          const s = toScreen(e, p[i], p[i + 1], p[i + 2]);
          if (s && prev) {
            const dx = s[0] - prev[0], dy = s[1] - prev[1], L2 = dx * dx + dy * dy;
            const t = L2 > 0 ? Math.min(1, Math.max(0, ((cx - prev[0]) * dx + (cy - prev[1]) * dy) / L2)) : 0;
            const d = Math.hypot(cx - prev[0] - t * dx, cy - prev[1] - t * dy);
            if (d < bestD) { bestD = d; best = {item: it, depth: prev[2] + t * (s[2] - prev[2])}; }
          }
          prev = s;
        }
      }
      if (!best) return null;
      // Hidden behind the surface (another face of the member): not picked.
      const surf = pickPoint(cx, cy);
      if (surf && best.depth > surf.depth + Math.max(0.01, 3 * splatSize())) return null;
      return best.item;
    }

    // ---- the crack panel: figures copied from the crack's section of the report
    const panel = $('viewer-panel');
    let selected = null;
    function highlight(it) {
      for (const c of cracks) c.material.linewidth = c === it ? 6 : 3;
      selected = it;
      requestRender();
    }
    // While the panel is open the picture is shifted left by half its width, so the crack it
    // describes stays in the free part of the view.
    function panelShift() { return panel.hidden ? 0 : Math.min(panel.offsetWidth + 16, 0.5 * canvasW()) / 2; }
    function applyShift() {
      const s = panelShift();
      if (s > 0) camera.setViewOffset(canvasW(), canvasH(), s, 0, canvasW(), canvasH());
      else camera.clearViewOffset();
      camera.updateProjectionMatrix();
      requestRender();
    }
    function closePanel() {
      panel.hidden = true;
      panel.innerHTML = '';
      highlight(null);
      applyShift();
    }
    function openPanel(it) {
      const c = it.meta;
      highlight(it);
      panel.innerHTML = '';
      const close = document.createElement('button');
      close.className = 'close';
      close.type = 'button';
      close.textContent = '\u00d7';
      close.title = 'close';
      close.addEventListener('click', closePanel);
      panel.appendChild(close);
      const h = document.createElement('h4');
      h.textContent = 'Crack #' + c.id;
      panel.appendChild(h);
      const t = document.createElement('table');
      t.className = 'figs';
      const rows = [['length', c.length_mm.toFixed(0) + ' mm'], ['max width', c.max_width_mm.toFixed(3) + ' mm'],
        ['mean width', c.mean_width_mm.toFixed(3) + ' mm'], ['stations measured', c.stations_measured + ' of ' + c.stations]];
      for (const [k, v] of rows) {
        const tr = t.insertRow();
        tr.insertCell().textContent = k;
        tr.insertCell().textContent = v;
      }
      panel.appendChild(t);
      const sec = $('crack' + c.id);
      if (sec) {
        const plot = sec.querySelector('.wplot svg');
        if (plot) panel.appendChild(plot.cloneNode(true));
        const crop = sec.querySelector('figure.best') || sec.querySelector('.crops figure');
        if (crop) panel.appendChild(crop.cloneNode(true));
        const a = document.createElement('a');
        a.href = '#crack' + c.id;
        a.textContent = 'all figures of crack #' + c.id;
        panel.appendChild(a);
      }
      panel.hidden = false;
      panel.scrollTop = 0;
      applyShift();
    }

    // ---- views
    function frame(dir, target, dist) {
      controls.target.copy(target);
      camera.position.copy(target).addScaledVector(dir.clone().normalize(), dist);
      controls.update();
    }
    function fitDistance(r) {
      const fovH = 2 * Math.atan(tanHalf * camera.aspect);
      return 1.1 * r / Math.sin(Math.min(camera.fov * Math.PI / 180, fovH) / 2);
    }
    const overview = new THREE.Vector3().fromArray(meta.overview).normalize();
    const along = new THREE.Vector3().fromArray(meta.along).normalize();
    const side = new THREE.Vector3().crossVectors(along, up).normalize();
    function setView(v) {
      const d = fitDistance(0.85 * frameRadius);  // the sphere round the box overstates its picture
      if (v === 'top') frame(up.clone().addScaledVector(side, 1e-3), centre, d);
      else if (v === 'bottom') frame(up.clone().negate().addScaledVector(side, 1e-3), centre, d);
      else if (v === 'front') frame(side, centre, d);
      else if (v === 'side') frame(along, centre, d);
      else if (v && v.indexOf('crack:') === 0) {
        const it = byId[v.slice(6)];
        if (!it) throw new Error('no crack ' + v.slice(6) + ' in the view');
        const P = it.meta.points, Nn = it.meta.normal;
        const c = new THREE.Vector3(), n = new THREE.Vector3();
        const blo = new THREE.Vector3(Infinity, Infinity, Infinity), bhi = blo.clone().negate();
        for (let i = 0; i < P.length; ++i) {
          const p = new THREE.Vector3().fromArray(P[i]);
          c.add(p);
          blo.min(p);
          bhi.max(p);
          n.add(new THREE.Vector3().fromArray(Nn[i]));
        }
        c.divideScalar(P.length);
        if (n.lengthSq() < 1e-12) n.copy(overview);
        // Slightly oblique, so the surface reads as a surface.
        n.normalize().addScaledVector(overview, 0.35);
        const r = Math.max(0.03, 0.5 * bhi.distanceTo(blo));
        frame(n, c, fitDistance(r) * 1.15);
        openPanel(it);
      } else frame(overview, centre, d);
      if (!v || v === 'overview') overviewDistance = camera.position.distanceTo(controls.target);
      autoShown();
    }
    function autoShown() {
      if (!autoLod) return;
      const d = camera.position.distanceTo(controls.target);
      const want = meta.initial_points * Math.pow(overviewDistance / Math.max(d, 1e-6), 2);
      const n = Math.min(N, Math.max(Math.min(meta.initial_points, N), want));
      if (Math.abs(n - shown) > 0.05 * shown) setShown(n);
    }

    // ---- rendering on demand
    let pending = false;
    function render() {
      pending = false;
      const w = canvasW(), h = canvasH();
      const res = new THREE.Vector2(w, h);
      for (const o of [crackGroup, pathGroup, measureGroup])
        o.traverse((x) => { if (x.material && x.material.isLineMaterial) x.material.resolution.copy(res); });
      renderer.render(scene, camera);
      updateScale();
      if (picks.length === 2) {
        const s = toScreen(projector(), (picks[0].x + picks[1].x) / 2, (picks[0].y + picks[1].y) / 2, (picks[0].z + picks[1].z) / 2);
        if (s) { labelEl.style.left = (s[0] + 8) + 'px'; labelEl.style.top = (s[1] - 10) + 'px'; }
      }
    }
    // Scale bar: a 1-2-5 length of 60 to 150 px at the depth of the orbit centre.
    const scaleEl = $('viewer-scale');
    function updateScale() {
      if (!scaleEl) return;
      const d = camera.position.distanceTo(controls.target);
      const pxPerM = canvasH() / (2 * d * tanHalf);
      let L = Math.pow(10, Math.floor(Math.log10(150 / pxPerM)));
      for (const f of [5, 2, 1]) if (f * L * pxPerM <= 150) { L *= f; break; }
      scaleEl.firstChild.style.width = (L * pxPerM).toFixed(0) + 'px';
      scaleEl.lastChild.textContent = (L * 1e3 >= 1 ? (L * 1e3).toFixed(0) : (L * 1e3).toFixed(1)) + ' mm at the orbit centre';
    }
    function requestRender() {
      if (pending) return;
      pending = true;
      requestAnimationFrame(render);
    }
    function resize() {
      renderer.setSize(canvasW(), canvasH(), false);
      camera.aspect = canvasW() / canvasH();
      applyShift();
      render();
    }
    controls.addEventListener('change', () => { autoShown(); requestRender(); });
    window.addEventListener('resize', resize);

    // ---- controls of the page
    document.querySelectorAll('input[name=vcolor]').forEach((r) => r.addEventListener('change', () => setColourMode(r.value)));
    $('vcracks').addEventListener('change', (e) => { crackGroup.visible = e.target.checked; requestRender(); });
    $('vpath').addEventListener('change', (e) => { pathGroup.visible = e.target.checked; requestRender(); });
    $('vcrackcolor').addEventListener('change', (e) => { crackColourMode = e.target.value; crackColours(); });
    $('vauto').addEventListener('change', (e) => { autoLod = e.target.checked; autoShown(); requestRender(); });
    slider.addEventListener('input', () => {
      autoLod = false;
      $('vauto').checked = false;
      setShown(+slider.value);
      requestRender();
    });
    $('vsize').addEventListener('input', (e) => { pointScale = +e.target.value; setShown(shown); requestRender(); });
    document.querySelectorAll('#viewer button[data-view]').forEach((b) =>
      b.addEventListener('click', () => { setView(b.getAttribute('data-view')); requestRender(); }));
    const measureBtn = $('vmeasure');
    measureBtn.addEventListener('click', () => {
      measuring = !measuring;
      measureBtn.classList.toggle('on', measuring);
      canvas.style.cursor = measuring ? 'crosshair' : '';
      picks = [];
      drawMeasure();
    });
    let down = null;
    canvas.addEventListener('pointerdown', (e) => { down = [e.clientX, e.clientY]; });
    canvas.addEventListener('pointerup', (e) => {
      if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4) return;  // a drag, not a click
      const r = canvas.getBoundingClientRect(), cx = e.clientX - r.left, cy = e.clientY - r.top;
      if (measuring) {
        const hit = pickPoint(cx, cy);
        if (!hit) return;
        if (picks.length === 2) picks = [];
        picks.push(hit.p);
        drawMeasure();
      } else {
        const it = pickCrack(cx, cy);
        if (it) openPanel(it);
      }
      requestRender();
    });

    // ---- URL hash: view=overview|top|bottom|front|side|crack:ID (or crack=ID), color=rgb|prob|label|grey,
    // cracks=0|1, crackcolor=local|max, path=0|1, points=N, size=S, measure=x,y,z,x,y,z (two
    // points, world [m]), solo=1 (the view alone, for screenshots)
    function applyHash() {
      const h = {};
      for (const kv of decodeURIComponent(location.hash.replace(/^#/, '')).split('&')) {
        const i = kv.indexOf('=');
        if (i > 0) h[kv.slice(0, i)] = kv.slice(i + 1);
      }
      if (h.crack && !h.view) h.view = 'crack:' + h.crack;  // #crack=3: short for #view=crack:3
      document.body.classList.toggle('viewer-solo', h.solo === '1');
      if (h.solo === '1') box.style.setProperty('--vh', Math.max(200, window.innerHeight - box.getBoundingClientRect().top - 70) + 'px');
      resize();
      if (h.color) setColourMode(h.color);
      if (h.cracks) { crackGroup.visible = h.cracks !== '0'; $('vcracks').checked = crackGroup.visible; }
      if (h.path) { pathGroup.visible = h.path !== '0'; $('vpath').checked = pathGroup.visible; }
      if (h.crackcolor) { crackColourMode = h.crackcolor === 'max' ? 'max' : 'local'; $('vcrackcolor').value = crackColourMode; crackColours(); }
      if (h.size && isFinite(+h.size)) { pointScale = +h.size; $('vsize').value = h.size; }
      if (!h.view || h.view.indexOf('crack:') !== 0) closePanel();
      setView(h.view || 'overview');
      if (h.points && isFinite(+h.points)) { autoLod = false; $('vauto').checked = false; setShown(+h.points); }
      if (h.measure) {
        const v = h.measure.split(',').map(Number);
        if (v.length === 6 && v.every(isFinite)) {
          const c = new THREE.Vector3().fromArray(meta.centre);
          picks = [new THREE.Vector3(v[0], v[1], v[2]).sub(c), new THREE.Vector3(v[3], v[4], v[5]).sub(c)];
          drawMeasure();
        }
      }
      render();
    }
    window.addEventListener('hashchange', () => { try { applyHash(); } catch (e) { fail(e.message); } });

    setColourMode('rgb');
    setShown(shown);
    applyHash();
    msgEl.style.display = 'none';
    const ms = performance.now() - t0;
    window.__viewerLoadMs = ms;
    statusEl.setAttribute('data-ready-ms', performance.now().toFixed(0));
    setStatus('ready', 'viewer-ready: ' + fmtInt(shown) + ' of ' + fmtInt(N) + ' points shown, ' + meta.cracks.length +
      ' cracks; set up in ' + ms.toFixed(0) + ' ms (' + (performance.now() / 1000).toFixed(2) + ' s after navigation)');
  }

  try {
    main();
  } catch (e) {
    fail(e && e.message ? e.message : String(e));
  }
})();
